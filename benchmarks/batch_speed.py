"""Speed of `tdetsm batch`: a 100-run gamma x beta sweep of `puma` (the proposed control, one
seed), run through the batch machinery (expansion, lockstep chunks, results.csv appended row
by row), on 1 worker and on all the machine's cores.

    python benchmarks/batch_speed.py            # a table
    python benchmarks/batch_speed.py --json     # {"cases": [{"workers", "runs", "wall_seconds",
                                                #   "runs_per_second", "sim_seconds_per_second"}]}
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from tdetsm_cli.loop import executors
from tdetsm_cli.results.batchfile import load_batch
from tdetsm_cli.results.store import Results

STUDY = """
[batch]
scenario = "puma"
controllers = ["tsm"]
seeds = [1]

[batch.grid]
gamma = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
beta = [2.0, 4.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0]
"""


def measure(workers: int, folder: Path, batch) -> dict:
    results = Results(folder, batch, fresh=True)
    t0 = time.perf_counter()
    failed = 0
    work = [(r, batch.scenarios[r.run_id]) for r in batch.runs]
    for chunk in executors.execute(work, "local", workers):
        for rec, _ in chunk:
            results.append(rec)
            failed += rec["status"] != "finished"
    wall = time.perf_counter() - t0
    runs = len(batch.runs)
    return {
        "workers": workers,
        "runs": runs,
        "failed": failed,
        "wall_seconds": wall,
        "runs_per_second": runs / wall,
        "sim_seconds_per_second": runs * 21.0 / wall,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "study.toml"
        study.write_text(STUDY)
        batch = load_batch(study)
        cases = [measure(w, Path(tmp) / f"w{w}", batch) for w in sorted({1, cores})]
    if args.json:
        print(json.dumps({"engine": "compiled", "cases": cases}))
        return 0
    print(f"tdetsm batch: {len(batch.runs)}-run gamma x beta sweep of puma (21 simulated s each)")
    print(f"{'workers':>8} {'wall s':>8} {'runs/s':>8} {'sim s/s':>8}")
    for c in cases:
        print(
            f"{c['workers']:>8} {c['wall_seconds']:>8.2f} {c['runs_per_second']:>8.1f} "
            f"{c['sim_seconds_per_second']:>8.0f}"
        )
    if len(cases) > 1:
        print(
            f"speed-up on {cases[-1]['workers']} workers: "
            f"{cases[0]['wall_seconds'] / cases[-1]['wall_seconds']:.2f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
