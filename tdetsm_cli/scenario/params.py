"""The user-facing scenario parameters: one registry that the CLI options, the batch files'
short names and the sweeps all read.

Each ``Param`` is a short name (the batch alias and the CLI option's Python name), the dotted
scenario key it overrides, its CLI flag (if run and compare offer one), the SI unit, the help
text and, for a sweepable parameter, how a swept value becomes the override: ``"value"`` (the
value itself) or ``"scale"`` (the scenario's value times it), with the unit the sweep reports.

    cli.py         ``_overrides`` and ``scenario_options``: ``CLI`` (flag, help, kind)
    batchfile.py   ``ALIASES`` = ``aliases()``: short name -> dotted key
    studies.py     ``SWEEP_PARAMS`` = ``sweep_params()``: sweep name -> (key, how, unit)

This module imports nothing beyond the standard library: ``tdetsm --help`` reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

# what kind of value a parameter takes (the CLI picks its click type from it):
#   per-joint  one number for every joint, or one per joint     number  one number
#   count      an integer >= 0      step  a number of seconds or "auto"      robot  a name or a path
Kind = Literal["per-joint", "number", "count", "step", "robot"]


@dataclass(frozen=True)
class Param:
    """One user-facing parameter of a scenario."""

    name: str  # short name: batch alias, the CLI option's Python name
    key: str  # dotted scenario key it overrides
    unit: str  # SI unit of the value ("" for a pure number or a name)
    help: str  # the help text (the CLI option's, for those with a flag)
    kind: Kind = "per-joint"
    flag: str = ""  # option of run and compare (and of sweep, if sweepable); "": none
    alias: bool = True  # a short name of batch files ([batch.set], [batch.grid], ...)
    brief: str = ""  # help where the command's own help gives the context (sweep); "": help
    sweep: Literal["value", "scale"] | None = None  # how a swept value becomes the override
    sweep_unit: str = ""  # unit of the swept values as the sweep reports them
    sweep_help: str = ""  # help of the sweep's option

    @property
    def short_help(self) -> str:
        return self.brief or self.help

    @property
    def sweep_name(self) -> str:
        """The sweep's name of the parameter: its flag without the dashes (``m-bar``)."""
        return self.flag[2:] if self.flag else self.name.replace("_", "-")


PARAMS: tuple[Param, ...] = (
    # the options of run and compare, in the order --help lists them
    Param(
        "gamma",
        "control.gamma",
        "",
        "TSM power gamma in [0, 1] (per joint: 0.4,0.6).",
        flag="--gamma",
        sweep="value",
        sweep_help="gamma values: START:STOP:STEP or a list 0,0.2,0.4.",
    ),
    Param(
        "beta",
        "control.beta",
        "(rad/s^2)/(rad/s)^gamma",
        "TSM gain beta >= 0 (per joint: 10,15,20).",
        flag="--beta",
        sweep="value",
        sweep_unit="(rad/s^2)/(rad/s)^gamma",
        sweep_help="beta values (one for every joint).",
    ),
    Param(
        "m_bar",
        "control.m_bar",
        "kg m^2",
        "Diagonal of M_bar, kg m^2, > 0.",
        flag="--m-bar",
        sweep="scale",
        sweep_unit="x scenario M_bar",
        sweep_help="Scales of the scenario's M_bar.",
    ),
    Param(
        "duration",
        "run.duration",
        "s",
        "Trajectory time to simulate, s.",
        kind="number",
        flag="--duration",
    ),
    Param(
        "seed",
        "run.seed",
        "",
        "Sensor-noise seed (default: the scenario's).",
        kind="count",
        flag="--seed",
        alias=False,  # a batch file gives its seeds in [batch] seeds
    ),
    Param(
        "plant_step",
        "plant.step",
        "s",
        "Plant integration step, s, dividing L; "
        "or auto (RK4: resolves the fastest viscous mode; the default).",
        kind="step",
        flag="--plant-step",
    ),
    Param(
        "payload",
        "robot.payload",
        "kg",
        "Point mass at the end effector, kg (plant only; "
        "0 to the robot's robot.payload_max). compare adds it as one more row.",
        kind="number",
        flag="--payload",
        brief="Point mass at the end effector, kg (plant only).",
    ),
    Param(
        "robot",
        "robot.urdf",
        "",
        "Robot: a name from `tdetsm robots` "
        "or a .urdf path (sets robot.urdf; e.g. tdetsm run track --robot panda).",
        kind="robot",
        flag="--robot",
        alias=False,  # a batch file writes robot.urdf
        brief="Robot: a name from `tdetsm robots` or a .urdf path (sets robot.urdf).",
    ),
    Param(
        "delay",
        "actuator.delay",
        "s",
        "Actuator delay, s, in [0, 2 L]: tau_k acts from t_k + delay.",
        kind="number",
        flag="--delay",
        sweep="value",
        sweep_unit="s",
        sweep_help="Actuator delays, s, each in [0, 2 L].",
    ),
    Param(
        "latency",
        "sensor.latency",
        "s",
        "Sensor latency, s, a whole number of periods: y_k = Q(q(t_k - latency)).",
        kind="number",
        flag="--latency",
    ),
    Param(
        "bandwidth",
        "actuator.bandwidth",
        "rad/s",
        "Bandwidth of a first-order torque loop, rad/s, >= 1/(100 L).",
        kind="number",
        flag="--bandwidth",
    ),
    # short names of batch files only
    Param("k_p", "control.k_p", "1/s^2", "Position gain K_P, 1/s^2, >= 0."),
    Param("k_d", "control.k_d", "1/s", "Velocity gain K_D, 1/s, >= 0."),
    Param(
        "lpf_cutoff",
        "control.lpf_cutoff",
        "rad/s",
        "Cut-off alpha of the tsm-lpf torque filter (35), rad/s, > 0.",
        kind="number",
    ),
    Param("period", "control.period", "s", "Control period L, s, > 0.", kind="number"),
    Param(
        "hold",
        "startup.hold",
        "s",
        "Start-up hold before t = 0, s, a whole number of periods.",
        kind="number",
    ),
)

BY_NAME: dict[str, Param] = {p.name: p for p in PARAMS}
CLI: tuple[Param, ...] = tuple(p for p in PARAMS if p.flag)  # run's and compare's options
SWEEPABLE: tuple[Param, ...] = tuple(p for p in PARAMS if p.sweep)


def aliases() -> dict[str, str]:
    """Batch files' short names: name -> dotted scenario key."""
    return {p.name: p.key for p in PARAMS if p.alias}


def sweep_params() -> dict[str, tuple[str, str, str]]:
    """Sweep parameters: sweep name -> (dotted key, "value" or "scale", unit of the values)."""
    return {p.sweep_name: (p.key, p.sweep, p.sweep_unit) for p in SWEEPABLE if p.sweep}
