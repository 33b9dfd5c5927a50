"""Write the generated blocks of docs/workbench.md: every law's search box, and the league's
tables from its shipped output (docs/league/SUITE.json, `tdetsm league --suite SUITE --json`).

    python tools/gen_league_docs.py           # (re)write the blocks
    python tools/gen_league_docs.py --check   # exit 1 if a block is not what it would write

Each block sits between ``<!-- BEGIN NAME -->`` and ``<!-- END NAME -->`` lines;
tests/test_docs.py holds docs/workbench.md to ``generate()``, and tests/test_workbench.py holds
the shipped JSON to what the league computes.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "docs" / "workbench.md"
LEAGUE = ROOT / "docs" / "league"
SUITES = ("paper", "hardware", "frictionless")


def box_table() -> str:
    """Every built-in's search box (lawtune.builtin_box), on puma."""
    from tdetsm_cli import lawtune, registry
    from tdetsm_cli.scenarios import load_scenario

    sc = load_scenario("puma")
    lines = ["| law | the box: every gain its equations use |", "|---|---|"]
    for name in registry.names():
        box = lawtune.builtin_box(sc, name)
        lines.append(f"| `{name}` | " + "; ".join(box.describe()) + " |")
    return "\n".join(lines) + "\n"


def optimizer_table() -> str:
    """From docs/league/tuning.jsonl (benchmarks/tune_laws.py --compare --out): per law and
    scenario, the best cost of the optimizer and of Sobol points alone at the same budget."""
    lines = [json.loads(x) for x in (LEAGUE / "tuning.jsonl").read_text().splitlines() if x]
    best: dict[tuple[str, str], dict[str, float]] = {}
    for line in lines:
        best.setdefault((line["law"], line["scenario"]), {})[line["method"]] = line["best_cost"]
    scenarios = list(dict.fromkeys(line["scenario"] for line in lines))
    laws = list(dict.fromkeys(line["law"] for line in lines))
    out = [
        "| law | " + " | ".join(scenarios) + " |",
        "|---|" + "---|" * len(scenarios),
    ]
    wins = ties = total = 0
    for law in laws:
        cells = []
        for sc in scenarios:
            v = best.get((law, sc), {})
            if "sobol-nm" not in v or "sobol" not in v:
                cells.append("")
                continue
            total += 1
            wins += v["sobol-nm"] < v["sobol"]
            ties += v["sobol-nm"] == v["sobol"]
            cells.append(f"{v['sobol-nm']:.3g} / {v['sobol']:.3g}")
        out.append(f"| `{law}` | " + " | ".join(cells) + " |")
    out.append("")
    out.append(
        f"The optimizer's cost is the lower in {wins} of {total} pairs"
        + (f", equal in {ties} (no run within the limits: the start)" if ties else "")
        + f"; budget {lines[0]['budget']} runs each."
    )
    return "\n".join(out) + "\n"


def blocks() -> dict[str, str]:
    from tdetsm_cli.league import markdown

    out = {"boxes": box_table(), "optimizer": optimizer_table()}
    for suite in SUITES:
        path = LEAGUE / f"{suite}.json"
        if path.exists():
            out[f"league-{suite}"] = markdown(json.loads(path.read_text(encoding="utf-8")))
    return out


def generate(text: str | None = None) -> str:
    """docs/workbench.md with every block rewritten."""
    text = TARGET.read_text(encoding="utf-8") if text is None else text
    for name, body in blocks().items():
        begin, end = f"<!-- BEGIN {name} -->\n", f"<!-- END {name} -->"
        if begin not in text:
            continue
        head, _, rest = text.partition(begin)
        _, _, tail = rest.partition(end)
        text = head + begin + body + end + tail
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    current = TARGET.read_text(encoding="utf-8")
    wanted = generate(current)
    if args.check:
        return 0 if wanted == current else 1
    TARGET.write_text(wanted, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
