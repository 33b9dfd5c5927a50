"""What the report page of ``tdetsm reproduce --html`` shows, gathered; reportpage.py renders it.

``gather(workers)`` runs the reproduction once (``studies.reproduce_runs``: every table, both
gamma sweeps and the Simulation One runs of Figs. 3 and 5, in one pool) and keeps:

- ``report``: the reproduction's result, the dict ``reproduce --json`` prints;
- ``figures``: PNGs drawn by plots.py from those same runs (the ``compare --plot`` figure of
  each table, the ``tde`` figure of the Simulation One runs, the gamma sweeps);
- ``calibration``: the Coulomb levels fitted to each Hsia row, as the scenario files hold them,
  beside the Hsia row they give in this reproduction;
- ``choices``: the settings the paper leaves open, with their values read from the scenarios
  as loaded (docs/experiments.md, "Choices where the paper is silent");
- ``versions``: tdetsm's, Pinocchio's, NumPy's and Python's (``saved.versions``);

and, for each item, the command that reproduces it.  Nothing here writes HTML or files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np

from ..loop.simulation import SimulationResult
from ..results.batchfile import lookup, show_value
from ..results.saved import versions as installed_versions
from ..studies import studies
from . import plots

# Figs. 3 and 5: (scenario, controller, the folder `tdetsm run --out` saves it in)
FIGURE_RUNS = (
    ("sim-one-soft", "tsm", "runs/sim-one-soft"),
    ("sim-one", "tsm", "runs/sim-one"),
    ("sim-one", "jin", "runs/sim-one-jin"),
)


@dataclass(frozen=True)
class Figure:
    """One embedded figure: ``place`` says where it goes (``sim-one``, ``table:NAME`` or
    ``sweep:NAME``), ``commands`` make it (or its numbers) again."""

    key: str
    place: str
    title: str
    caption: str
    commands: tuple[str, ...]
    png: bytes


@dataclass(frozen=True)
class Content:
    report: dict  # studies.reproduce's result: what `reproduce --json` prints
    figures: list[Figure]
    calibration: list[dict]
    choices: list[dict]
    versions: dict
    commands: dict[str, str]  # "table:NAME" / "sweep:NAME" -> the command behind it
    seconds: float  # the runs and the figures, wall time
    made: str  # when, UTC, ISO 8601 to the second


def values_option(values: list[float]) -> str:
    """A sweep's values as ``--gamma`` takes them: START:STOP:STEP when evenly spaced."""
    if len(values) > 2:
        steps = np.diff(values)
        if np.allclose(steps, steps[0], rtol=1e-9, atol=1e-12) and steps[0] > 0:
            return f"{values[0]:g}:{values[-1]:g}:{float(steps[0]):g}"
    return ",".join(f"{v:g}" for v in values)


def table_command(name: str, payload: float | None) -> str:
    return f"tdetsm compare {name}" + (f" --payload {payload:g}" if payload is not None else "")


def gather(workers: int | None = None) -> Content:
    """Run the reproduction with the figures' runs, draw the figures; the page's content."""
    start = time.perf_counter()
    made = datetime.now(UTC).replace(microsecond=0).isoformat()
    runs = studies.reproduce_runs(
        workers=workers, extra=[(name, controller) for name, controller, _ in FIGURE_RUNS]
    )
    rep = runs.report
    commands: dict[str, str] = {}
    figures: list[Figure] = [_tde_figure(runs.extra)]
    for (name, _, payload), (sc, outcomes), table in zip(
        studies.REPRODUCE, runs.tables, rep["tables"], strict=True
    ):
        command = table_command(name, payload)
        commands[f"table:{name}"] = command
        figures.append(
            Figure(
                key=f"errors-{name}",
                place=f"table:{name}",
                title=f"{table['title']}: tracking error against time",
                caption=(
                    f"Each controller's error on {name}, in {table['unit']}: the runs of the "
                    "table above. "
                    + ("The paper's Fig. 7 (c), (d). " if name == "sim-two" else "")
                    + "Times before 0 are the start-up hold."
                ),
                commands=(f"{command} --plot {name}.png",),
                png=plots.png(plots.comparison(sc, outcomes)),
            )
        )
    for (name, fig), sweep in zip(studies.REPRODUCE_SWEEPS, rep["sweeps"], strict=True):
        command = f"tdetsm sweep {name} --gamma {values_option(sweep['values'])}"
        commands[f"sweep:{name}"] = command
        figures.append(
            Figure(
                key=f"sweep-{name}",
                place=f"sweep:{name}",
                title=f"{fig}: RMS error against gamma, {name}",
                caption=(
                    "The proposed control's RMS error per axis at each gamma, gains otherwise "
                    "unchanged; gamma = 0 is the sliding-mode law (33), gamma = 1 Jin's (32). "
                    "Ringed: our smallest RMS; dotted: the paper's best gamma."
                ),
                commands=(command,),
                png=plots.png(plots.sweep_report(sweep)),
            )
        )
    scenarios = {sc.name: sc for sc, _ in runs.tables} | {sc.name: sc for sc, _, _ in runs.extra}
    return Content(
        report=rep,
        figures=figures,
        calibration=calibration(runs.tables, rep["tables"]),
        choices=choices(scenarios),
        versions=installed_versions(),
        commands=commands,
        seconds=time.perf_counter() - start,
        made=made,
    )


def _tde_figure(extra: list) -> Figure:
    """Figs. 3 and 5: the ``tde`` figure of the Simulation One runs, side by side."""
    done = [
        (sc, result, folder)
        for (sc, _, result), (_, _, folder) in zip(extra, FIGURE_RUNS, strict=True)
        if isinstance(result, SimulationResult)
    ]
    lost = [
        f"{c} on {n}"
        for (n, c, _), (_, _, r) in zip(FIGURE_RUNS, extra, strict=True)
        if not isinstance(r, SimulationResult)
    ]
    runs: list[plots.SavedRun] = [
        plots.ResultRun(sc, result, folder.rsplit("/", 1)[-1]) for sc, result, folder in done
    ]
    sim_one = next(sc for sc, _, _ in extra if sc.name == "sim-one")
    gamma = show_value(float(sim_one.gains.gamma[0]))  # the proposed control's, on sim-one
    saves = [
        f"tdetsm run {name} --out {folder}"
        + ("" if controller == "tsm" else f" --controller {controller}")
        for name, controller, folder in FIGURE_RUNS
    ]
    return Figure(
        key="tde-sim-one",
        place="sim-one",
        title="Figs. 3 and 5: the TDE errors and the TSM term, Simulation One",
        caption=(
            f"A column per run: the proposed control (gamma = {gamma}) without Coulomb friction "
            "(sim-one-soft), with it (sim-one), and Jin's law (gamma = 1) with it. Rows: the "
            "soft terms S and their TDE error S - S(t-L) (Fig. 3a), the hard terms H (Coulomb "
            "friction) and theirs (Fig. 3b), the injection M_bar u0 and the TSM torque "
            "M_bar beta sig(s)^gamma (Fig. 5: (a) the first column, (b) the others)."
            + (f" Not drawn, the run did not finish: {', '.join(lost)}." if lost else "")
        ),
        commands=(*saves, "tdetsm plot " + " ".join(f for _, _, f in FIGURE_RUNS) + " --kind tde"),
        png=plots.png(plots.tde(runs)),
    )


def calibration(tables: list, reps: list[dict]) -> list[dict]:
    """Per table whose friction was fitted (it has the paper's Hsia row): the fitted Coulomb
    levels and the breakaway levels as its scenario holds them, and the Hsia row they give."""
    out = []
    for (sc, _), rep in zip(tables, reps, strict=True):
        target = sc.paper.get("rms", {}).get("hsia")
        if not target:
            continue
        hsia = next((r for r in rep["rows"] if r["controller"] == "hsia"), None)
        ours = hsia["rms"] if hsia and hsia["status"] == "ok" else None
        out.append(
            {
                "scenario": sc.name,
                "title": rep["title"],
                "joints": list(sc.robot.joint_names),
                "columns": rep["columns"],
                "unit": rep["unit"],
                "coulomb": sc.friction.coulomb.tolist(),
                "static": sc.friction.static.tolist(),
                "viscous": sc.friction.viscous.tolist(),
                "hsia": ours,
                "paper_hsia": list(target),
                "residual_percent": (
                    [100.0 * (a / b - 1.0) for a, b in zip(ours, target, strict=True)]
                    if ours
                    else None
                ),
                "command": f"tdetsm calibrate {sc.name}",
            }
        )
    return out


# The settings the paper leaves open (docs/experiments.md, "Choices where the paper is silent"):
# (topic, our choice, the scenario keys that hold it, the scenarios it is read from).  A key
# "F_s / F_c" is the breakaway ratio, from the loaded friction, to 2 decimals.
PAPER_SCENARIOS = ("sim-one", "sim-two", "scara-circle", "scara-chaotic", "puma")
CHOICES: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    (
        "start-up",
        "The controller starts cold (tau_{t-L} = 0, the arm at rest at its first sample) and "
        "holds the first point before t = 0; RMS counts t >= 0, the hold excluded.",
        ("startup.hold",),
        PAPER_SCENARIOS,
    ),
    (
        "plant integrator",
        "RK4 between stick/slip events, events located in the step; the step is the longest "
        "within 1 % of a 10x finer run.",
        ("plant.integrator", "plant.step"),
        PAPER_SCENARIOS,
    ),
    (
        "friction shape",
        "Stick-slip: breakaway F_s above the Coulomb level F_c, falling to it over the "
        "Stribeck velocity; the paper's simulations have plain Coulomb friction (F_s = F_c).",
        ("F_s / F_c", "friction.stribeck_velocity"),
        PAPER_SCENARIOS,
    ),
    (
        "Simulation One gains",
        "M_bar is half the arm's inertia (1.0 kg m^2), beta Simulation Two's value; the run "
        "lasts two periods.",
        ("control.m_bar", "control.beta", "run.duration"),
        ("sim-one",),
    ),
    (
        "Simulation Two period",
        "Not stated: 1 ms, as in Simulation One.",
        ("control.period",),
        ("sim-two",),
    ),
    (
        "tsm-lpf cut-off",
        "The low-pass filter of eqs. (35)-(36), rad/s (only the tsm-lpf controller uses it).",
        ("control.lpf_cutoff",),
        PAPER_SCENARIOS,
    ),
    (
        "SCARA circle",
        "Fig. 9 is not in the text: centre and radius (m) inside the workspace, elbow up, one "
        "lap in 4 s as a rest-to-rest quintic in angle.",
        ("trajectory.centre", "trajectory.radius", "trajectory.elbow"),
        ("scara-circle",),
    ),
    (
        "Lu trajectory",
        "The chaotic states scaled to rad, native time slowed, blended in from rest.",
        ("trajectory.gain", "trajectory.time_scale", "trajectory.blend", "run.duration"),
        ("scara-chaotic",),
    ),
    (
        "PUMA trajectory",
        "Fig. 17 is not in the text: quintics 0 -> +30 -> -30 -> 0 deg on every joint.",
        ("trajectory.times", "trajectory.positions_deg"),
        ("puma",),
    ),
    (
        "PUMA drive",
        "The PUMA 560's rotor inertia through the 120:1 gear (kg m^2), its joint-referred "
        "viscous friction (N m s/rad).",
        ("robot.armature", "friction.viscous"),
        ("puma",),
    ),
    (
        "encoders",
        "The measurement error is the encoders' quantization (mid-tread, at the motor).",
        ("sensor.counts_per_rev", "sensor.gear_ratio"),
        ("scara-circle", "puma"),
    ),
    (
        "payload",
        "A point mass at this frame, in the plant only (the controller is not told).",
        ("robot.payload_frame",),
        ("puma",),
    ),
    (
        "signs of eq. (38)",
        "Friction opposes the motion and the spring restores (the printed signs push along "
        "the motion).",
        (),
        (),
    ),
    (
        "Section 5.2.1",
        "The printed C(q, qdot) qdot has qdot2^2 where the derivation gives qdot1^2; the "
        "plant uses the corrected form.",
        (),
        (),
    ),
    (
        "discrete control",
        "e_dot = qd_d - (y_t - y_{t-L}) / L; qdd_{t-L} by eq. (14); s by eq. (3) with a "
        "trapezoidal integral; the torque fed back is the applied (saturated) one; no "
        "computation delay.",
        (),
        (),
    ),
    (
        "errors",
        "The true error q_d - q at the control instants (the plant's position, not the "
        "measurement); in X and Y, forward kinematics of the tool frame.",
        (),
        (),
    ),
)


def choices(scenarios: dict) -> list[dict]:
    """The CHOICES with their values, {key: {scenario: value as text}}, read from the
    scenarios as loaded (a key a scenario does not set is left out)."""
    out = []
    for topic, text, keys, names in CHOICES:
        values: dict[str, dict[str, str]] = {}
        for key in keys:
            for name in names:
                sc = scenarios.get(name)
                if sc is None:
                    continue
                if key == "F_s / F_c":
                    ratio = np.divide(
                        sc.friction.static,
                        sc.friction.coulomb,
                        out=np.ones_like(sc.friction.static),
                        where=sc.friction.coulomb > 0,
                    )
                    # to 2 decimals: the files hold F_s to 4 digits (1.3 x 3.535 = 4.596)
                    shown = [round(float(x), 2) for x in ratio]
                    value = show_value(shown[0] if len(set(shown)) == 1 else shown)
                else:
                    got = lookup(sc.raw, key)
                    if got is None:
                        continue
                    value = show_value(got)
                values.setdefault(key, {})[name] = value
        out.append({"topic": topic, "choice": text, "values": values})
    return out
