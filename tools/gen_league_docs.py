"""Write the generated blocks of docs/workbench.md: every law's search box, and the league's
tables from its shipped output (docs/league/SUITE.json, `tdetsm league --suite SUITE --json`).

    python tools/gen_league_docs.py           # (re)write the blocks
    python tools/gen_league_docs.py --check   # exit 1 if a block is not what it would write

Each block sits between ``<!-- BEGIN NAME -->`` and ``<!-- END NAME -->`` lines;
tests/test_docs.py holds docs/workbench.md to ``generate()``, and tests/test_workbench.py holds
the shipped JSON to what the league computes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tools beside it
import docblocks

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "docs" / "workbench.md"
LEAGUE = ROOT / "docs" / "league"
SUITES = ("paper", "hardware", "frictionless")


def box_table() -> str:
    """Every built-in's search box (lawtune.builtin_box), on puma."""
    from tdetsm_cli.control import registry
    from tdetsm_cli.scenario.scenarios import load_scenario
    from tdetsm_cli.studies import lawtune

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


ROBUSTNESS = "robustness-puma"  # tdetsm robustness puma --controllers hsia,jin,tsm,ntsm --runs 32


def robustness_block() -> str:
    """The measured robustness table and what it says, from its shipped output
    (docs/league/robustness-puma.json, `tdetsm robustness puma --controllers
    hsia,jin,tsm,ntsm --runs 32 --json`)."""
    import numpy as np

    from tdetsm_cli.scenario.scenarios import load_scenario

    rep = json.loads((LEAGUE / f"{ROBUSTNESS}.json").read_text(encoding="utf-8"))
    cols, rows = rep["columns"], {c["controller"]: c for c in rep["controllers"]}
    m_bar = load_scenario(rep["scenario"]).gains.m_bar
    draws = {d["seed"]: d["params"] for d in rep["draws"]}
    out = [
        "| law | bounded | median "
        + " | ".join(cols)
        + " | worst "
        + " | ".join(cols)
        + " | worst run |",
        "|---|---|" + "---|" * (2 * len(cols)) + "---|",
    ]
    for c in rep["controllers"]:
        out.append(
            f"| {c['label']} | {c['bounded']}/{c['runs']} | "
            + " | ".join(f"{x:.4g}" for x in c["median_rms"])
            + " | "
            + " | ".join(f"{x:.4g}" for x in c["worst_rms"])
            + f" | seed {c['worst_run']['seed']} |"
        )

    def ratio(a, b):
        return np.array(a) / np.array(b)

    def drawn(seed: int, joints: list[int]) -> str:
        d = draws[seed]
        scale = ", ".join(f"{d['control.m_bar'][j] / m_bar[j]:.2g}" for j in joints)
        names = " and ".join(f"{cols[j]}'s" for j in joints)
        return (
            f"friction x {d['friction.scale']:.2f}, with {names} M_bar at {scale} times the paper's"
        )

    tsm, ntsm = rows["tsm"], rows["ntsm"]
    hj = [ratio(rows[k]["worst_rms"], rows[k]["median_rms"]) for k in ("hsia", "jin")]
    spread = np.concatenate(hj)
    tsm_up = ratio(tsm["worst_rms"], tsm["median_rms"])
    ahead = ratio(tsm["median_rms"], ntsm["median_rms"])[:2]
    tail = ntsm["worst_rms"][-1] / ntsm["median_rms"][-1]
    tail_vs = ntsm["worst_rms"][-1] / tsm["worst_rms"][-1]
    bounded = all(c["bounded"] == c["runs"] for c in rep["controllers"])
    out += [
        "",
        "What it says:",
        "",
        (
            "- **No run diverged**, for any law, with the friction and M_bar each from half to "
            "1.5 times the scenario's."
            if bounded
            else "- **Some runs diverged**: the bounded column counts them."
        ),
        f"- **The proposed law barely moves.** Its worst run is within "
        f"{100 * (tsm_up[:2].max() - 1):.0f} % of its median on {cols[0]} and {cols[1]}, and "
        f"{tsm_up[2]:.1f} times it on {cols[2]}.",
        f"- **Hsia's and Jin's laws spread {spread.min():.1f} to {spread.max():.1f} times** from "
        f"median to worst. Their worst run is seed {rows['hsia']['worst_run']['seed']}: "
        f"{drawn(rows['hsia']['worst_run']['seed'], [1, 2])}.",
        f"- **NTSM has the best median and the worst tail.** Its median is {ahead.min():.1f} to "
        f"{ahead.max():.1f} times below that of (13) on {cols[0]} and {cols[1]}. Its {cols[2]} "
        f"worst is {tail:.0f} times its median and {tail_vs:.0f} times that of (13). That run is "
        f"seed {ntsm['worst_run']['seed']}: {drawn(ntsm['worst_run']['seed'], [2])}. Its gains "
        "were tuned on the nominal plant.",
    ]
    return "\n".join(out) + "\n"


def blocks() -> dict[str, str]:
    from tdetsm_cli.studies.league import markdown

    out = {"boxes": box_table(), "optimizer": optimizer_table(), ROBUSTNESS: robustness_block()}
    for suite in SUITES:
        path = LEAGUE / f"{suite}.json"
        if path.exists():
            out[f"league-{suite}"] = markdown(json.loads(path.read_text(encoding="utf-8")))
    return out


def generate(text: str | None = None) -> str:
    """docs/workbench.md with every block rewritten."""
    text = TARGET.read_text(encoding="utf-8") if text is None else text
    return docblocks.fill(text, blocks())


if __name__ == "__main__":
    sys.exit(docblocks.main([(TARGET, generate)], __doc__.splitlines()[0]))
