"""Generated blocks in a Markdown file: the text between ``<!-- BEGIN NAME -->`` and
``<!-- END NAME -->`` lines, rewritten from the code or shipped output, and the ``--check``
command line the generators share (gen_league_docs.py, gen_results_docs.py)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path


def fill(text: str, bodies: dict[str, str]) -> str:
    """``text`` with each named block's body replaced; a block it does not hold is skipped."""
    for name, body in bodies.items():
        begin, end = f"<!-- BEGIN {name} -->\n", f"<!-- END {name} -->"
        if begin not in text:
            continue
        head, _, rest = text.partition(begin)
        _, _, tail = rest.partition(end)
        text = head + begin + body + end + tail
    return text


Generator = Callable[[str], str]


def main(targets: list[tuple[Path, Generator]], description: str, argv=None) -> int:
    """Rewrite each target's blocks with its generator, or with --check exit 1 where one is
    not what its generator would write."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    stale = []
    for target, generate in targets:
        current = target.read_text(encoding="utf-8")
        wanted = generate(current)
        if wanted == current:
            continue
        stale.append(target)
        if not args.check:
            target.write_text(wanted, encoding="utf-8")
    return 1 if args.check and stale else 0
