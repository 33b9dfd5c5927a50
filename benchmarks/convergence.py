"""Convergence references: every paper scenario's RMS figures at its plant step and at a step
ten times finer, for every controller of its comparison.

    python benchmarks/convergence.py                      # print the table
    python benchmarks/convergence.py --write tests/data/convergence.json

Each figure is the mean over an ensemble of ENSEMBLE realizations (``studies.realizations``):
seeds 1..32 of the sensor noise, and where a scenario has no noise a 1e-9 rad dither that makes
the realizations differ.  With quantized encoders the proposed control's RMS is a random
variable of round-off: a 1e-16 change in the state moves a quantization flip and the run takes
another, equally valid path; single runs scatter by up to about 1.5 % (``scatter``, the
relative standard deviation of the single runs), at any step.  The ensemble mean is what
converges.  tests/test_convergence.py recomputes the default-step means and checks them
against the stored 10x-finer means, within 1 %.  Rerun with --write after changing a
scenario's plant (naming scenarios writes theirs and keeps the others').
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from tdetsm_cli import load_scenario
from tdetsm_cli.studies.studies import ENSEMBLE, ensemble_rms

SCENARIOS = ["sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma", "scara-flex"]
# controllers left out of a scenario's check, and why (measured; the test holds the rest)
EXCLUDED = {
    "scara-flex": {
        "tsm": (
            "on this flexible, delayed plant the proposed law's RMS is a random variable of "
            "round-off far wider than 1 %: with a 1e-7 rad dither, 16 single runs scatter by 4 % "
            "(X) and 12 % (Y); the 1e-9 dither of the ensemble moves no encoder count, so its 32 "
            "runs are one path, and one path differs by 4.7 % between 50 us and 5 us. A 1 % "
            "check of its mean would take several hundred runs per step."
        )
    }
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", help="write the references to this JSON file")
    ap.add_argument("scenarios", nargs="*", default=SCENARIOS)
    args = ap.parse_args(argv)
    out = {
        "command": "python benchmarks/convergence.py --write tests/data/convergence.json",
        "ensemble": ENSEMBLE,
        "scenarios": {},
    }
    for name in args.scenarios:
        sc = load_scenario(name)
        fine = {"plant.step": sc.plant_step / 10.0}
        rows = {}
        excluded = EXCLUDED.get(name, {})
        for c in sc.controllers:
            if c in excluded:
                continue
            t0 = time.perf_counter()
            a = ensemble_rms(name, c)
            t1 = time.perf_counter()
            b = ensemble_rms(name, c, fine)
            t2 = time.perf_counter()
            mean, ref = a.mean(axis=0), b.mean(axis=0)
            rel = float(np.max(np.abs(mean / ref - 1.0)))
            scatter = (a.std(axis=0, ddof=1) / mean).tolist()
            rows[c] = {
                "mean": mean.tolist(),
                "reference_mean": ref.tolist(),
                "max_rel_diff": rel,
                "scatter": scatter,
                "wall": t1 - t0,
                "reference_wall": t2 - t1,
            }
            print(
                f"{name:14s} {c:5s} step {sc.plant_step:g} s: {mean.round(5).tolist()}  "
                f"step {sc.plant_step / 10:g} s: {ref.round(5).tolist()}  "
                f"max rel diff {rel:.2e}  single-run scatter {max(scatter):.2e}",
                flush=True,
            )
        out["scenarios"][name] = {
            "integrator": sc.integrator,
            "step": sc.plant_step,
            "reference_step": sc.plant_step / 10.0,
            "unit": sc.unit,
            "controllers": rows,
            "excluded": excluded,
        }
    if args.write:
        try:  # the scenarios not run this time keep their stored references
            with open(args.write) as fh:
                kept = json.load(fh)["scenarios"]
        except (OSError, ValueError, KeyError):
            kept = {}
        out["scenarios"] = {**kept, **out["scenarios"]}
        with open(args.write, "w") as fh:
            json.dump(out, fh, indent=1)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
