"""Rendering for people: rich tables of a comparison, a run and a benchmark.

The only module that touches rich.  It takes the plain dicts of ``metrics`` and prints them.
"""

from __future__ import annotations

from rich.console import Console
from rich.table import Table


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None:
        return "-"
    if x == 0:
        return "0"
    if abs(x) >= 1000 or abs(x) < 1e-3:
        return f"{x:.3g}"
    return f"{x:.{digits}g}"


def comparison_table(rep: dict) -> Table:
    cols = rep["columns"]
    unit = rep["unit"]
    has_paper = any(r.get("paper_rms") for r in rep["rows"])
    table = Table(
        title=f"{rep['scenario']}: RMS tracking error ({unit})",
        caption=(f"{rep['error']}; RMS over the trajectory (t >= 0) and after start-up "
                 f"(t >= {rep['settle_time']:g} s); x = ratio to {rep['proposed']}"),
        caption_justify="left",
    )
    table.add_column("controller", no_wrap=True)
    for c in cols:
        table.add_column(f"{c}", justify="right")
    for c in cols:
        table.add_column(f"x {c}", justify="right")
    if has_paper:
        for c in cols:
            table.add_column(f"paper {c}", justify="right", style="cyan")
        for c in cols:
            table.add_column(f"paper x {c}", justify="right", style="cyan")
    for c in cols:
        table.add_column(f"{c} t>={rep['settle_time']:g}s", justify="right", style="dim")
    for row in rep["rows"]:
        if row["status"] != "ok":
            table.add_row(row["label"], f"[red]diverged at t = {row['t']:.3f} s[/red]")
            continue
        cells = [row["label"]]
        cells += [_fmt(x) for x in row["rms"]]
        cells += [_fmt(x, 3) for x in (row["ratio"] or [None] * len(cols))]
        if has_paper:
            cells += [_fmt(x) for x in (row["paper_rms"] or [None] * len(cols))]
            cells += [_fmt(x, 3) for x in (row["paper_ratio"] or [None] * len(cols))]
        cells += [_fmt(x) for x in row["rms_after_startup"]]
        table.add_row(*cells)
    return table


def print_comparison(rep: dict, console: Console) -> None:
    console.print(comparison_table(rep))
    for row in rep["rows"]:
        if row["status"] != "ok":
            console.print(f"[red]{row['label']}: {row['message']}[/red]")
    if "paper_order" in rep:
        order = " > ".join(rep["paper_order"])
        verdict = {True: "[green]reproduced[/green]", False: "[red]NOT reproduced[/red]",
                   None: "[yellow]not checked (a controller did not finish)[/yellow]"}
        console.print(f"Paper's order of merit (largest RMS first, every column): {order}: "
                      f"{verdict[rep['order_reproduced']]}")


def print_run(rep: dict, info: dict, console: Console) -> None:
    row = rep["rows"][0]
    table = Table(
        title=f"{rep['scenario']} with {row['label']}: tracking error ({rep['unit']})",
        caption=(f"{rep['error']}; RMS over t >= 0 and after start-up (t >= "
                 f"{rep['settle_time']:g} s); saturated = control periods at the torque limit"),
        caption_justify="left",
    )
    for name, justify in [("joint", "left"), ("RMS", "right"), (f"RMS t>={rep['settle_time']:g}s", "right"),
                          ("max", "right"), ("torque RMS (N m)", "right"), ("saturated", "right")]:
        table.add_column(name, justify=justify)
    for j, c in enumerate(rep["columns"]):
        table.add_row(c, _fmt(row["rms"][j]), _fmt(row["rms_after_startup"][j]), _fmt(row["max"][j]),
                      _fmt(row["tau_rms"][j]), str(row["saturation_count"][j]))
    console.print(table)
    console.print(f"simulated {info['simulated']:g} s in {info['wall']:.2f} s wall "
                  f"(real-time factor {info['simulated'] / info['wall']:.1f}), seed {rep['seed']}")


def print_bench(rows: list[dict], console: Console) -> None:
    table = Table(title="tdetsm bench: simulated seconds per wall second, and where the time goes",
                  caption="shares from a second, instrumented run of the same scenario",
                  caption_justify="left")
    for name in ["scenario", "controller", "plant steps", "simulated s", "wall s", "real-time x",
                 "steps/s", "dynamics", "friction", "controller", "sensor", "bookkeeping"]:
        table.add_column(name, justify="left" if name in ("scenario", "controller") else "right")
    for r in rows:
        share = r["shares"]
        table.add_row(r["scenario"], r["controller"], f"{r['plant_steps']:,}", f"{r['simulated']:g}",
                      f"{r['wall']:.2f}", f"{r['realtime_factor']:.2f}", f"{r['steps_per_s']:,.0f}",
                      *(f"{100 * share[k]:.0f} %" for k in ("dynamics", "friction", "controller", "sensor", "bookkeeping")))
    console.print(table)


def print_robots(rows: list[dict], console: Console) -> None:
    table = Table(title="Robots in urdf/ (limits from the URDF; gravity is -z)")
    for name in ["robot", "joints", "torque limits (N m)", "mass (kg)", "links"]:
        table.add_column(name, justify="right" if name == "mass (kg)" else "left")
    for r in rows:
        table.add_row(r["name"], ", ".join(r["joints"]), ", ".join(f"{x:g}" for x in r["effort_limit"]),
                      f"{r['mass']:.3f}", ", ".join(r["links"]))
    console.print(table)
