"""Write docs/scenarios.md's table of the laws' own gains (``[control.NAME]``) from the laws'
declarations (each module's ``GAINS``: unit, default, help with its bounds), so that the table
is the code's.

    python tools/gen_scenario_docs.py          # (re)write the block
    python tools/gen_scenario_docs.py --check  # exit 1 if it is not what it would write

The block sits between ``<!-- BEGIN law-gains -->`` and ``<!-- END law-gains -->``;
tests/test_docs.py holds the file to ``generate()``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tools beside it
import docblocks

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "docs" / "scenarios.md"


def law_gains() -> str:
    """One row per own gain of every built-in law: key, unit, default, its help."""
    from tdetsm_cli.control import registry

    lines = ["| key | unit | default | rules |", "|---|---|---|---|"]
    for name in registry.names():
        for g in registry.gains_of(name):
            default = "from the others (see rules)" if g.default is None else f"{g.default:g}"
            rules = g.help.replace("|", "\\|")
            lines.append(f"| `{name}.{g.name}` | {g.unit} | {default} | {rules} |")
    return "\n".join(lines) + "\n"


def generate(text: str | None = None) -> str:
    """docs/scenarios.md with its law-gains block rewritten."""
    text = TARGET.read_text(encoding="utf-8") if text is None else text
    return docblocks.fill(text, {"law-gains": law_gains()})


if __name__ == "__main__":
    sys.exit(docblocks.main([(TARGET, generate)], __doc__.splitlines()[0]))
