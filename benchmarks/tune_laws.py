"""The league's shipped gains: every built-in law tuned on every paper scenario by
`tdetsm tune SCENARIO --controller NAME --budget 64` (lawtune.py: every gain the law's
equations use, one budget, one optimizer, one set of limits), written into the scenario file
as its [league.NAME] tables, between the two marker lines below (the file's own text is
kept; the paper's gains in [control] do not move).

    python benchmarks/tune_laws.py --out tuned.jsonl          # tune, print a line per law
    python benchmarks/tune_laws.py --from tuned.jsonl --write # write the tables from it
    python benchmarks/tune_laws.py --compare --out cmp.jsonl  # the optimizer against Sobol
                                                              # points alone, same budget

--scenarios and --laws take a subset (two processes on two cores: split the scenarios).
--write replaces the tables of the laws in the lines read and keeps the others.  Each search
starts from the scenario's gains (the paper's, and each law's defaults derived from the
guideline), never from an earlier tuning: [league] is not a start.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tdetsm_cli.control import registry
from tdetsm_cli.scenario.scenarios import load_scenario
from tdetsm_cli.studies.lawtune import METHODS, toml_block, tune_law

SCENARIOS = ("sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma")
BUDGET = 64
BEGIN = "# >>> the league's tuned gains, by benchmarks/tune_laws.py; do not edit"
END = "# <<< the league's tuned gains"
FOLDER = Path(__file__).resolve().parents[1] / "scenarios"


def laws_of(scenario: str, only: list[str] | None) -> list[str]:
    cutoff = load_scenario(scenario).gains.lpf_cutoff
    names = [n for n in registry.names() if n != "tsm-lpf" or cutoff is not None]
    return [n for n in names if not only or n in only]


def tune(args) -> list[dict]:
    lines = []
    out = open(args.out, "a") if args.out else None  # noqa: SIM115 (appended line by line)
    methods = METHODS if args.compare else ("sobol-nm",)
    for scenario in args.scenarios:
        for law in laws_of(scenario, args.laws):
            for method in methods:
                start = time.perf_counter()
                try:
                    rep = tune_law(scenario, law, args.budget, threads=args.workers, method=method)
                except Exception as exc:  # a law that cannot be tuned there: said, and on
                    print(json.dumps({"scenario": scenario, "law": law, "error": str(exc)}))
                    continue
                line = {
                    "scenario": scenario,
                    "law": law,
                    "method": method,
                    "budget": args.budget,
                    "start_cost": rep["start_cost"],
                    "best_cost": rep["best_cost"],
                    "best_run": rep["best_run"],
                    "feasible": rep["feasible"],
                    "box": rep["box"],
                    "gains": rep["gains"],
                    "seconds": round(time.perf_counter() - start, 1),
                }
                lines.append(line)
                text = json.dumps(line)
                print(text, flush=True)
                if out:
                    out.write(text + "\n")
                    out.flush()
    return lines


def strip(text: str) -> tuple[str, str]:
    """The file without the block, and the block's body."""
    if BEGIN not in text:
        return text, ""
    head, _, rest = text.partition(BEGIN)
    body, _, tail = rest.partition(END + "\n")
    return head.rstrip("\n") + "\n" + tail, body


def _tables(body: str) -> dict[str, str]:
    """The block's [league.NAME] tables by name, as text."""
    out: dict[str, str] = {}
    name = None
    for line in body.splitlines(keepends=True):
        if line.startswith("[league."):
            name = line.strip()[len("[league.") : -1].strip('"')
            out[name] = ""
        if name is not None:
            out[name] += line
    return out


def write(lines: list[dict]) -> None:
    by_scenario: dict[str, dict[str, dict]] = {}
    for line in lines:
        if line["method"] == "sobol-nm":
            by_scenario.setdefault(line["scenario"], {})[line["law"]] = line
    for scenario, laws in by_scenario.items():
        path = FOLDER / f"{scenario}.toml"
        text, body = strip(path.read_text())
        tables = _tables(body)
        for law, line in laws.items():
            tables[law] = toml_block({"controller": law, "gains": line["gains"]})
        order = [n for n in registry.names() if n in tables]
        budget = next(iter(laws.values()))["budget"]
        note = (
            f"# Every law's gains tuned with a budget of {budget} runs (`tdetsm tune {scenario} "
            f"--controller NAME\n# --budget {budget}`, docs/workbench.md): `tdetsm league` runs "
            "them; compare, run and the\n# reproduction keep the paper's gains above.\n"
        )
        parts = "\n".join(tables[n].rstrip("\n") + "\n" for n in order)
        path.write_text(f"{text.rstrip(chr(10))}\n\n{BEGIN}\n{note}\n{parts}{END}\n")
        print(f"wrote {len(order)} tables to {path}", file=sys.stderr)


def compare_table(lines: list[dict]) -> str:
    """Markdown: per scenario and law, the best cost of Sobol+NM and of Sobol alone."""
    best: dict[tuple[str, str], dict[str, float]] = {}
    for line in lines:
        best.setdefault((line["scenario"], line["law"]), {})[line["method"]] = line["best_cost"]
    rows = ["| scenario | law | sobol-nm | sobol | ratio |", "|---|---|---|---|---|"]
    wins = total = 0
    for (scenario, law), v in best.items():
        if set(v) != set(METHODS):
            continue
        ratio = v["sobol-nm"] / v["sobol"]
        total += 1
        wins += ratio < 1
        rows.append(
            f"| {scenario} | {law} | {v['sobol-nm']:.4g} | {v['sobol']:.4g} | {ratio:.3g} |"
        )
    rows.append(f"\nsobol-nm lower in {wins} of {total}")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--laws", nargs="+")
    ap.add_argument("--budget", type=int, default=BUDGET)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--compare", action="store_true", help="also Sobol alone, same budget")
    ap.add_argument("--out", help="append each line (JSON) to this file")
    ap.add_argument("--from", dest="source", nargs="+", help="read lines instead of tuning")
    ap.add_argument("--write", action="store_true", help="write the [league.NAME] tables")
    args = ap.parse_args(argv)
    if args.source:
        lines = [json.loads(x) for f in args.source for x in Path(f).read_text().splitlines() if x]
        lines = [x for x in lines if "error" not in x]
    else:
        lines = tune(args)
    if any(line["method"] == "sobol" for line in lines):
        print(compare_table(lines))
    if args.write:
        write(lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
