"""Tuned gains of the `track` scenario for every robot `tdetsm robots` lists, by the paper's
guideline (`tdetsm tune`, wn = 10 rad/s, zeta = 1), for `control.m_bar = "tuned"`.

    python benchmarks/tune_all.py                                      # print them
    python benchmarks/tune_all.py --write scenarios/gains/track.toml  # the shipped table
"""

from __future__ import annotations

import argparse
import sys
import time

from tdetsm_cli.errors import UserInputError
from tdetsm_cli.model.robots import known_robots
from tdetsm_cli.studies.tune import tune


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", help="write the table to this TOML file")
    ap.add_argument("robots", nargs="*")
    args = ap.parse_args(argv)
    lines = [
        "# Gains of scenarios/track.toml per robot, by the paper's guideline (Section 4.4,",
        "# `tdetsm tune track --robot NAME`, wn = 10 rad/s, zeta = 1: K_P = 100, K_D = 20).",
        "# Made by: python benchmarks/tune_all.py --write scenarios/gains/track.toml",
        '# Read where a scenario says control.m_bar (beta, gamma) = "tuned".',
        "",
    ]
    for robot in args.robots or known_robots():
        t0 = time.perf_counter()
        try:
            rep = tune("track", {"robot.urdf": robot})
        except UserInputError as exc:
            print(f"{robot:12s} not tuned: {exc}", flush=True)
            lines += [f"# {robot}: not tuned: {exc}", ""]
            continue
        m = ", ".join(f"{x:.6g}" for x in rep["m_bar"])
        print(
            f"{robot:12s} m_bar [{m}] beta {rep['beta']:g} gamma {rep['gamma']:g} "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
        note = (
            []
            if rep["tsm_helped"]
            else ["# no beta, gamma of the grid improved on Hsia's law here"]
        )
        lines += [
            *note,
            f"[{robot}]",
            f"m_bar = [{m}]",
            f"beta = {rep['beta']:g}",
            f"gamma = {rep['gamma']:g}",
            "",
        ]
    if args.write:
        with open(args.write, "w") as fh:
            fh.write("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
