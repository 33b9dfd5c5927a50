"""Convergence references: every paper scenario's RMS figures at its plant step and at a step
ten times finer, for every controller of its comparison.

    python benchmarks/convergence.py                      # print the table
    python benchmarks/convergence.py --write tests/data/convergence.json

tests/test_convergence.py checks, from the stored file, that each scenario's default run stays
within 1 % of its 10x finer reference.  Rerun with --write after changing a scenario's plant.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.scenarios import UNITS

SCENARIOS = ["sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", help="write the references to this JSON file")
    ap.add_argument("scenarios", nargs="*", default=SCENARIOS)
    args = ap.parse_args(argv)
    out = {"command": "python benchmarks/convergence.py --write tests/data/convergence.json",
           "scenarios": {}}
    for name in args.scenarios:
        sc = load_scenario(name)
        fine = load_scenario(name, {"plant.step": sc.plant_step / 10.0})
        rows = {}
        for c in sc.controllers:
            t0 = time.perf_counter()
            a = simulate(sc, c).rms() * UNITS[sc.unit]
            t1 = time.perf_counter()
            b = simulate(fine, c).rms() * UNITS[sc.unit]
            t2 = time.perf_counter()
            rel = max(abs(x / y - 1.0) for x, y in zip(a, b))
            rows[c] = {"rms": a.tolist(), "reference_rms": b.tolist(), "max_rel_diff": rel,
                       "wall": t1 - t0, "reference_wall": t2 - t1}
            print(f"{name:14s} {c:5s} step {sc.plant_step:g} s: {a.round(5).tolist()}  "
                  f"step {fine.plant_step:g} s: {b.round(5).tolist()}  max rel diff {rel:.2e}",
                  flush=True)
        out["scenarios"][name] = {"integrator": sc.integrator, "step": sc.plant_step,
                                  "reference_step": fine.plant_step, "unit": sc.unit,
                                  "controllers": rows}
    if args.write:
        with open(args.write, "w") as fh:
            json.dump(out, fh, indent=1)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
