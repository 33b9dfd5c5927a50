"""The league's speed: the paper suite at the shipped gains, a plug-in tuned on one scenario
by `league --controller`'s method and budget, and the real-time factor of every law on puma.

    python benchmarks/league_speed.py            # all three, printed
    python benchmarks/league_speed.py --json

Targets (issue 21): the paper suite in under 3 minutes on 2 cores; one plug-in tuned on one
scenario in under 2 minutes; ADRC at 30 times real time or more on puma.  Wall times depend on
the machine and its load: compare them within one run.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tdetsm_cli import load_scenario
from tdetsm_cli.control import registry
from tdetsm_cli.loop.engines import simulate_batch
from tdetsm_cli.studies import lawtune, league

PLUGIN = str(Path(__file__).resolve().parents[1] / "docs/examples/boundary_layer.py")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    out: dict = {}
    start = time.perf_counter()
    rep = league.league(league.load_suite("paper"), threads=args.workers)
    out["paper_suite"] = {"seconds": time.perf_counter() - start, "runs": rep["timing"]["runs"]}
    out["paper_suite"]["runs_per_second"] = (
        out["paper_suite"]["runs"] / out["paper_suite"]["seconds"]
    )
    start = time.perf_counter()
    tuned = lawtune.tune_law("puma", f"{PLUGIN}:BoundaryLayerTDE", 64, threads=args.workers)
    out["plugin_tuning_puma"] = {"seconds": time.perf_counter() - start, "runs": tuned["runs"]}
    sc = load_scenario("puma")
    simulated = sc.duration + sc.hold
    factors = {}
    for name in registry.names():
        t0 = time.perf_counter()
        simulate_batch([(sc, name, None)], 1)
        factors[name] = simulated / (time.perf_counter() - t0)
    out["real_time_factor_puma"] = factors
    if args.json:
        print(json.dumps(out))
        return 0
    p, t = out["paper_suite"], out["plugin_tuning_puma"]
    print(
        f"paper suite, shipped gains: {p['seconds']:.1f} s, {p['runs']} runs, "
        f"{p['runs_per_second']:.2f} runs/s (target: under 180 s)"
    )
    print(f"a plug-in tuned on puma, {t['runs']} runs: {t['seconds']:.1f} s (target: under 120 s)")
    print("real-time factor on puma, one run each, one worker:")
    for name, f in factors.items():
        print(f"  {name:12s} {f:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
