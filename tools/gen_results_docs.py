"""Write the paper's results where the docs quote them, from the shipped reproduction
(docs/reproduce.json, `tdetsm reproduce --json`): README.md's table of RMS errors, ours / the
paper's, with the figures its bullets quote, and docs/experiments.md's tables, one per
experiment, with the findings under them.

    tdetsm reproduce --json > docs/reproduce.json   # on a release, then
    python tools/gen_results_docs.py                # (re)write the blocks
    python tools/gen_results_docs.py --check        # exit 1 if one is not what it would write

The blocks sit between ``<!-- BEGIN NAME -->`` and ``<!-- END NAME -->`` lines;
tests/test_docs.py holds both files to ``generate()``, and tests/test_experiments.py holds the
shipped JSON to a fresh reproduction (issue 23: the docs' numbers had drifted).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tools beside it
import docblocks

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "README.md"
EXPERIMENTS = ROOT / "docs" / "experiments.md"
SHIPPED = ROOT / "docs" / "reproduce.json"
NAMES = {"hsia": "Hsia (31)", "jin": "Jin (32)", "tsm": "proposed (13)"}
TITLES = {  # a table's row label in the README
    "sim-two": "Simulation Two",
    "scara-circle": "Table 2, SCARA circle",
    "scara-chaotic": "Table 3, SCARA chaotic",
    "puma": "Table 4, PUMA",
}


def _cell(x: float) -> str:
    """Four significant digits, three below 0.1 (the paper's own precision there)."""
    return f"{x:#.4g}" if abs(x) >= 0.1 else f"{x:#.3g}"


def _paper(x) -> str:
    return "-" if x is None else f"{x:g}"


def table(rep: dict) -> str:
    lines = [
        "| experiment (unit) | column | " + " | ".join(NAMES.values()) + " |",
        "|---|---|---|---|---|",
    ]
    for t in rep["tables"]:
        rows = {r["controller"]: r for r in t["rows"] if r["payload"] == 0.0}
        for j, col in enumerate(t["columns"]):
            head = f"{TITLES[t['scenario']]} ({t['unit']})" if j == 0 else ""
            cells = []
            for c in NAMES:
                paper = rows[c]["paper_rms"]
                cells.append(f"{_cell(rows[c]['rms'][j])} / {_paper(paper[j] if paper else None)}")
            lines.append(f"| {head} | {col} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def payload_shift(rep: dict) -> list[float]:
    """Table 5: the proposed law's change with the payload, % per joint."""
    (puma,) = [t for t in rep["tables"] if t["scenario"] == "puma"]
    base = next(r for r in puma["rows"] if r["controller"] == "tsm" and r["payload"] == 0.0)
    pay = next(r for r in puma["rows"] if r["controller"] == "tsm" and r["payload"] > 0.0)
    return [100.0 * (b / a - 1.0) for a, b in zip(base["rms"], pay["rms"], strict=True)]


def quoted(rep: dict) -> tuple[str, dict]:
    """The figures both files quote: Table 5's shift per joint as text, each sweep's best."""
    shift = ", ".join(f"{x:.1f} %" for x in payload_shift(rep))
    return shift, {s["scenario"]: s["best_overall"] for s in rep["sweeps"]}


def bullets(rep: dict) -> str:
    shift, minima = quoted(rep)
    return (
        f"- **Table 5:** a 2.15 kg payload, gains unchanged, moves the proposed control's PUMA "
        f"errors by {shift} (the paper: 0 %, 0 %, 7 %).\n"
        f"- **Figs. 11 and 15:** the gamma sweeps have their minimum inside (0, 1), at "
        f"{minima['scara-circle']:g} on the circle (the paper: 0.4) and "
        f"{minima['scara-chaotic']:g} on the chaotic trajectory (the paper: 0.4).\n"
    )


def _reproduction() -> dict:
    return json.loads(SHIPPED.read_text(encoding="utf-8"))


def experiment_table(t: dict) -> str:
    """One experiment as docs/experiments.md gives it: ours beside the paper's per column, or,
    where the paper has no numbers (Simulation Two), ours with each row's ratio to the proposed
    law's; a payload row under the others."""
    cols, unit = t["columns"], t["unit"]
    has_paper = any(r["paper_rms"] for r in t["rows"])
    if has_paper:
        head = [f"{c} ours | {c} paper" for c in cols]
    else:
        head = [*cols, *(f"x {c}" for c in cols)]
    lines = [f"| controller ({unit}) | " + " | ".join(head) + " |"]
    lines.append("|---|" + "---|" * (2 * len(cols)))
    for r in t["rows"]:
        label = NAMES[r["controller"]]
        if r["payload"]:
            label = f"{label}, {r['payload']:g} kg payload"
        if has_paper:
            pairs = zip(r["rms"], r["paper_rms"], strict=True)
            cells = [f"{_cell(x)} | {_paper(p)}" for x, p in pairs]
        else:
            cells = [_cell(x) for x in r["rms"]] + [f"{x:.3g}" for x in r["ratio"]]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def findings(rep: dict) -> str:
    """The figures docs/experiments.md's list under the tables quotes."""
    shift, minima = quoted(rep)
    return (
        f"- **The payload barely matters:** with a 2.15 kg payload and unchanged gains, the "
        f"proposed control's RMS changes by {shift}. The paper reports 0 %, 0 % and 7 %.\n"
        f"- **The gamma sweeps (Figs. 11, 15)** have their minimum inside (0, 1), with both ends "
        f"worse: at gamma = {minima['scara-circle']:g} on the circle (the paper: 0.4) and at "
        f"{minima['scara-chaotic']:g} on the chaotic trajectory (the paper: 0.4). gamma = 0 is "
        f"the sliding-mode law (33), gamma = 1 Jin's law (32).\n"
    )


def generate(text: str | None = None) -> str:
    """README.md with its results block rewritten."""
    text = TARGET.read_text(encoding="utf-8") if text is None else text
    rep = _reproduction()
    return docblocks.fill(text, {"results": table(rep) + "\n" + bullets(rep)})


def generate_experiments(text: str | None = None) -> str:
    """docs/experiments.md with its tables (blocks named by scenario) and findings rewritten."""
    text = EXPERIMENTS.read_text(encoding="utf-8") if text is None else text
    rep = _reproduction()
    bodies = {f"table-{t['scenario']}": experiment_table(t) for t in rep["tables"]}
    return docblocks.fill(text, {**bodies, "findings": findings(rep)})


if __name__ == "__main__":
    targets = [(TARGET, generate), (EXPERIMENTS, generate_experiments)]
    sys.exit(docblocks.main(targets, __doc__.splitlines()[0]))
