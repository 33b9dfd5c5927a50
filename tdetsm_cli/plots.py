"""The paper's kinds of figure, from saved runs and batch folders (matplotlib, Agg backend).

Every function returns a ``matplotlib.figure.Figure``; ``save(fig, path)`` writes PNG or PDF
by the file's suffix.  Curves are labelled per run (its controller, and what differs), axes
carry units: joint angles in deg, positions in mm, torques in N m, errors in the scenario's
report unit.

    tracking   desired and actual trajectory per joint (Figs. 7, 14, 18); for an
               end-effector scenario also the desired and actual path in the plane
               (Figs. 9, 12, 13)
    error      tracking error per joint or axis (Figs. 7, 14, 18)
    torque     applied torque per joint, runs overlaid (Figs. 18-19: with and without payload)
    tde        soft and hard nonlinearity with their TDE errors (Fig. 3), and the injection
               and TSM torques (Fig. 5), per joint
    sweep      RMS error against a batch parameter, mean and spread over seeds (Figs. 11, 15)
    batch      RMS error per controller over a batch, mean and spread (bars)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from .batchfile import lookup, show_value
from .errors import UserInputError
from .saved import load_run
from .scenarios import UNIT_LABELS, UNITS
from .summary import columns_and_unit, summarize

KINDS = ("tracking", "error", "torque", "tde", "sweep", "batch")
RUN_KINDS = ("tracking", "error", "torque", "tde")
DEG = 180.0 / math.pi


class SavedRun:
    """A saved run folder's arrays and description, and the label of its curves."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.meta, self.a = load_run(folder)
        self.unit = self.meta["unit"]
        self.space = self.meta["space"]

    def label(self, others: list[SavedRun]) -> str:
        """The controller, and the parameters that differ between the runs plotted."""
        text = self.meta["controller"]
        keys = sorted({k for r in others for k in r.meta["overrides"]} - {"run.seed"})
        diff = [k for k in keys if len({json.dumps(r.value(k)) for r in others}) > 1]
        if len({r.meta["seed"] for r in others}) > 1:
            diff.append("run.seed")
        extra = [f"{k.split('.')[-1]} = {show_value(self.value(k))}" for k in diff]
        return ", ".join([text, *extra])

    def value(self, dotted: str):
        """A scenario value of the run as it ran (from the resolved tables)."""
        value = lookup(self.meta["resolved"], dotted)
        return self.meta["overrides"].get(dotted) if value is None else value


def _runs(paths: list[Path]) -> list[SavedRun]:
    runs = []
    for p in paths:
        if (p / "run.npz").exists():
            runs.append(SavedRun(p))
        elif (p / "runs").is_dir():  # a batch folder saved with save_series
            runs.extend(
                SavedRun(q) for q in sorted((p / "runs").iterdir()) if (q / "run.npz").exists()
            )
        else:
            raise UserInputError(f"{p}: not a saved run (run.npz) nor a batch folder with runs/")
    if not runs:
        raise UserInputError(f"{', '.join(map(str, paths))}: no saved runs to plot")
    joints = {tuple(r.meta["joints"]) for r in runs}
    if len(joints) > 1:
        raise UserInputError("the runs plotted together must share their joints")
    return runs


MAX_COLUMNS = 3  # panels side by side; a 6-joint arm gets two rows of three


def _grid(n: int, rows: int = 1, width: float = 4.2, height: float = 2.6):
    """n panels (each ``rows`` axes high), at most MAX_COLUMNS side by side.  Returns the
    figure and ``at(row, i)``: panel i's axes of that row."""
    cols = min(n, MAX_COLUMNS)
    blocks = math.ceil(n / cols)
    fig, axes = plt.subplots(
        rows * blocks,
        cols,
        figsize=(width * cols, height * rows * blocks),
        squeeze=False,
        layout="constrained",
    )

    def at(row: int, i: int):
        return axes[(i // cols) * rows + row][i % cols]

    for i in range(n, blocks * cols):  # the last block's empty places
        for row in range(rows):
            fig.delaxes(at(row, i))
    return fig, at


def tracking(runs: list[SavedRun]):
    first = runs[0]
    joints = first.meta["joints"]
    cart = first.space == "cartesian"
    fig, at = _grid(len(joints) + (1 if cart else 0))
    for i, name in enumerate(joints):
        ax = at(0, i)
        ax.plot(first.a["t"], first.a["q_des"][:, i] * DEG, "k--", lw=1.0, label="desired")
        for r in runs:
            ax.plot(r.a["t"], r.a["q"][:, i] * DEG, lw=0.9, label=r.label(runs))
        ax.set(title=f"joint {name}", xlabel="t (s)", ylabel=f"{name} (deg)")
        ax.legend(fontsize=7)
    if cart:  # the end-effector path in the plane of the first two axes
        ax = at(0, len(joints))
        cols = first.meta["columns"]
        for r in runs:
            x_des, x = _positions(r)
            ax.plot(x[:, 0] * 1e3, x[:, 1] * 1e3, lw=0.9, label=r.label(runs))
        ax.plot(x_des[:, 0] * 1e3, x_des[:, 1] * 1e3, "k--", lw=1.0, label="desired")
        ax.set(title="end-effector path", xlabel=f"{cols[0]} (mm)", ylabel=f"{cols[1]} (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=7)
    return fig


def _positions(run: SavedRun):
    """Desired and actual end-effector positions (m) of a saved cartesian run."""
    from .scenarios import scenario_from_raw
    from .simulation import frame_positions

    sc = scenario_from_raw(run.meta["scenario_file"], run.meta["resolved"])
    return frame_positions(sc.output, run.a["q_des"]), frame_positions(sc.output, run.a["q"])


def error(runs: list[SavedRun]):
    first = runs[0]
    cols = first.meta["columns"]
    scale, unit = UNITS[first.unit], UNIT_LABELS[first.unit]
    fig, at = _grid(len(cols))
    for i, c in enumerate(cols):
        ax = at(0, i)
        for r in runs:
            ax.plot(r.a["t"], r.a["error"][:, i] * scale, lw=0.8, label=r.label(runs))
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set(title=f"tracking error {c}", xlabel="t (s)", ylabel=f"e {c} ({unit})")
        ax.legend(fontsize=7)
    return fig


def torque(runs: list[SavedRun]):
    joints = runs[0].meta["joints"]
    fig, at = _grid(len(joints))
    for i, name in enumerate(joints):
        ax = at(0, i)
        for r in runs:
            ax.plot(r.a["t"], r.a["tau"][:, i], lw=0.8, label=r.label(runs))
        ax.set(title=f"control input, joint {name}", xlabel="t (s)", ylabel=f"tau {name} (N m)")
        ax.legend(fontsize=7)
    return fig


def tde(runs: list[SavedRun]):
    """Fig. 3 (soft and hard terms, their TDE errors) and Fig. 5 (injection, TSM torque)."""
    joints = runs[0].meta["joints"]
    fig, at = _grid(len(joints), rows=3, height=2.3)
    for i, name in enumerate(joints):
        for r in runs:
            lab = r.label(runs)
            a = at(0, i)
            a.plot(r.a["t"], r.a["soft"][:, i], lw=0.8, label=f"S, {lab}")
            a.plot(r.a["t"], r.a["tde_error_soft"][:, i], lw=0.8, label=f"S - S(t-L), {lab}")
            b = at(1, i)
            b.plot(r.a["t"], r.a["hard"][:, i], lw=0.8, label=f"H, {lab}")
            b.plot(r.a["t"], r.a["tde_error_hard"][:, i], lw=0.8, label=f"H - H(t-L), {lab}")
            c = at(2, i)
            c.plot(r.a["t"], r.a["injection"][:, i], lw=0.8, label=f"M_bar u0, {lab}")
            c.plot(r.a["t"], r.a["correction"][:, i], lw=0.8, label=f"TSM, {lab}")
        at(0, i).set(title=f"{name}: soft terms (Fig. 3a)", ylabel="N m")
        at(1, i).set(title=f"{name}: hard terms (Fig. 3b)", ylabel="N m")
        at(2, i).set(title=f"{name}: injection, TSM (Fig. 5)", xlabel="t (s)", ylabel="N m")
        for row in range(3):
            at(row, i).legend(fontsize=6)
    return fig


def sweep(folder: Path, param: str | None = None):
    """RMS against a batch parameter: one line per controller and value of the batch's other
    parameters, the mean over the seeds with bars of one standard deviation."""
    rep = summarize(folder)
    params = rep["parameters"]
    if not params:
        raise UserInputError(f"{folder}: the batch has no parameter to plot against")
    varied = [p for p in params if len({json.dumps(g[p]) for g in rep["groups"]}) > 1]
    param = param or (varied or params)[0]
    if param not in params:
        raise UserInputError(
            f"--param {param}: not a parameter of {folder}; one of {', '.join(params)}"
        )
    others = [p for p in varied if p != param]
    cols, unit = columns_and_unit(rep)
    unit = unit or "report unit"
    one_scenario = len({g["scenario"] for g in rep["groups"]}) == 1
    lines = dict.fromkeys(
        (g["scenario"], g["controller"], *(json.dumps(g[o]) for o in others)) for g in rep["groups"]
    )
    fig, at = _grid(len(cols))
    for i, c in enumerate(cols):
        ax = at(0, i)
        for line in lines:
            gs = [
                g
                for g in rep["groups"]
                if (g["scenario"], g["controller"], *(json.dumps(g[o]) for o in others)) == line
                and c in g["rms"]
                and isinstance(g[param], (int, float))
            ]
            gs.sort(key=lambda g: g[param])
            if not gs:
                continue
            name = line[1] if one_scenario else f"{line[0]} {line[1]}"
            name = ", ".join(
                [name]
                + [
                    f"{o} = {show_value(json.loads(v))}"
                    for o, v in zip(others, line[2:], strict=True)
                ]
            )
            ax.errorbar(
                [g[param] for g in gs],
                [g["rms"][c]["mean"] for g in gs],
                yerr=[g["rms"][c]["std"] for g in gs],
                marker="o",
                ms=3,
                capsize=2,
                label=name,
            )
        ax.set(title=f"RMS error {c} against {param}", xlabel=param, ylabel=f"RMS {c} ({unit})")
        ax.legend(fontsize=6)
    fig.suptitle("mean over the seeds, bars: one standard deviation", fontsize=8)
    return fig


def batch(folder: Path):
    """Mean RMS per controller over every run of the batch, with one standard deviation."""
    rep = summarize(folder, [])
    cols, unit = columns_and_unit(rep)
    unit = unit or "report unit"
    fig, at = _grid(len(cols))
    for i, c in enumerate(cols):
        ax = at(0, i)
        gs = [g for g in rep["groups"] if c in g["rms"]]
        x = range(len(gs))
        for k, g in zip(x, gs, strict=True):
            ax.bar(
                k,
                g["rms"][c]["mean"],
                yerr=g["rms"][c]["std"],
                capsize=3,
                label=f"{g['controller']} ({g['runs']} runs)",
            )
        ax.set_xticks(list(x), [g["controller"] for g in gs])
        ax.set(title=f"RMS error {c} over the batch", ylabel=f"RMS {c} ({unit})")
        ax.legend(fontsize=7)
    return fig


def figure(paths: list[str | Path], kind: str, param: str | None = None):
    """The figure of ``kind`` for saved runs (several overlay) or a batch folder."""
    if kind not in KINDS:
        raise UserInputError(f"--kind {kind}: one of {', '.join(KINDS)}")
    paths = [Path(p) for p in paths]
    for p in paths:
        if not p.is_dir():
            raise UserInputError(f"{p}: no such folder (a saved run or a batch results folder)")
    if kind in RUN_KINDS:
        return {"tracking": tracking, "error": error, "torque": torque, "tde": tde}[kind](
            _runs(paths)
        )
    if len(paths) != 1 or not (paths[0] / "results.csv").exists():
        raise UserInputError(f"--kind {kind}: needs one batch folder with results.csv")
    return sweep(paths[0], param) if kind == "sweep" else batch(paths[0])


def comparison(sc, outcomes: dict):
    """``compare --plot``: each controller's tracking error per column, in the report unit."""
    scale, unit = UNITS[sc.unit], UNIT_LABELS[sc.unit]
    cols = list(sc.output.columns)
    fig, at = _grid(len(cols))
    for i, c in enumerate(cols):
        ax = at(0, i)
        for key, res in outcomes.items():
            if hasattr(res, "error"):
                ax.plot(res.t, res.error[:, i] * scale, lw=0.8, label=key)
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set(title=f"{sc.name}: tracking error {c}", xlabel="t (s)", ylabel=f"e {c} ({unit})")
        ax.legend(fontsize=7)
    return fig


def save(fig, path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in (".png", ".pdf"):
        raise UserInputError(f"--output {path}: the file must end in .png or .pdf")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
