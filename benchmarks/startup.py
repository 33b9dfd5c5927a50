"""Start-up time of the quick commands: `tdetsm --help`, `list`, `robots`, `--version` and a
shell completion (TAB after `--robot u`), each run as a user runs it, a new process each time.

For each: the median and the fastest wall time of --repeat runs of the console script
(`python -m tdetsm_cli` without it), and which heavy modules (numpy, pinocchio, yourdfpy,
scipy, matplotlib) the command imports, from one more run in a fresh interpreter that then
looks at sys.modules.

    python benchmarks/startup.py              # a table
    python benchmarks/startup.py --json       # {"cases": [{"command", "runs", "median_seconds",
                                              #   "min_seconds", "imports"}]}
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HEAVY = ("numpy", "pinocchio", "yourdfpy", "scipy", "matplotlib")
COMPLETE = {
    "_TDETSM_COMPLETE": "bash_complete",
    "COMP_WORDS": "tdetsm run sim-two --robot u",
    "COMP_CWORD": "4",
}
CASES = [  # (what the table calls it, argv, extra environment)
    ("tdetsm --help", ["--help"], {}),
    ("tdetsm list", ["list"], {}),
    ("tdetsm robots", ["robots"], {}),
    ("tdetsm --version", ["--version"], {}),
    ("TAB: tdetsm run sim-two --robot u", [], COMPLETE),
]


def command() -> list[str]:
    exe = Path(sys.executable).with_name("tdetsm")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "tdetsm_cli"]


def wall_time(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        command() + argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True
    )
    return time.perf_counter() - t0


def heavy_imports(argv: list[str], env: dict) -> list[str]:
    """The HEAVY modules in sys.modules after `tdetsm ARGV`, run in a fresh interpreter."""
    code = (
        "import json, sys\nfrom tdetsm_cli.faces.cli import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="Timed runs per command (default 5).")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    cases = []
    for name, cmd, extra in CASES:
        env = {**os.environ, "NO_COLOR": "1", **extra}
        imports = heavy_imports(cmd, env)  # also warms the disk cache for the timed runs
        times = [wall_time(cmd, env) for _ in range(args.repeat)]
        cases.append(
            {
                "command": name,
                "runs": args.repeat,
                "median_seconds": statistics.median(times),
                "min_seconds": min(times),
                "imports": imports,
            }
        )
    if args.json:
        print(json.dumps({"cases": cases}))
        return 0
    print(f"{'command':36s} {'median s':>9s} {'min s':>7s}  heavy modules imported")
    for c in cases:
        print(
            f"{c['command']:36s} {c['median_seconds']:9.3f} {c['min_seconds']:7.3f}  "
            f"{', '.join(c['imports']) or '-'}"
        )
    print(f"({args.repeat} runs each, a new process each time; heavy: {', '.join(HEAVY)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
