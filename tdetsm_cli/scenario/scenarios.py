"""Scenarios: TOML files in ``scenarios/``, validated on load into a ``Scenario``.

A scenario file is read into plain tables, checked key by key (unknown keys, wrong types and
out-of-range values are refused with the file, the key and what is allowed) and turned into
the plant, sensor, controller and trajectory objects a run needs.  All values inside are SI;
the only non-SI inputs are named as such (``positions_deg``), converted here.

A file may start from another with ``extends = "NAME"``: tables merge key by key, the
child's values win; a table whose ``kind`` the child changes (a trajectory) is replaced
whole.  Command-line and Python overrides are dotted keys (``{"control.gamma": 0.6}``)
applied before validation, so they are checked the same way; their short names (``gamma``,
``--m-bar``) are the registry's, params.py.

``_build`` reads the tables in order, one reader each: ``_read_robot``, ``_read_control``,
``_read_plant``, ``_read_friction``, ``_read_disturbance``, ``_read_sensor``,
``_read_actuator``, ``_read_trajectory``, ``_read_startup``, ``_read_run``, ``_read_report``,
``_read_paper``; a reader takes its table (``_Table``) and what it needs of earlier ones.
The RK4 plant step is the plant's answer (plantstep.choose_step) and the ``moves``
trajectory is planned in trajectories.py; this module reads and checks the keys.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..control.controllers import CONTROLLERS, Gains
from ..errors import RobotError, ScenarioError, UserInputError
from ..model.actuator import Actuator
from ..model.disturbance import Constant, Disturbance, Sine, Spring
from ..model.drive import Drive
from ..model.friction import JointFriction, too_many_dry_joints
from ..model.robots import Robot, load_robot, with_armature, with_payload
from ..model.sensors import Encoder, encoder_resolution
from ..model.trajectories import (
    DecayingSine,
    LuChaotic,
    PlanarCircle,
    QuinticSegments,
    Trajectory,
    plan_moves,
)
from ..plant.plantstep import StepError, choose_step
from . import paths
from .catalog import (  # noqa: F401 (the API offers them here too)
    list_scenarios,
    merge,
    read_merged,
    resolve_scenario,
    scenario_names,
)
from .paths import data_dir, show_path

UNITS = {"rad": 1.0, "mrad": 1e3, "urad": 1e6, "deg": 180.0 / math.pi, "mdeg": 180e3 / math.pi}
LENGTH_UNITS = {"m": 1.0, "mm": 1e3, "um": 1e6}
UNIT_LABELS = {
    "rad": "rad",
    "mrad": "1e-3 rad",
    "urad": "1e-6 rad",
    "deg": "deg",
    "mdeg": "1e-3 deg",
    "m": "m",
    "mm": "1e-3 m",
    "um": "1e-6 m",
}
UNITS.update(LENGTH_UNITS)

# The size of one run, checked on load before anything is sampled, planned or allocated.
# A run logs ~16 float64 arrays of (control periods, joints): states, references, torques, TDE
# terms, noise, errors.  Measured: 185 B of peak memory per sample (a control period of a
# joint) on sim-two over 500 s; counted as 192 B.
LOG_BYTES_PER_SAMPLE = 192
# At most 10 million samples (control periods x joints) per run: 1.8 GiB of logs, under the
# ~2 GB one run may take (a batch runs one per worker).  The most of the shipped runs, `track`
# on kinova (60 s at 1 ms, 6 joints), is 358 194: 28 times fewer; sim-two may run 5 000 s.
MAX_SAMPLES = 10_000_000
# At most 100 million plant steps x joints per run: a plant step of a 2-joint arm takes ~3 us,
# so minutes, not days.  The most of the shipped runs, `track` on so100 (36 s, 12 "auto" RK4
# steps per period, 6 joints), is 2.6 million: 38 times fewer.
MAX_PLANT_STEPS = 100_000_000
# kind = "lu": DOP853 at 1e-12 integrates time_scale x duration units of the Lu system, with
# a dense output kept whole: ~25 ms and ~3 MB per unit.  At most 100 (scara-chaotic needs 2).
MAX_LU_SPAN = 100.0
# [sensor] latency: at most 1000 control periods (1 s at 1 ms), beyond any bus or filter
MAX_LATENCY = 1000


@dataclass(frozen=True)
class Output:
    """The space tracking errors are reported in: the joints, or a frame's world position.

    space : "joint" or "cartesian".  columns : joint names, or the world axes ("X", "Y", "Z").
    frame : the frame whose position is compared (cartesian only), from forward kinematics of
    the true and of the desired joint positions.  model : the arm's Pinocchio model for that.
    """

    space: str
    columns: tuple[str, ...]
    frame: str | None = None
    model: Any = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything a run needs, SI units."""

    name: str
    description: str
    path: Path
    robot: Robot
    friction: JointFriction
    disturbance: Disturbance
    encoder: Encoder
    actuator: Actuator  # torque limit, delay, bandwidth
    gains: Gains
    controllers: tuple[str, ...]  # the rows of `compare`
    proposed: str  # the row the others are compared with
    trajectory: Trajectory
    duration: float  # s, trajectory time simulated after the start-up hold
    plant_step: float  # s
    hold: float  # s, start-up hold phase before t = 0 (0: cold start at t = 0)
    seed: int
    unit: str  # report unit key of UNITS (of a revolute joint's column, in joint space)
    settle_time: float  # s, "after start-up" RMS counts t >= settle_time
    divergence_error: float  # rad
    output: Output  # the space errors are reported in
    paper: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict)  # the merged, overridden TOML tables
    payload: float = 0.0  # kg at robot.payload_frame, in the plant only
    integrator: str = (
        "rk4-events"  # "rk4-events" (eventplant.py) or "moreau" (first order, plant.py)
    )
    options: dict = field(default_factory=dict)  # control.options: a plug-in controller's options
    laws: dict = field(default_factory=dict)  # registry.py's laws: name -> resolved own gains
    # [league]: the paper's family tuned with the laws' budget, as overrides (league.py only)
    league: dict = field(default_factory=dict)
    drive: Drive | None = None  # [drive]: a two-mass drive train per joint (drivetrain.py)
    # the friction table's levels before friction.scale: the nominal friction a model-based
    # baseline identifies (friction.scale is the plant's departure from it, which the
    # league and robustness draw and the baselines do not see)
    friction_table: JointFriction | None = None
    length_unit: str = "mm"  # report.length_unit: a prismatic joint's column, joint space
    # the parts its costly readers built (the arm, the control, the trajectory and its checks,
    # the plant step), keyed by the tables they were read from: a variant takes them over
    parts: dict = field(default_factory=dict, compare=False, repr=False)

    def shared(self, name: str, make: Callable[[], Any]) -> Any:
        """One of this scenario's run inputs (its instants, its reference samples, the
        reference's frame positions), made once and shared, read-only, by every variant that
        keeps its trajectory and time grid; made afresh where the scenario has no parts (one
        unpickled in a worker)."""
        holder = self.parts.get(RUN_INPUTS)
        if holder is None:
            return make()
        if name not in holder:
            holder[name] = _read_only(make())
        return holder[name]

    def __getstate__(self) -> dict:
        """Pickled (to a worker process) without its parts: they are this process's."""
        return dict(self.__dict__, parts={})

    def variant(self, overrides: dict[str, Any], origin: dict[str, str] | None = None) -> Scenario:
        """This scenario with dotted keys set (``{"control.gamma": 0.4}``), validated as
        ``load_scenario`` would with those overrides, from its own tables: no scenario file is
        read, and the parts whose tables the overrides leave alone are taken over, not built
        again (the same arm, trajectory and plant step objects).  ``origin`` names where each
        key came from, for the errors."""
        raw = _apply_overrides(self.raw, overrides)
        return _built(self.path, raw, dict(origin or {}), self)

    @property
    def column_kinds(self) -> tuple[str, ...]:
        """Per output column, "angle" (a revolute joint's error) or "length" (a prismatic
        joint's, or a frame's position along an axis)."""
        if self.output.space == "cartesian":
            return ("length",) * len(self.output.columns)
        return tuple("length" if p else "angle" for p in self.robot.prismatic)

    @property
    def column_unit_keys(self) -> list[str]:
        """Per output column, its report unit (a key of UNITS): report.unit for an angle (or
        any column of a cartesian report), report.length_unit for a prismatic joint's length."""
        lengths = self.unit if self.output.space == "cartesian" else self.length_unit
        return [lengths if k == "length" else self.unit for k in self.column_kinds]

    @property
    def column_scales(self) -> np.ndarray:
        """Per output column, the factor from SI (rad, m) to its report unit."""
        return np.array([UNITS[u] for u in self.column_unit_keys])

    @property
    def column_units(self) -> list[str]:
        """Per output column, the label of its unit ("1e-3 deg", "1e-3 m")."""
        return [UNIT_LABELS[u] for u in self.column_unit_keys]

    @property
    def unit_label(self) -> str:
        """The report's unit as the tables title it: one label, or where prismatic joints'
        columns are lengths, both and which columns are which."""
        units = self.column_units
        if len(set(units)) == 1:
            return units[0]
        slides = [
            c for c, k in zip(self.output.columns, self.column_kinds, strict=True) if k == "length"
        ]
        return f"{UNIT_LABELS[self.unit]}; {UNIT_LABELS[self.length_unit]} for {', '.join(slides)}"

    @property
    def effort_units(self) -> list[str]:
        """Per joint, the unit of its torque: N m (revolute) or N (prismatic: a force)."""
        return ["N" if p else "N m" for p in self.robot.prismatic]

    @property
    def n(self) -> int:
        """Number of joints of the robot (robot.lock's removed)."""
        return self.robot.n

    @property
    def torque_limit(self) -> np.ndarray:
        """N m per joint; inf = no saturation."""
        return self.actuator.torque_limit

    @property
    def substeps(self) -> int:
        """Plant steps per control period."""
        return int(round(self.gains.period / self.plant_step))


# ---------------------------------------------------------------------------------------
# Finding the files and following their extends chains (in a loop, at most paths.MAX_EXTENDS
# files): catalog.py (numpy-free, for `tdetsm list`).  Each file is read by paths.read_toml
# (size, encoding and nesting checked before tomllib); the overrides are applied here.


def read_toml(path: Path) -> dict:
    """A scenario file's tables; ScenarioError naming the file if it cannot be read."""
    return paths.read_toml(path, ScenarioError, "scenario file")


def _apply_overrides(raw: dict, overrides: dict[str, Any]) -> dict:
    """``raw`` with the dotted keys set; the tables along each key's path are copied, so that
    ``raw`` (a loaded scenario's, which its variants start from) stays as it was."""
    raw = dict(raw)
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        table = raw
        for k in keys[:-1]:
            inner = table.get(k, {})
            if not isinstance(inner, dict):
                raise ScenarioError(paths.printable(f"override {dotted}: {k} is not a table"))
            table[k] = inner = dict(inner)
            table = inner
        table[keys[-1]] = value
    return raw


# ---------------------------------------------------------------------------------------
# Validation


_MISSING = object()


class _Table:
    """Reads one TOML table, checking each key; ``done()`` refuses keys nobody asked for."""

    def __init__(self, file: Path, where: str, table: Any, origin: dict[str, str], n: int = 0):
        if not isinstance(table, dict):
            raise ScenarioError(f"{show_path(file)}: {where}: must be a table, got {_show(table)}")
        self.file, self.where, self.table, self.origin, self.n = file, where, table, origin, n
        self.used: set[str] = set()

    def loc(self, key: str) -> str:
        dotted = f"{self.where}.{key}" if self.where else key
        src = self.origin.get(dotted)
        dotted = paths.printable(str(dotted))  # a key may hold a newline: one line still
        return f"{dotted} (from {src})" if src else dotted

    def fail(self, key: str, msg: str) -> ScenarioError:
        return ScenarioError(f"{show_path(self.file)}: {self.loc(key)}: {paths.printable(msg)}")

    def has(self, key: str) -> bool:
        """Whether the table gives ``key``, which is then one it allows (``done`` says so)."""
        self.used.add(key)
        return key in self.table

    def get(self, key: str, default: Any = _MISSING) -> Any:
        self.used.add(key)
        if key not in self.table:
            if default is _MISSING:
                raise self.fail(key, "missing (required)")
            return default
        return self.table[key]

    def number(self, key, default=_MISSING, *, lo=None, hi=None, lo_open=False) -> float:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {_show(value)}")
        value = float(value)
        _check_range(self, key, np.array([value]), lo, hi, lo_open, value)
        return value

    def optional_number(self, key, **limits) -> float | None:
        """A number that may be absent (None then), checked like ``number``."""
        if key not in self.table:
            self.used.add(key)
            return None
        return self.number(key, **limits)

    def integer(self, key, default=_MISSING, *, lo=None) -> int:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {_show(value)}")
        if lo is not None and value < lo:
            raise self.fail(key, f"must be >= {lo}, got {value}")
        return value

    def string(self, key, default=_MISSING, *, choices=None) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {_show(value)}")
        if not value.isprintable():  # it is printed: a terminal would act on the codes
            raise self.fail(key, f"must be printable text (no control characters), got {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"must be one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    def vector(self, key, default=_MISSING, *, lo=None, hi=None, lo_open=False) -> np.ndarray:
        """A per-joint value: one number for every joint, or a list of n numbers."""
        value = self.get(key, default)
        arr = _as_vector(value, self.n)
        if arr is None:
            raise self.fail(
                key,
                f"must be a number or a list of {self.n} numbers (one per joint), "
                f"got {_show(value)}",
            )
        _check_range(self, key, arr, lo, hi, lo_open, value)
        return arr

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            allowed = ", ".join(sorted(self.used))
            raise self.fail(unknown[0], f"unknown key (allowed here: {allowed})")


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _as_vector(value: Any, n: int) -> np.ndarray | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, np.ndarray) and value.shape == (n,):
        return value.astype(float)
    if isinstance(value, (int, float)):
        return np.full(n, float(value))
    if (
        isinstance(value, list)
        and len(value) == n
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    ):
        return np.array(value, dtype=float)
    return None


def _check_range(t: _Table, key, arr, lo, hi, lo_open, shown) -> None:
    if not np.all(np.isfinite(arr)):
        raise t.fail(key, f"must be finite, got {_show(shown)}")
    if lo is not None and (np.any(arr <= lo) if lo_open else np.any(arr < lo)):
        bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
        if hi is not None:
            bound = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise t.fail(key, f"must be {bound}, got {_show(shown)}")
    if hi is not None and np.any(arr > hi):
        lo_txt = f"{'(' if lo_open else '['}{lo:g}, " if lo is not None else "<= "
        bound = f"in {lo_txt}{hi:g}]" if lo is not None else f"<= {hi:g}"
        raise t.fail(key, f"must be {bound}, got {_show(shown)}")


def load_scenario(
    name_or_path: str | Path,
    overrides: dict[str, Any] | None = None,
    origin: dict[str, str] | None = None,
) -> Scenario:
    """Load and validate a scenario by shipped name (``"sim-two"``) or TOML path.

    ``overrides`` are dotted keys (``{"control.gamma": 0.6, "run.seed": 3}``) applied on top
    of the file before validation; ``origin`` optionally names where each came from (the CLI
    passes ``{"control.gamma": "--gamma"}``) so that errors point at the option.
    """
    path = resolve_scenario(name_or_path)
    raw = read_merged(path, {path.resolve()})
    raw = _apply_overrides(raw, overrides or {})
    origin = dict(origin or {})
    return _built(path, raw, origin)


def scenario_from_raw(path: str | Path, raw: dict) -> Scenario:
    """A scenario from its merged, overridden tables (``Scenario.raw``, as a saved run keeps
    them); ``path`` is the file it came from (relative URDF paths resolve from there)."""
    return _built(Path(path), merge(raw, {}), {})


def _built(path: Path, raw: dict, origin: dict, base: Scenario | None = None) -> Scenario:
    """``_build``, with a last defence: values every key's check let through but the physics
    cannot take (an overflow, a trajectory the integrator cannot follow) are one line naming
    the file, not a traceback.  A floating-point overflow, division by zero or invalid
    operation while building raises, rather than warning on stderr and building from inf."""
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):  # FloatingPointError
            return _build(path, raw, origin, base)
    except (ArithmeticError, ValueError, IndexError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(
            f"{show_path(path)}: cannot be built from its values "
            f"({type(exc).__name__}: {paths.printable(str(exc))[:200]}); check the values of "
            "its trajectory, friction, drive and gains"
        ) from None


def _label(path: Path) -> Path:
    """How errors name a file: shipped scenarios as scenarios/NAME.toml."""
    shipped = data_dir("scenarios")
    try:
        return Path("scenarios") / path.resolve().relative_to(shipped.resolve())
    except ValueError:
        return path


RUN_INPUTS = "run inputs"  # Scenario.parts' holder of the values Scenario.shared makes


def _read_only(value: Any) -> Any:
    """``value`` (an array, or a tuple of them) made read-only: shared between runs."""
    for a in value if isinstance(value, tuple) else (value,):
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
    return value


def _key(*deps: Any) -> str:
    """What a part was built from, as text: TOML tables and plain values (an object built
    earlier by its id, which the scenario's parts keep alive)."""

    def plain(o: Any) -> Any:
        return o.tolist() if hasattr(o, "tolist") else f"<{type(o).__name__} {id(o)}>"

    return json.dumps(deps, sort_keys=True, default=plain)


def _build(path: Path, raw: dict, origin: dict[str, str], base: Scenario | None = None) -> Scenario:
    """The tables read in order, each by its reader (a later table may need an earlier one's
    values: the control period, the arm, the trajectory's end).  The costly parts are taken
    from ``base`` (a scenario this one is a variant of) where they were built from the same
    tables and values."""
    file = _label(path)
    parts: dict[str, Any] = {}
    before = base.parts if base is not None else {}

    def part(name: str, deps: tuple, build: Callable[[], Any]) -> Any:
        key = f"{name} {_key(str(path), *deps)}"
        parts[key] = before[key] if key in before else build()
        return parts[key]

    # the file was checked when read; the overrides and a saved run's tables (JSON, whose
    # integers have no bound) are checked here: depth, and integers within 64 bits
    problem = paths.check_tree(raw, paths.MAX_NESTING)
    if problem:
        raise ScenarioError(f"{show_path(file)}: {problem}")
    top = _Table(file, "", raw, origin)
    name = top.string("name", path.stem)
    description = top.string("description", "")

    def table(where: str, n: int = 0, default: Any = _MISSING) -> _Table:
        return _Table(file, where, top.get(where, default), origin, n)

    arm = part("robot", (top.get("robot", None),), lambda: _read_robot(table("robot"), path))
    robot, n = arm.robot, arm.robot.n
    control = part(
        "control",
        (top.get("control", None), name, arm),
        lambda: _read_control(table("control", n), path, name, arm),
    )
    period = control.gains.period
    pt = table("plant", default={})
    integrator, step = _read_plant(pt, period)
    friction, friction_table = _read_friction(table("friction", n, {}), robot)
    dt = table("drive", n, {})
    drive = _read_drive(dt, robot, integrator) if top.has("drive") else None
    disturbance = _read_disturbance(top, n)
    encoder = _read_sensor(table("sensor", n, {}), period)
    actuator = _read_actuator(table("actuator", n, {}), robot, period)
    tt = top.get("trajectory", None)
    reference, traj_end = part(
        "trajectory",
        (tt, arm, period),
        lambda: _read_trajectory(table("trajectory", n), arm, period),
    )
    hold = _read_startup(table("startup", default={}), period, n)
    rt = table("run", default={})
    duration, seed = _read_run(rt, period, traj_end, hold, n)
    # the samples are counted: now it may be sampled, and held to the joint limits
    trajectory = part("reference", (tt, arm, period, duration), lambda: reference(duration))
    part(
        "joint limits",
        (trajectory, hold, duration, period),
        lambda: _check_joint_limits(
            file,
            robot,
            trajectory,
            hold,
            duration,
            period,
            {k: v for k, v in origin.items() if k.startswith(("trajectory.", "run.", "startup."))},
        ),
    )
    rep = _read_report(table("report", default={}), arm)
    league = _read_league(table("league", n, {}))
    paper = top.get("paper", {})
    _read_paper(_Table(file, "paper", paper, origin), len(rep.output.columns))
    top.done()
    # the runs' inputs (Scenario.shared): one holder per trajectory and time grid
    parts[RUN_INPUTS] = part("run inputs", (trajectory, hold, duration, period), dict)
    if integrator == "rk4-events":
        tables = tuple(top.get(k, None) for k in ("plant", "friction", "drive"))
        plant_step = part(
            "plant step",
            (*tables, arm, trajectory, period, duration),
            lambda: _rk4_step(pt, step, period, robot, friction, trajectory, duration, drive),
        )
    else:
        plant_step = float(step)  # a number of seconds: "auto" is refused for moreau
    _check_plant_steps(
        pt,
        rt,
        pt.has("step"),
        int(round((hold + duration) / period)),
        int(round(period / plant_step)),
        n,
    )

    return Scenario(
        name=name,
        description=description,
        path=path,
        robot=robot,
        friction=friction,
        friction_table=friction_table,
        disturbance=disturbance,
        encoder=encoder,
        actuator=actuator,
        gains=control.gains,
        controllers=control.controllers,
        proposed=control.proposed,
        trajectory=trajectory,
        duration=duration,
        plant_step=plant_step,
        hold=hold,
        seed=seed,
        unit=rep.unit,
        length_unit=rep.length_unit,
        settle_time=rep.settle_time,
        divergence_error=rep.divergence_error,
        paper=paper,
        raw=raw,
        output=rep.output,
        payload=arm.payload,
        integrator=integrator,
        options=control.options,
        laws=control.laws,
        league=league,
        drive=drive,
        parts=parts,
    )


# ---------------------------------------------------------------------------------------
# The readers, one per table, in the order _build calls them


@dataclass(frozen=True)
class _Arm:
    """What [robot] gives: the plant's arm and the geometry the rest is planned with."""

    robot: Robot  # the plant's arm, carrying the payload
    model: Robot  # without the payload: the report's forward kinematics, the moves' planning
    payload: float  # kg at robot.payload_frame
    urdf: str  # robot.urdf as written (a name or a path)


_noted: set[str] = set()


def _note(message: str) -> None:
    """A one-line warning on stderr, once per process (a batch loads a scenario per run)."""
    if message not in _noted:
        _noted.add(message)
        print(f"tdetsm: warning: {paths.printable(message)}", file=sys.stderr)


def _read_robot(rt: _Table, path: Path) -> _Arm:
    urdf = rt.string("urdf")
    gravity = rt.number("gravity", 9.81, lo=0.0)
    urdf_ref: str | Path = urdf
    if urdf.endswith(".urdf"):  # a path: from the file's folder, or from here if given here
        given_here = "robot.urdf" in rt.origin  # on the command line (--robot)
        base = Path() if given_here else path.parent
        urdf_ref = (base / urdf) if not Path(urdf).is_absolute() else Path(urdf)
        if given_here and not Path(urdf).is_absolute():
            # kept absolute in the tables a saved run records: they resolve from the
            # scenario's folder, where this path (from the working folder) would not
            rt.table["urdf"] = str(urdf_ref.absolute())
    lock = rt.get("lock", [])
    if not (isinstance(lock, list) and all(isinstance(j, str) for j in lock)):
        raise rt.fail("lock", f"must be a list of joint names, got {_show(lock)}")
    allow = rt.get("allow_nonphysical_inertia", False)
    if not isinstance(allow, bool):
        raise rt.fail("allow_nonphysical_inertia", f"must be true or false, got {_show(allow)}")
    try:
        robot = load_robot(urdf_ref, gravity=gravity, lock=lock, allow_nonphysical_inertia=allow)
    except RobotError as exc:
        key = "lock" if "lock:" in str(exc) else "urdf"
        raise ScenarioError(
            f"{show_path(rt.file)}: robot.{key}: {paths.printable(str(exc))}"
        ) from None
    if robot.nonphysical:
        _note(
            f"{show_path(rt.file)}: robot.allow_nonphysical_inertia: {robot.urdf.name} has "
            f"inertias no rigid body has ({'; '.join(robot.nonphysical)}); running as asked"
        )
    rt.n = robot.n
    armature = rt.vector("armature", 0.0, lo=0.0)
    if np.any(armature > 0):
        robot = with_armature(robot, armature)
    payload_max = rt.optional_number("payload_max", lo=0.0)
    payload_max = math.inf if payload_max is None else payload_max
    payload = rt.number("payload", 0.0, lo=0.0)
    if payload > payload_max:
        raise rt.fail(
            "payload", f"must be in [0, {payload_max:g}] kg (the robot's maximum), got {payload:g}"
        )
    payload_frame = rt.string("payload_frame", "tool")
    rt.done()
    model_robot = robot  # geometry the report's forward kinematics uses
    if payload > 0:
        try:
            robot = with_payload(robot, payload, payload_frame)
        except RobotError as exc:
            raise rt.fail("payload_frame", str(exc)) from None
    return _Arm(robot=robot, model=model_robot, payload=payload, urdf=urdf)


@dataclass(frozen=True)
class _Control:
    gains: Gains
    controllers: tuple[str, ...]  # the rows of `compare`
    proposed: str
    options: dict  # a plug-in controller's options
    laws: dict  # name -> the resolved own gains of each law beyond the paper's family


def _read_control(ct: _Table, path: Path, name: str, arm: _Arm) -> _Control:
    """[control], read right after the arm: its period checks the plant step and the times."""
    robot = arm.robot
    period = ct.number("period", lo=0.0, lo_open=True)
    _use_tuned(ct, path, name, robot, arm.urdf)
    gains = Gains(
        m_bar=_effort_vector(ct, "m_bar", _MISSING, robot, lo=0.0, lo_open=True),
        k_p=ct.vector("k_p", lo=0.0),
        k_d=ct.vector("k_d", lo=0.0),
        beta=ct.vector("beta", 0.0, lo=0.0),
        gamma=ct.vector("gamma", 1.0, lo=0.0, hi=1.0),
        period=period,
        lpf_cutoff=ct.optional_number("lpf_cutoff", lo=0.0, lo_open=True),
    )
    laws = _read_laws(ct, gains)
    controllers = ct.get("controllers", ["hsia", "jin", "tsm"])
    if not (
        isinstance(controllers, list)
        and controllers
        and all(isinstance(c, str) for c in controllers)
    ):
        raise ct.fail("controllers", f"must be a non-empty list of names, got {_show(controllers)}")
    for c in controllers:
        if c not in CONTROLLERS and c not in laws:  # a plug-in: its form, none of its code
            from ..control.plugins import check_spec

            try:
                check_spec(c)
            except UserInputError as exc:
                raise ct.fail("controllers", str(exc)) from None
    if "tsm-lpf" in controllers and gains.lpf_cutoff is None:
        raise ct.fail("lpf_cutoff", "missing: needed by the tsm-lpf controller")
    proposed = ct.string(
        "proposed", "tsm", choices=sorted(set(CONTROLLERS) | set(laws) | set(controllers))
    )
    # options of plug-in controllers (plugins.py): handed to the plug-in by parameter name
    options = ct.get("options", {})
    if not isinstance(options, dict):
        raise ct.fail(
            "options", f"must be a table of a plug-in controller's options, got {_show(options)}"
        )
    ct.done()
    return _Control(gains, tuple(controllers), proposed, options, laws)


def _read_laws(ct: _Table, gains: Gains) -> dict[str, dict]:
    """Every law beyond the paper's family (registry.py) with its own gains resolved: from
    its table ``[control.NAME]`` where the scenario has one, its defaults otherwise (every
    law can run on every scenario).  A bad gain names control.NAME.KEY."""
    from ..control import registry

    shared = {k: getattr(gains, k) for k in registry.SHARED_GAINS}
    out = {}
    for name in registry.names():
        if not registry.is_law(name):
            continue
        table = ct.get(name, {})
        if not isinstance(table, dict):
            raise ct.fail(name, f"must be a table of {name}'s gains, got {_show(table)}")
        try:
            out[name] = registry.resolve(name, ct.n, shared, table)
        except registry.GainError as exc:
            raise ct.fail(f"{name}.{exc.key}", exc.message) from None
    return out


def _read_league(lt: _Table) -> dict[str, dict[str, Any]]:
    """[league.NAME]: a built-in law's gains tuned by ``tdetsm tune`` (lawtune.py: every gain,
    one budget, one set of limits), as dotted keys (``"control.k_p" = [2500.0, 2500.0]``,
    ``"control.ntsm.b" = 37.4``), run by ``tdetsm league``: name -> dotted overrides.  The
    keys must be ones the law's tuning sets; the values are checked where the league loads
    the scenario with them."""
    from ..control import registry

    out = {}
    for name in list(lt.table):
        if name not in registry.names():
            raise lt.fail(name, f"not a built-in law (one of {', '.join(registry.names())})")
        value = lt.get(name)
        if not isinstance(value, dict):
            raise lt.fail(name, f"must be a table of {name}'s tuned gains, got {_show(value)}")
        allowed = registry.tuned_keys(name)
        for key, v in value.items():
            if key not in allowed:
                raise lt.fail(
                    f'{name}."{key}"',
                    f"not a gain {name}'s tuning sets (it sets: {', '.join(sorted(allowed))})",
                )
            items = v if isinstance(v, list) else [v]
            if not items or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in items
            ):
                raise lt.fail(
                    f'{name}."{key}"', f"must be a finite number or a list of them, got {_show(v)}"
                )
        out[name] = dict(value)
    lt.done()
    return out


def _read_plant(pt: _Table, period: float) -> tuple[str, float | str]:
    """The integrator and its step: s, or "auto" (rk4-events: decided by ``_rk4_step`` once
    friction and trajectory are known)."""
    integrator = pt.string("integrator", "rk4-events", choices=["rk4-events", "moreau"])
    # rk4-events: "auto" (the default) is the longest step dividing the period that resolves
    # the fastest viscous mode (plantstep.choose_step)
    step = pt.get("step", "auto" if integrator == "rk4-events" else period / 10.0)
    if step == "auto" and integrator != "rk4-events":
        raise pt.fail("step", '"auto" is for integrator = "rk4-events"; give the moreau step in s')
    if step != "auto":
        step = pt.number("step", lo=0.0, lo_open=True)
        ratio = period / step
        if not ratio <= MAX_PLANT_STEPS:  # one period alone past the cap (or past a float)
            raise pt.fail(
                "step",
                f"{step:g} s is {ratio:.3g} plant steps per control period ({period:g} s); "
                f"at most {MAX_PLANT_STEPS:,} plant steps x joints per run",
            )
        if step > period or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise pt.fail("step", f"must divide control.period = {period:g} s, got {step:g} s")
    pt.done()
    return integrator, step


def _read_friction(ft: _Table, robot: Robot) -> tuple[JointFriction, JointFriction]:
    """The plant's friction (the table's levels times ``friction.scale``) and the table's
    levels themselves; by default the URDF's <dynamics friction damping> (zero where it has
    none)."""
    coulomb = _effort_vector(ft, "coulomb", robot.friction, robot, robot.friction, lo=0.0)
    static = _effort_vector(ft, "static", coulomb, robot, robot.friction, lo=0.0)
    if np.any(static < coulomb):
        raise ft.fail(
            "static", f"must be >= friction.coulomb (breakaway >= sliding), got {static.tolist()}"
        )
    viscous = _effort_vector(ft, "viscous", robot.damping, robot, robot.damping, lo=0.0)
    # scale: one factor per joint on every level (a friction study, robustness.py, draws it)
    scale = ft.vector("scale", 1.0, lo=0.0)
    table = JointFriction(
        viscous=viscous.copy(),
        coulomb=coulomb.copy(),
        static=static.copy(),
        stribeck_velocity=ft.vector("stribeck_velocity", 0.01, lo=0.0, lo_open=True),
    )
    friction = JointFriction(
        viscous=viscous * scale,
        coulomb=coulomb * scale,
        static=static * scale,
        stribeck_velocity=ft.vector("stribeck_velocity", 0.01, lo=0.0, lo_open=True),
    )
    ft.done()
    if why := too_many_dry_joints(friction):  # refused here, not after a run of 3^n solves
        raise ft.fail("coulomb", f"{robot.name}: {why}")
    return friction, table


def _read_drive(dt: _Table, robot: Robot, integrator: str) -> Drive:
    """[drive]: every joint a two-mass drive train (drivetrain.py), its friction on the motor
    side.  The motor's inertia is drive.motor_inertia, so robot.armature must stay 0."""
    drive = Drive(
        stiffness=dt.vector("stiffness", lo=0.0, lo_open=True),
        backlash=dt.vector("backlash", 0.0, lo=0.0),
        motor_inertia=dt.vector("motor_inertia", lo=0.0, lo_open=True),
        gear_ratio=dt.vector("gear_ratio", 1.0, lo=0.0, lo_open=True),
        damping=dt.vector("damping", 0.0, lo=0.0) if dt.has("damping") else None,
    )
    dt.done()
    if integrator != "rk4-events":
        raise dt.fail("stiffness", 'a drive train needs plant.integrator = "rk4-events"')
    if np.any(np.asarray(robot.model.armature) > 0.0):
        raise dt.fail(
            "motor_inertia",
            "with [drive] the rotor's inertia is drive.motor_inertia (times gear_ratio^2): "
            "set robot.armature to 0 (it would count the rotor twice)",
        )
    return drive


def _read_disturbance(top: _Table, n: int) -> Disturbance:
    """[[disturbance]]: an array of tables (of the top table), one term each."""
    terms: list[Spring | Sine | Constant] = []
    dlist = top.get("disturbance", [])
    if not isinstance(dlist, list):
        raise top.fail("disturbance", "must be an array of tables ([[disturbance]])")
    for i, entry in enumerate(dlist):
        dt = _Table(top.file, f"disturbance[{i}]", entry, top.origin, n)
        kind = dt.string("kind", choices=["spring", "sine", "constant"])
        if kind == "spring":
            terms.append(Spring(dt.vector("stiffness", lo=0.0), dt.vector("rest", 0.0)))
        elif kind == "sine":
            terms.append(
                Sine(
                    dt.vector("amplitude"), dt.number("frequency", lo=0.0), dt.number("phase", 0.0)
                )
            )
        else:
            terms.append(Constant(dt.vector("value")))
        dt.done()
    return Disturbance(tuple(terms))


def _read_sensor(st: _Table, period: float) -> Encoder:
    noise = st.string("noise", "none", choices=["none", "uniform", "gaussian"])
    amp = st.vector("noise_amplitude", 0.0, lo=0.0)
    counts = st.vector("counts_per_rev", 0.0, lo=0.0)
    gear = st.vector("gear_ratio", 1.0, lo=0.0, lo_open=True)
    latency = st.number("latency", 0.0, lo=0.0, hi=MAX_LATENCY * period)
    at = st.string("at", "motor", choices=["motor", "link"])
    periods = round(latency / period)
    if abs(latency / period - periods) > 1e-9 * max(1.0, periods):
        raise st.fail(
            "latency",
            f"must be a whole number of control periods (control.period = {period:g} s), "
            f"got {latency:g} s = {latency / period:.6g} periods",
        )
    st.done()
    resolution = np.where(
        counts > 0,
        [encoder_resolution(c, g) if c > 0 else 0.0 for c, g in zip(counts, gear, strict=True)],
        0.0,
    )
    return Encoder(resolution=resolution, noise=noise, noise_amplitude=amp, latency=periods, at=at)


def _read_actuator(at: _Table, robot: Robot, period: float) -> Actuator:
    """The torque limit, N m per joint: the URDF's effort limits, none (inf), or numbers; the
    delay, s, in [0, 2 L]; the torque loop's bandwidth, rad/s, from 1 / (100 L) (absent: an
    ideal actuator)."""
    lim = at.get("torque_limit", "urdf")
    if lim == "urdf":
        torque_limit = robot.effort_limit.copy()
    elif lim == "none":
        torque_limit = np.full(at.n, np.inf)
    else:
        if isinstance(lim, str):
            raise at.fail(
                "torque_limit", f'must be "urdf", "none" or {at.n} positive numbers, got {lim!r}'
            )
        torque_limit = at.vector("torque_limit", lo=0.0, lo_open=True)
    delay = at.number("delay", 0.0, lo=0.0, hi=2.0 * period)
    bandwidth = at.optional_number("bandwidth", lo=1.0 / (100.0 * period))
    at.done()
    return Actuator(
        torque_limit=torque_limit,
        delay=delay,
        bandwidth=math.inf if bandwidth is None else bandwidth,
    )


def _read_trajectory(
    tt: _Table, arm: _Arm, period: float
) -> tuple[Callable[[float], Trajectory], float]:
    """The reference, to be made once the run's duration is known (the Lu system is
    integrated up to it), and the trajectory's own end, s (inf: it has none)."""
    robot, n = arm.robot, arm.robot.n
    kind = tt.string("kind", choices=["decaying_sine", "quintic", "circle", "lu", "moves"])
    trajectory: Trajectory
    traj_end = math.inf
    if kind == "decaying_sine":
        trajectory = DecayingSine(
            amplitude=tt.vector("amplitude"), period=tt.number("period", lo=0.0, lo_open=True)
        )
    elif kind == "quintic":
        trajectory, traj_end = _quintic(tt, n, period)
    elif kind == "moves":
        trajectory, traj_end = _moves(tt, arm.model, period)
    elif kind == "circle":
        if n != 2:
            raise tt.fail(
                "kind", f"a circle needs a 2-joint planar arm, {robot.name} has {n} joints"
            )
        tt.n = 2
        circle = PlanarCircle(
            centre=_fixed_vector(tt, "centre", 2),
            radius=tt.number("radius", lo=0.0, lo_open=True),
            period=tt.number("period", lo=0.0, lo_open=True),
            links=tt.vector("link_lengths", lo=0.0, lo_open=True),
            elbow=float(tt.string("elbow", "up", choices=["up", "down"]) == "up") * 2.0 - 1.0,
            phi0=tt.number("start_angle", 0.0),
        )
        _check_reach(tt, circle)
        trajectory, traj_end = circle, circle.period
    else:
        lu = _lu(tt, n)
        tt.done()
        return lu, traj_end
    tt.done()
    return (lambda duration: trajectory), traj_end


def _check_reach(tt: _Table, circle: PlanarCircle) -> None:
    """The whole circle inside the arm's workspace, the annulus |l1 - l2| < |x| < l1 + l2, with
    the end points excluded: there the arm is stretched or folded, J is singular and the joint
    velocities of the inverse kinematics are unbounded."""
    l1, l2 = (float(x) for x in circle.links)
    d = math.hypot(*(float(x) for x in circle.centre))
    near, far = abs(d - circle.radius), d + circle.radius  # the circle's extreme distances
    inner, outer = abs(l1 - l2), l1 + l2
    if not (near > inner and far < outer):
        raise tt.fail(
            "radius",
            f"the circle (centre at {d:.4g} m from the base, radius {circle.radius:.4g} m) reaches "
            f"from {near:.4g} m to {far:.4g} m; the arm (link_lengths {l1:g}, {l2:g} m) reaches "
            f"only between {inner:.4g} m and {outer:.4g} m, both excluded",
        )


def _lu(tt: _Table, n: int) -> Callable[[float], LuChaotic]:
    """kind = "lu": the Lu system's constants; it is integrated over the run's duration."""
    a = tt.number("a")
    b = tt.number("b")
    c = tt.number("c")
    x0 = _fixed_vector(tt, "x0", 3)
    gain = tt.vector("gain")
    q0 = tt.vector("q0")
    time_scale = tt.number("time_scale", lo=0.0, lo_open=True)
    blend = tt.number("blend", 0.0, lo=0.0)
    states = tt.get("states")
    if not (isinstance(states, list) and len(states) == n and all(x in (1, 2, 3) for x in states)):
        raise tt.fail(
            "states",
            f"must list, per joint, which Lu state drives it (1, 2 or 3), got {_show(states)}",
        )

    def build(duration: float) -> LuChaotic:
        span = time_scale * duration  # what DOP853 integrates, in the system's time units
        if not span <= MAX_LU_SPAN:
            raise tt.fail(
                "time_scale",
                f"{time_scale:g} x run.duration {duration:g} s = {span:.3g} time units of the "
                f"Lu system to integrate; at most {MAX_LU_SPAN:g}",
            )
        return LuChaotic(
            a=a,
            b=b,
            c=c,
            x0=x0,
            gain=gain,
            q0=q0,
            time_scale=time_scale,
            blend=blend,
            states=tuple(x - 1 for x in states),
            t_end=duration,
        )

    return build


def _read_startup(sut: _Table, period: float, n: int) -> float:
    """The start-up hold before t = 0, s."""
    hold = sut.number("hold", 0.0, lo=0.0)
    sut.done()
    _check_samples(sut, "hold", hold, period, n, f"{hold:.12g} s")
    _check_multiple(sut, "hold", hold, period)
    return hold


def _read_run(
    run: _Table, period: float, traj_end: float, hold: float, n: int
) -> tuple[float, int]:
    """The duration (by default the trajectory's end, where it has one), s, and the seed;
    the run's samples counted (MAX_SAMPLES) before anything is made of its time grid."""
    duration = run.number(
        "duration", traj_end if math.isfinite(traj_end) else _MISSING, lo=0.0, lo_open=True
    )
    seed = run.integer("seed", 1, lo=0)
    run.done()
    what = f"{duration:.12g} s" + (f" after startup.hold = {hold:.12g} s" if hold > 0 else "")
    if not run.has("duration"):
        what += " (the trajectory's end)"
    _check_samples(run, "duration", hold + duration, period, n, what)
    _check_multiple(run, "duration", duration, period)
    return duration, seed


@dataclass(frozen=True)
class _Report:
    output: Output
    unit: str
    settle_time: float
    divergence_error: float
    length_unit: str = "mm"


def _read_report(rep: _Table, arm: _Arm) -> _Report:
    robot, model_robot = arm.robot, arm.model
    space = rep.string("space", "joint", choices=["joint", "cartesian"])
    if space == "cartesian":
        frame = rep.string("frame", "tool")
        if not model_robot.model.existFrame(frame):
            raise rep.fail("frame", f"{robot.name} has no frame {frame!r}")
        axes = rep.get("axes", ["X", "Y"])
        if not (isinstance(axes, list) and axes and all(a in ("X", "Y", "Z") for a in axes)):
            raise rep.fail("axes", f'must list world axes among "X", "Y", "Z", got {_show(axes)}')
        output = Output(space, tuple(axes), frame, model_robot.model)
    else:
        output = Output(space, tuple(robot.joint_names))
    unit = rep.string(
        "unit",
        "rad" if space == "joint" else "mm",
        choices=list(UNITS) if space == "joint" else list(LENGTH_UNITS),
    )
    # a prismatic joint's error is a length: its column in report.length_unit (joint space)
    length_unit = rep.string("length_unit", "mm", choices=list(LENGTH_UNITS))
    settle_time = rep.number("settle_time", 1.0, lo=0.0)
    divergence_error = rep.number("divergence_error", 1.0, lo=0.0, lo_open=True)
    rep.done()
    return _Report(output, unit, settle_time, divergence_error, length_unit)


def _rk4_step(
    pt: _Table,
    step: float | str,
    period: float,
    robot: Robot,
    friction: JointFriction,
    trajectory: Trajectory,
    duration: float,
    drive: Drive | None = None,
) -> float:
    """The RK4 plant step for the fastest viscous decay and drive-train oscillation along the
    reference (41 poses over the run and the start): plantstep.choose_step, its refusal
    named as plant.step."""
    t = np.linspace(0.0, duration, 41)
    poses = np.vstack([trajectory.start[None, :], trajectory.sample(t)[0]])
    try:
        return choose_step(step, period, robot, friction.viscous, poses, drive)
    except StepError as exc:
        raise pt.fail("step", str(exc)) from None


TUNED_KEYS = ("m_bar", "beta", "gamma")


def _use_tuned(ct: _Table, path: Path, name: str, robot: Robot, urdf: str) -> None:
    """``m_bar`` (``beta``, ``gamma``) = "tuned": the values ``tdetsm tune`` found for this
    robot, from gains/NAME.toml beside the scenario file or among the shipped scenarios."""
    wanted = [k for k in TUNED_KEYS if ct.table.get(k) == "tuned"]
    if not wanted:
        return
    candidates = [
        path.parent / "gains" / f"{name}.toml",
        data_dir("scenarios") / "gains" / f"{name}.toml",
    ]
    table = next((read_toml(c) for c in candidates if c.is_file()), None)
    entry = (table or {}).get(robot.name)
    if not isinstance(entry, dict):
        raise ct.fail(
            wanted[0],
            f'"tuned": no tuned gains for robot {robot.name!r} in '
            f"gains/{name}.toml: run `tdetsm tune {name} --robot {urdf}` and give "
            "its values, or write numbers here",
        )
    tuned = dict(ct.table)
    for k in wanted:
        if k not in entry:
            raise ct.fail(k, f'"tuned": gains/{name}.toml has no {k} for {robot.name!r}')
        tuned[k] = entry[k]
    ct.table = tuned


def _effort_vector(ft: _Table, key: str, default, robot, urdf=None, **limits) -> np.ndarray:
    """A per-joint value, or ``{ effort = f }``: f times each joint's effort limit (for a
    friction level: where the URDF's <dynamics> gives no value; the URDF's value where it
    does)."""
    value = ft.table.get(key)
    if isinstance(value, dict):
        ft.used.add(key)
        f = value.get("effort")
        if (
            set(value) != {"effort"}
            or isinstance(f, bool)
            or not isinstance(f, (int, float))
            or f < 0
        ):
            raise ft.fail(
                key,
                f"must be a number, a list of {ft.n} numbers or {{ effort = F }} "
                f"with F >= 0, got {_show(value)}",
            )
        limit = robot.effort_limit
        if not np.all(np.isfinite(limit) & (limit > 0)):
            j = int(np.flatnonzero(~(np.isfinite(limit) & (limit > 0)))[0])
            raise ft.fail(
                key,
                f"{{ effort = F }} needs an effort limit > 0 on every joint; joint "
                f"{robot.joint_names[j]!r} has {limit[j]:g} N m in {robot.urdf.name} "
                "(<limit effort=...>; 0 or none means not given)",
            )
        scaled = float(f) * limit
        out = scaled if urdf is None else np.where(urdf > 0.0, urdf, scaled)
        _check_range(ft, key, out, limits.get("lo"), None, limits.get("lo_open", False), value)
        return out
    return ft.vector(key, default, **limits)


def _fixed_vector(t: _Table, key: str, size: int) -> np.ndarray:
    value = t.get(key)
    arr = _as_vector(value, size)
    if arr is None or not isinstance(value, list):
        raise t.fail(key, f"must be a list of {size} numbers, got {_show(value)}")
    return arr


def _check_joint_limits(
    file,
    robot: Robot,
    trajectory,
    hold: float,
    duration: float,
    period: float,
    options: dict[str, str],
) -> None:
    """Refuse a trajectory that leaves the URDF's joint limits at any control instant; name
    the command-line options that shaped it, if any.  The instants are sampled in blocks of
    _LIMIT_BLOCK (the run's samples are counted before: MAX_SAMPLES), so that the check
    takes a few MB whatever the run's length."""
    count = int(round((hold + duration) / period)) + 1
    for start in range(0, count, _LIMIT_BLOCK):
        k = np.arange(start, min(start + _LIMIT_BLOCK, count))
        _check_block(file, robot, trajectory, -hold + period * k, options)


_LIMIT_BLOCK = 1 << 16  # control instants sampled at once by _check_joint_limits


def _check_block(file, robot: Robot, trajectory, t: np.ndarray, options: dict[str, str]) -> None:
    q = trajectory.sample(t)[0]
    if not np.all(np.isfinite(q)):
        raise ScenarioError(f"{file}: trajectory: not finite (out of the arm's reach?)")
    low = q < robot.lower[None, :]
    high = q > robot.upper[None, :]
    if low.any() or high.any():
        k, j = np.argwhere(low | high)[0]
        raise ScenarioError(
            f"{file}: trajectory: leaves the joint limits of {robot.name}: "
            f"joint {robot.joint_names[j]} "
            f"reaches {q[k, j]:.4g} rad at t = {t[k]:.3f} s (limits [{robot.lower[j]:.4g}, "
            f"{robot.upper[j]:.4g}] rad from the URDF)"
            + (f" with {', '.join(sorted(set(options.values())))}" if options else "")
        )


def _size(nbytes: float) -> str:
    """Bytes for people: 7.3 TiB."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if nbytes < 1024.0:
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024.0
    return f"{nbytes:.3g} EiB"


def _joints(n: int) -> str:
    return f"{n} joint{'s' if n != 1 else ''}"


def _samples_cap() -> str:
    return (
        f"at most {MAX_SAMPLES:,} samples (control periods x joints, "
        f"{_size(MAX_SAMPLES * LOG_BYTES_PER_SAMPLE)} of logs) per run"
    )


def _check_samples(t: _Table, key: str, seconds: float, period: float, n: int, what: str) -> None:
    """Refuse ``seconds`` of control periods on ``n`` joints past MAX_SAMPLES, naming ``key``
    (``what`` says what the seconds are), before any array of the time grid is made."""
    periods = seconds / period
    samples = periods * max(n, 1)
    if math.isfinite(samples) and samples <= MAX_SAMPLES:
        return
    if not math.isfinite(samples):
        raise t.fail(
            key,
            f"{what}: more control periods (control.period = {period:g} s) than can be "
            f"counted; {_samples_cap()}",
        )
    count = f"{round(periods):,}" if periods < 1e15 else f"{periods:.3g}"
    raise t.fail(
        key,
        f"{what}: {count} control periods (control.period = {period:g} s) x {_joints(n)} "
        f"would take {_size(samples * LOG_BYTES_PER_SAMPLE)} of logs; {_samples_cap()}",
    )


def _check_plant_steps(
    pt: _Table, rt: _Table, step_given: bool, periods: int, per_period: int, n: int
) -> None:
    """Refuse a run of more than MAX_PLANT_STEPS plant steps x joints: named as plant.step
    where it was given, else as run.duration (the "auto" step is what the plant needs)."""
    total = periods * per_period * n
    if total <= MAX_PLANT_STEPS:
        return
    t, key = (pt, "step") if step_given else (rt, "duration")
    raise t.fail(
        key,
        f"{per_period:,} plant steps per control period x {periods:,} periods x "
        f"{_joints(n)} = {total:.3g} plant steps x joints; at most {MAX_PLANT_STEPS:,} per run "
        "(a longer plant.step, or a shorter run.duration)",
    )


def _check_multiple(t: _Table, key: str, value: float, period: float) -> None:
    k = value / period
    if abs(k - round(k)) > 1e-9 * max(1.0, k):
        raise t.fail(
            key, f"must be a whole number of control periods ({period:g} s), got {value:g}"
        )


def _quintic(tt: _Table, n: int, period: float) -> tuple[QuinticSegments, float]:
    times = tt.get("times")
    if not (
        isinstance(times, list)
        and len(times) >= 2
        and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in times)
    ):
        raise tt.fail("times", f"must be a list of at least 2 knot times (s), got {_show(times)}")
    times = np.array(times, dtype=float)
    if times[0] != 0.0 or np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
        raise tt.fail("times", "must start at 0 and increase strictly, finite")
    # a segment shorter than a control period is never sampled: its speed is unbounded
    if (gap := float(np.min(np.diff(times)))) < period:
        raise tt.fail(
            "times",
            f"knots {gap:.3g} s apart; each segment must last at least one control period "
            f"(control.period = {period:g} s)",
        )
    key = "positions_deg" if tt.has("positions_deg") else "positions"
    scale = math.pi / 180.0 if key == "positions_deg" else 1.0
    tt.used.update({"positions_deg", "positions"})
    rows = tt.get(key)
    ok = (
        isinstance(rows, list)
        and len(rows) == n
        and all(
            isinstance(r, list)
            and len(r) == len(times)
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in r)
            for r in rows
        )
    )
    if not ok:
        raise tt.fail(key, f"must be {n} lists (one per joint) of {len(times)} knot positions")
    positions = np.array(rows, dtype=float).T * scale  # (m, n)
    return QuinticSegments(times=times, positions=positions), float(times[-1])


def _moves(tt: _Table, robot: Robot, period: float) -> tuple[QuinticSegments, float]:
    """kind = "moves": seeded random rest-to-rest moves inside the joint limits, planned with
    the model (trajectories.plan_moves)."""
    moves = tt.integer("moves", 3, lo=1)
    rest = tt.number("rest", 0.5, lo=0.0)
    margin = tt.number("margin", 0.2, lo=0.0, hi=0.49)
    speed = tt.number("speed", 0.3, lo=0.0, lo_open=True, hi=1.0)
    accel = tt.number("accel", 0.3, lo=0.0, lo_open=True, hi=1.0)
    seed = tt.integer("seed", 1, lo=0)
    shortest = tt.number("shortest", 0.5, lo=0.0, lo_open=True)
    # each move lasts at least max(shortest, one period) and its rest: count the samples
    # before planning (the planner takes a mass matrix per move)
    least = moves * (max(shortest, period) + rest)
    _check_samples(
        tt, "moves", least, period, robot.n, f"{moves:,} moves take at least {least:g} s"
    )
    trajectory = plan_moves(
        robot,
        period,
        moves=moves,
        rest=rest,
        margin=margin,
        speed=speed,
        accel=accel,
        seed=seed,
        shortest=shortest,
    )
    return trajectory, float(trajectory.times[-1])


def _read_paper(pt: _Table, ncol: int) -> None:
    """[paper]: the published values a comparison is set beside (checked, kept as written)."""
    pt.string("source", "")
    pt.string("unit", "")
    pt.string("notes", "")
    pt.optional_number("best_gamma", lo=0.0, hi=1.0)
    payload = pt.get("payload", {})
    pay = _Table(pt.file, "paper.payload", payload, pt.origin, ncol)
    if payload:
        pay.number("mass", lo=0.0)
        pay.vector("rms", lo=0.0)
        pay.string("source", "")
    pay.done()
    order = pt.get("order", [])
    if not (
        isinstance(order, list) and all(isinstance(c, str) and c in CONTROLLERS for c in order)
    ):
        raise pt.fail(
            "order", f"must list controller names, largest error first, got {_show(order)}"
        )
    rms = pt.get("rms", {})
    if not isinstance(rms, dict):
        raise pt.fail("rms", "must be a table: controller = [RMS per column]")
    for c, values in rms.items():
        if c not in CONTROLLERS:
            raise pt.fail("rms", f"unknown controller {c!r}")
        if not (
            isinstance(values, list)
            and len(values) == ncol
            and all(isinstance(x, (int, float)) for x in values)
        ):
            raise pt.fail(f"rms.{c}", f"must be a list of {ncol} numbers (one per column)")
    pt.done()
