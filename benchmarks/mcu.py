"""Instructions per step of an exported law on an emulated Cortex-M: puma (3 joints) and
track (ur5, 6 joints), the proposed law (tsm), on the M4F in float and double and on the M7
in double and float, each `make test` of `tdetsm export --target ...` under qemu-system-arm
with -icount shift=0 (an instruction a nanosecond of virtual time; startup.c's clock).

    python benchmarks/mcu.py            # a table
    python benchmarks/mcu.py --json     # {"cases": [{"target", "precision", "scenario",
                                        #   "joints", "samples", "instructions_mean",
                                        #   "instructions_most", "passed", "wall_seconds"}]}

The issue's target: under 2,000 instructions a step for 6 joints in float on the M4F.  Needs
arm-none-eabi-gcc, newlib and qemu-system-arm (Debian: gcc-arm-none-eabi,
libnewlib-arm-none-eabi, qemu-system-arm).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tdetsm_cli.export import export_law
from tdetsm_cli.scenario.scenarios import load_scenario

CASES = [
    ("cortex-m4f", "float"),
    ("cortex-m4f", "double"),
    ("cortex-m7", "double"),
    ("cortex-m7", "float"),
]
SCENARIOS = ("puma", "track")


def measure(target: str, precision: str, scenario: str, folder: Path) -> dict:
    sc = load_scenario(scenario)  # the whole run: its first samples are the cheapest
    done = export_law(sc, "tsm", folder, target=target, precision=precision)
    t0 = time.perf_counter()
    out = subprocess.run(["make", "-C", str(folder), "test"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    m = re.search(r"ticks per step: mean (\S+), most (\S+) \((\S+) ticks/s\)", out.stdout)
    if m is None:
        raise SystemExit(f"{target} {precision} {scenario}: no count in\n{out.stdout}{out.stderr}")
    per_tick = 1e9 / float(m.group(3))  # instructions a tick: 1 ns each under -icount shift=0
    return {
        "target": target,
        "precision": precision,
        "scenario": scenario,
        "joints": done.n,
        "samples": done.samples,
        # law_step's and 22 to 27 of the clock's reading; the most rounded up to a tick
        "instructions_mean": float(m.group(1)) * per_tick,
        "instructions_most": float(m.group(2)) * per_tick,
        "passed": out.returncode == 0 and "\nPASS" in out.stdout,
        "wall_seconds": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    missing = [t for t in ("arm-none-eabi-gcc", "qemu-system-arm", "make") if not shutil.which(t)]
    if missing:
        sys.exit(f"mcu.py: needs {', '.join(missing)} (see the docstring)")
    cases = []
    with tempfile.TemporaryDirectory() as tmp:
        for target, precision in CASES:
            for scenario in SCENARIOS:
                folder = Path(tmp, f"{target}-{precision}-{scenario}")
                cases.append(measure(target, precision, scenario, folder))
    if args.json:
        print(json.dumps({"cases": cases}, indent=2))
        return
    print(f"{'target':<11} {'precision':<9} {'scenario':<9} joints  instructions/step")
    print(f"{'':<11} {'':<9} {'':<9} {'':>6}  {'mean':>8} {'most':>8}  replay")
    for c in cases:
        print(
            f"{c['target']:<11} {c['precision']:<9} {c['scenario']:<9} {c['joints']:>6}  "
            f"{c['instructions_mean']:>8.0f} {c['instructions_most']:>8.0f}  "
            f"{'PASS' if c['passed'] else 'FAIL'} "
            f"({c['samples']} samples, {c['wall_seconds']:.1f} s)"
        )


if __name__ == "__main__":
    main()
