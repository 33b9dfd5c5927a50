"""Write README.md's results: the table of RMS errors, ours / the paper's, and the figures its
bullets quote, from the shipped reproduction (docs/reproduce.json, `tdetsm reproduce --json`).

    tdetsm reproduce --json > docs/reproduce.json   # on a release, then
    python tools/gen_readme_results.py              # (re)write the block
    python tools/gen_readme_results.py --check      # exit 1 if it is not what it would write

The block sits between ``<!-- BEGIN results -->`` and ``<!-- END results -->``;
tests/test_docs.py holds README.md to ``generate()``, and tests/test_experiments.py holds the
shipped JSON to a fresh reproduction (issue 23: the README's numbers had drifted).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tools beside it
import docblocks

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "README.md"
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


def bullets(rep: dict) -> str:
    shift = ", ".join(f"{x:.1f} %" for x in payload_shift(rep))
    minima = {s["scenario"]: s["best_overall"] for s in rep["sweeps"]}
    return (
        f"- **Table 5:** a 2.15 kg payload, gains unchanged, moves the proposed control's PUMA "
        f"errors by {shift} (the paper: 0 %, 0 %, 7 %).\n"
        f"- **Figs. 11 and 15:** the gamma sweeps have their minimum inside (0, 1), at "
        f"{minima['scara-circle']:g} on the circle (the paper: 0.4) and "
        f"{minima['scara-chaotic']:g} on the chaotic trajectory (the paper: 0.4).\n"
    )


def generate(text: str | None = None) -> str:
    """README.md with its results block rewritten."""
    text = TARGET.read_text(encoding="utf-8") if text is None else text
    rep = json.loads(SHIPPED.read_text(encoding="utf-8"))
    return docblocks.fill(text, {"results": table(rep) + "\n" + bullets(rep)})


if __name__ == "__main__":
    sys.exit(docblocks.main(TARGET, generate, __doc__.splitlines()[0]))
