"""Rendering for people: rich tables of a comparison, a run and a benchmark.

The only module that touches rich.  It takes the plain dicts of ``metrics`` and prints them.
"""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

# The batch and scenario helpers (numpy, Pinocchio) are imported by the printers that use
# them: `tdetsm robots` prints its table without loading the scenarios.


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None:
        return "-"
    if x == 0:
        return "0"
    if abs(x) >= 1000 or abs(x) < 1e-3:
        return f"{x:.3g}"
    return f"{x:.{digits}g}"


def _pair(ours, paper, digits: int = 4) -> str:
    text = _fmt(ours, digits)
    return text if paper is None else f"{text} [cyan]/ {_fmt(paper, digits)}[/cyan]"


WIDE = 3  # columns (joints or axes) beyond which a comparison is printed a joint per row


def comparison_table(rep: dict) -> Table:
    """Controllers as rows and columns as columns; a joint per row beyond WIDE columns (a
    7-joint arm's 14 cells a row do not fit a terminal)."""
    cols = rep["columns"]
    has_paper = any(r.get("paper_rms") for r in rep["rows"])
    vs = " / paper" if has_paper else ""
    table = Table(
        title=f"{rep['scenario']}: RMS tracking error ({rep['unit']})",
        caption=(
            f"{rep['error']}.  RMS over the trajectory (t >= 0){vs}; "
            f"x = ratio to the {rep['proposed']} row{vs}."
        ),
        caption_justify="left",
        min_width=76,
    )
    none = [None] * len(cols)

    def cells(row):
        """The row's RMS and ratio cells, column by column (None for a run that diverged)."""
        if row["status"] != "ok":
            return None
        paper, paper_ratio = row.get("paper_rms") or none, row.get("paper_ratio") or none
        return (
            [_pair(x, p) for x, p in zip(row["rms"], paper, strict=True)],
            [_pair(x, p, 3) for x, p in zip(row["ratio"] or none, paper_ratio, strict=True)],
        )

    if len(cols) > WIDE:
        table.caption = table.caption.replace(
            f"the {rep['proposed']} row", f"the {rep['proposed']} column"
        )
        table.add_column("joint", no_wrap=True)
        for row in rep["rows"]:
            table.add_column(f"{row['label']}{vs}", justify="right")
            table.add_column("x", justify="right")
        per = [cells(row) for row in rep["rows"]]
        for j, c in enumerate(cols):
            line = [c]
            for row, got in zip(rep["rows"], per, strict=True):
                line += (
                    [got[0][j], got[1][j]]
                    if got
                    else (
                        [f"[red]diverged at t = {row['t']:.3f} s[/red]", ""] if j == 0 else ["", ""]
                    )
                )
            table.add_row(*line)
        return table
    table.add_column("controller", no_wrap=True)
    for c in cols:
        table.add_column(f"{c}{vs}", justify="right")
    for c in cols:
        table.add_column(f"x {c}{vs}", justify="right")
    for row in rep["rows"]:
        got = cells(row)
        if got is None:
            table.add_row(row["label"], f"[red]diverged at t = {row['t']:.3f} s[/red]")
            continue
        table.add_row(row["label"], *got[0], *got[1])
    return table


def print_comparison(rep: dict, console: Console) -> None:
    console.print(comparison_table(rep))
    after = "; ".join(
        f"{r['label']} " + ", ".join(_fmt(x) for x in r["rms_after_startup"])
        for r in rep["rows"]
        if r["status"] == "ok"
    )
    console.print(f"[dim]RMS after start-up (t >= {rep['settle_time']:g} s): {after}[/dim]")
    for row in rep["rows"]:
        if row["status"] != "ok":
            console.print(f"[red]{row['label']}: {row['message']}[/red]")
    if "paper_order" in rep:
        order = " > ".join(rep["paper_order"])
        verdict = {
            True: "[green]reproduced[/green]",
            False: "[red]NOT reproduced[/red]",
            None: "[yellow]not checked (a controller did not finish)[/yellow]",
        }
        console.print(
            f"Paper's order of merit (largest RMS first, every column): {order}: "
            f"{verdict[rep['order_reproduced']]}"
        )


def print_run(rep: dict, info: dict, console: Console) -> None:
    row = rep["rows"][0]
    after = f"RMS t>={rep['settle_time']:g}s"
    table = Table(
        title=f"{rep['scenario']} with {row['label']}: tracking error ({rep['unit']})",
        caption=f"{rep['error']}; RMS over t >= 0 and after start-up "
        f"(t >= {rep['settle_time']:g} s)",
        caption_justify="left",
        min_width=76,
    )
    for name, justify in [("", "left"), ("RMS", "right"), (after, "right"), ("max", "right")]:
        table.add_column(name, justify=justify)
    for j, c in enumerate(rep["columns"]):
        table.add_row(
            c, _fmt(row["rms"][j]), _fmt(row["rms_after_startup"][j]), _fmt(row["max"][j])
        )
    console.print(table)
    torques = ", ".join(
        f"{name} {_fmt(x)} N m ({n} saturated)"
        for name, x, n in zip(rep["joints"], row["tau_rms"], row["saturation_count"], strict=True)
    )
    console.print(f"torque RMS (control periods at the torque limit): {torques}")
    console.print(
        f"simulated {info['simulated']:g} s in {info['wall']:.2f} s wall "
        f"(real-time factor {info['simulated'] / info['wall']:.1f}), seed {rep['seed']}"
    )


def print_bench(head: dict, rows: list[dict], console: Console) -> None:
    built = f"compiled core: the installed extension, imported in {head['load_seconds']:.2f} s"
    table = Table(
        title="tdetsm bench: simulated seconds per wall second, and where the time goes",
        caption=f"{built}.  Single runs: median of 3.  Shares of an instrumented "
        "run: dyn = RK4 steps (ABA, CRBA, NLE), events = locating friction "
        "events and deciding modes, ctrl = controller, log = logging and "
        "bookkeeping.  ctrl us = the controller's cost per control step.",
        caption_justify="left",
    )
    parts = ("dynamics", "friction", "controller", "sensor", "bookkeeping")
    heads = ("dyn", "events", "ctrl", "sensor", "log")
    for name in ("case", "sim s", "wall s", "x real", "ctrl us", *heads):
        table.add_column(name, justify="left" if name == "case" else "right")
    for r in rows:
        if "runs" not in r and "case" not in r:
            share = r["shares"]
            table.add_row(
                f"{r['name']} {r['controller']}",
                f"{r['sim_seconds']:g}",
                f"{r['wall_seconds']:.3f}",
                f"{r['realtime_factor']:.0f}",
                f"{r['controller_us_per_step']:.2f}",
                *(f"{100 * share.get(k, 0.0):.0f} %" for k in parts),
            )
    console.print(table)
    plugins = [r for r in rows if r.get("case") == "plug-in"]
    if plugins:
        table = Table(
            title="The Python eq. (13) as a plug-in over the compiled plant",
            caption="us per control period, one process, medians of rounds that run "
            "the three in turn; speed-up = Python engine / plug-in per round "
            "(median, and the range over the rounds); max |dq| = the plug-in "
            "run against the Python engine's",
            caption_justify="left",
        )
        for name in (
            "case",
            "Python engine",
            "plug-in",
            "all compiled",
            "speed-up",
            "range",
            "max |dq| rad",
        ):
            table.add_column(name, justify="left" if name == "case" else "right")
        for r in plugins:
            low, high = r["plugin_speedup_range"]
            table.add_row(
                f"{r['name']} {r['controller']}",
                f"{r['python_us_per_period']:.1f}",
                f"{r['plugin_us_per_period']:.1f}",
                f"{r['compiled_us_per_period']:.1f}",
                f"{r['plugin_speedup_over_python']:.1f}x",
                f"{low:.1f}-{high:.1f}",
                f"{r['max_q_difference_rad']:.1e}",
            )
        console.print(table)
    batches = [r for r in rows if "runs" in r]
    if not batches:
        return
    table = Table(
        title="Batches: a gamma x beta x seed study (aggregate)",
        caption="sim s per wall s over all runs; includes loading the scenarios and "
        "building the results",
        caption_justify="left",
    )
    for name in ("case", "runs", "workers", "finished", "wall s", "runs / s", "sim s / wall s"):
        table.add_column(name, justify="left" if name == "case" else "right")
    for r in batches:
        table.add_row(
            f"{r['name']} {r['controller']}",
            str(r["runs"]),
            str(r["workers"]),
            str(r["finished"]),
            f"{r['wall_seconds']:.2f}",
            f"{r['runs_per_second']:.1f}",
            f"{r['realtime_factor']:.0f}",
        )
    console.print(table)


def print_robots(rows: list[dict], console: Console) -> None:
    """A robot per section, a joint per line with its limits."""
    table = Table(
        title="Robots tdetsm knows (limits from the URDF; gravity is -z)",
        caption="Under each name: urdf/ (tdetsm's own) or erd (the installed "
        "example-robot-data).  mass: the moving links'.  A scenario's robot.urdf "
        "is one of these names or a path to a .urdf file.",
        caption_justify="left",
    )
    table.add_column("robot", no_wrap=True)
    table.add_column("joint", no_wrap=True)
    table.add_column("effort N m", justify="right", no_wrap=True)
    table.add_column("speed rad/s", justify="right", no_wrap=True)
    table.add_column("mass kg", justify="right", no_wrap=True)
    for r in rows:
        source = "erd" if r["source"] == "example-robot-data" else r["source"]
        table.add_row(
            f"{r['name']}\n[dim]{source}[/dim]",
            "\n".join(f"{i + 1} {name}" for i, name in enumerate(r["joints"])),
            "\n".join(f"{x:g}" for x in r["effort_limit"]),
            "\n".join(f"{x:.3g}" for x in r["velocity_limit"]),
            f"{r['mass']:.3f}",
            end_section=True,
        )
    console.print(table)


def print_sweep(rep: dict, console: Console) -> None:
    cols = rep["columns"]
    unit = f" ({rep['param_unit']})" if rep["param_unit"] else ""
    table = Table(
        title=f"{rep['scenario']}: RMS error ({rep['unit']}) against {rep['param']}{unit}, "
        f"controller {rep['controller']}",
        caption=f"{rep['error']}.  * best per column; <- best overall "
        "(smallest mean of RMS / column minimum).",
        caption_justify="left",
        min_width=76,
    )
    table.add_column(rep["param"], justify="right")
    for c in cols:
        table.add_column(c, justify="right")
    table.add_column("")
    for i, v in enumerate(rep["values"]):
        row = rep["rms"][i]
        if row is None:
            table.add_row(f"{v:g}", f"[red]{rep['status'][i]}[/red]")
            continue
        cells = [f"{v:g}"]
        for j, x in enumerate(row):
            star = rep["best"][j] == v
            cells.append(f"[bold green]{_fmt(x)} *[/bold green]" if star else _fmt(x))
        cells.append("[bold]<- best[/bold]" if rep["best_overall"] == v else "")
        table.add_row(*cells)
    console.print(table)
    if "paper_best" in rep:
        console.print(
            f"The paper's best {rep['param']}: {rep['paper_best']:g}; ours: {rep['best_overall']:g}"
        )


def print_fit(fit: dict, console: Console) -> None:
    coul = ", ".join(f"{x:.4g}" for x in fit["coulomb"])
    stat = ", ".join(f"{x:.4g}" for x in fit["static"])
    res = ", ".join(f"{x:+.2f} %" for x in fit["hsia_residual_percent"])
    console.print(
        f"Fitted {fit['fitted']} to {fit['to']} in {fit['evaluations']} runs "
        f"({'converged' if fit['converged'] else 'NOT converged'}); Hsia row off by {res}."
    )
    console.print("Paste into the scenario's [friction] table:", markup=False)
    console.print(f"coulomb = [{coul}]\nstatic = [{stat}]", highlight=False, markup=False)


def print_reproduction(rep: dict, console: Console) -> None:
    for t in rep["tables"]:
        console.rule(t["title"])
        print_comparison(t, console)
    for s in rep["sweeps"]:
        console.rule(s["title"])
        print_sweep(s, console)


def print_run_list(batch, console: Console) -> None:
    """``batch --dry-run``: the expanded runs and how many."""
    from .batchfile import show_value

    table = Table(title=f"{batch.file}: {len(batch.runs)} runs", caption_justify="left")
    for name in ["#", "run_id", "scenario", "controller", "seed", *batch.params]:
        table.add_column(name, justify="right" if name in ("#", "seed") else "left")
    for i, r in enumerate(batch.runs, 1):
        table.add_row(
            str(i),
            r.run_id,
            r.scenario,
            r.controller,
            str(r.seed),
            *(show_value(r.params.get(p)) for p in batch.params),
        )
    console.print(table)
    scen = len({r.scenario for r in batch.runs})
    ctrl = len({r.controller for r in batch.runs})
    seeds = len({r.seed for r in batch.runs})
    points = len(batch.runs) // max(1, scen * ctrl * seeds)
    console.print(
        f"{len(batch.runs)} runs = {scen} scenario(s) x {ctrl} controller(s) x "
        f"{points} parameter point(s) x {seeds} seed(s)"
    )


class batch_progress:
    """A progress bar of runs done (rate, time left) on the console; silent when ``quiet``.

    ``with batch_progress(console, total, done, quiet) as advance: advance(k)``."""

    def __init__(self, console: Console, total: int, done: int, quiet: bool):
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.progress = (
            None
            if quiet
            else Progress(
                TextColumn("runs"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TimeElapsedColumn(),
                TextColumn("left"),
                TimeRemainingColumn(),
                console=console,
            )
        )
        self.total, self.done = total, done

    def __enter__(self):
        import time

        self.start = time.perf_counter()
        self.count = 0
        if self.progress is None:
            return lambda k: None
        self.progress.__enter__()
        self.task = self.progress.add_task("runs", total=self.total, completed=self.done, rate="")

        def advance(k: int) -> None:
            self.count += k
            rate = self.count / max(time.perf_counter() - self.start, 1e-9)
            self.progress.update(self.task, advance=k, rate=f"{rate:.1f} runs/s")

        return advance

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.__exit__(*exc)
        return False


def print_summary(rep: dict, console: Console) -> None:
    """``summarize``: one row per group, mean +- standard deviation over its runs."""
    from .batchfile import show_value
    from .summary import columns_and_unit

    cols, unit = columns_and_unit(rep)
    unit = unit or "report units"
    table = Table(
        title=f"{rep['folder']}: RMS error ({unit}), mean +- sd over the runs of each group",
        caption=f"{rep['runs']} rows; grouped by {', '.join(rep['group_by'])}",
        caption_justify="left",
    )
    keys = list(rep["group_by"])
    if len({g["scenario"] for g in rep["groups"]}) == 1:
        keys.remove("scenario")  # one scenario: it is in the title's folder
    for k in [*keys, "runs", "failed", *cols]:
        table.add_column(k, justify="left" if k in ("scenario", "controller") else "right")
    for g in rep["groups"]:
        cells = [show_value(g[k]) for k in keys] + [str(g["runs"]), str(g["failed"])]
        for c in cols:
            st = g["rms"].get(c)
            cells.append(
                ""
                if not st
                else f"{st['mean']:.4g}"
                if st["std"] == 0.0
                else f"{st['mean']:.4g} ±{st['std']:.1g}"
            )
        table.add_row(*cells)
    console.print(table)


def print_tune(rep: dict, console: Console) -> None:
    """``tune``: the gains per joint and the RMS they give, against Hsia's law."""
    from .scenarios import UNITS

    scale, unit = (UNITS["mdeg"], "1e-3 deg") if rep["unit"] == "rad" else (UNITS["mm"], "mm")
    table = Table(
        title=f"{rep['scenario']} on {rep['robot']}: gains by the guideline (Sec. 4.4)",
        caption=f"K_P = wn^2 = {rep['k_p']:g}, K_D = 2 zeta wn = {rep['k_d']:g}, "
        f"beta = {rep['beta']:g}, gamma = {rep['gamma']:g}; M_bar doubled "
        f"from 1e-3 until the torque's sampling-rate content passed "
        f"{100 * rep['noisy_fraction']:g} % of the effort limit, one step back. "
        + (
            ""
            if rep["tsm_helped"]
            else "No beta, gamma of the grid improved on Hsia's law: beta = 0. "
        )
        + f"RMS in {unit}, Hsia's law with the same M_bar, K_P, K_D.",
        caption_justify="left",
    )
    for name in ("joint", "M_bar", "RMS Hsia", "RMS proposed"):
        table.add_column(name, justify="left" if name == "joint" else "right")
    cols = rep["columns"]
    for i, j in enumerate(rep["joints"]):
        rms = (
            (f"{rep['rms_hsia'][i] * scale:.4g}", f"{rep['rms_tsm'][i] * scale:.4g}")
            if cols == rep["joints"]
            else ("", "")
        )
        table.add_row(j, f"{rep['m_bar'][i]:.4g}", *rms)
    console.print(table)
