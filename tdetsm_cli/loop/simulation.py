"""The simulation loop: trajectory -> sensor -> controller -> actuator -> plant, at rate 1/L.

    for each control instant t_k = -hold + k L:
        y_k = encoder(q(t_k - latency))            measured positions (noise, quantization)
        tau_k = controller(y_k, q_d(t_k), tau_{k-1})   model-free, eq. (13) family
        tau_k <- saturate(tau_k)                   actuator limits; this is what is fed back
        plant.advance(...)                         over the period: a zero-order hold, or the
                                                   actuator's delayed pieces (actuator.py)

Errors are the true tracking errors q_d(t_k) - q(t_k) at the control instants (the plant's
position, not the measurement).

The loop is split around the controller: ``loop.sense()`` checks the state and measures,
``loop.actuate(tau)`` saturates, holds the torque over the period and logs.  ``drive`` below
steps any controller object between the two, over the compiled loop (``_core.Loop``, the
compiled plant, whose ``drive`` runs the periods in C++) or its Python reference (``PyLoop``,
the Python plant, whose periods are ``periods`` below).  A built-in
controller runs the same loop wholly in the compiled core (``_core.ClosedLoop``).  Which of
these runs a case is decided in ``engines.py``.  The sensor noise of a run is drawn up front
(``Encoder.draw_noise``), so every engine sees the same numbers.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..control import plugins
from ..control.controllers import TDEController
from ..errors import PluginError, SimulationDiverged
from ..model.actuator import Torque
from ..model.friction import FrictionSolveError
from ..plant import compiled
from ..plant.drivetrain import DrivePlant
from ..plant.eventplant import EventPlant
from ..plant.plant import Plant
from ..scenario.scenarios import Scenario


@dataclass
class SimulationResult:
    """One run.  Arrays are (K,) for ``t`` and (K, n) otherwise, SI units.

    t : control instants, s (negative during the start-up hold).
    q, qd : true joint positions (rad) and velocities (rad/s) at the instants.
    q_des, qd_des, qdd_des : desired trajectory.   y : measured positions.
    tau_cmd : the controller's torque; tau : the applied (saturated) torque, N m.
    n_hat : TDE estimate tau_{t-L} - M_bar qdd_{t-L}.   injection : M_bar u_0.
    correction : M_bar beta sig(s)^gamma (the TSM torque).   s : the sliding variable (3).
    K : an adaptive law's switching gain K(t) (asmc), NaN for the others.
    soft : C qd + G + B qd + tau_d at the instants (the TDE-compatible "soft" terms, eq. 39).
    hard : Coulomb/stiction torque, averaged over the period after each instant (eq. 40).
    saturated : (K, n) bool, the commanded torque exceeded the limit.
    columns, error : the report's space and the true error in it, (K, m): the joint error
    q_d - q (rad), or the frame's world position from forward kinematics of q_d minus that of
    q (m).  ``rms`` and ``max_error`` measure ``error``.
    payload : kg carried at the end effector in the plant.
    engine, workers : the engine that ran it and the kind of worker it ran on (engines.py).
    n_hat, injection, correction, s, K are NaN for a controller without those terms.
    """

    scenario: str
    controller: str
    joint_names: tuple[str, ...]
    settle_time: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    y: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    n_hat: np.ndarray
    injection: np.ndarray
    correction: np.ndarray
    s: np.ndarray
    K: np.ndarray
    soft: np.ndarray
    hard: np.ndarray
    saturated: np.ndarray
    columns: tuple = ()
    error: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # in the output space
    payload: float = 0.0
    wall_time: float = 0.0  # s, this run's own: from its set-up to its result, on its worker
    timings: dict = field(default_factory=dict)
    space: str = "joint"  # the error's space: joint, or cartesian (a frame's position)
    engine: str = ""  # what ran it: compiled, compiled-plant or python (engines.py)
    workers: str = ""  # where: main, threads or processes (engines.py), dask (executors.py)

    def __repr__(self) -> str:
        """Short: what ran and its RMS, not the arrays (``to_dict`` has every figure)."""
        unit = "rad" if self.output_unit == "rad" else "m"
        rms = ", ".join(f"{x:.4g}" for x in self.rms()) if self.t.size else ""
        return (
            f"SimulationResult(scenario={self.scenario!r}, controller={self.controller!r}, "
            f"engine={self.engine!r}, {self.t.shape[0]} instants x {len(self.joint_names)} "
            f"joints, rms=[{rms}] {unit})"
        )

    @property
    def output_unit(self) -> str:
        """The SI unit of ``error``, ``rms`` and ``max_error``: rad (joint space) or m (a
        frame's position, report.space = "cartesian")."""
        return "m" if self.space == "cartesian" else "rad"

    def to_dict(self) -> dict:
        """The run's figures as plain numbers, each with its SI unit: what ``--json`` gives a
        row, for a script."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "engine": self.engine,
            "workers": self.workers,
            "joints": list(self.joint_names),
            "columns": list(self.columns),
            "instants": int(self.t.shape[0]),
            "payload_kg": self.payload,
            "rms": {"value": self.rms().tolist(), "unit": self.output_unit},
            "max_error": {"value": self.max_error().tolist(), "unit": self.output_unit},
            "tau_rms": {"value": self.tau_rms().tolist(), "unit": "N m"},
            "chattering": {"value": self.chattering().tolist(), "unit": "N m"},
            "saturated_share": {"value": self.saturated_share().tolist(), "unit": ""},
            "wall_s": self.wall_time,
        }

    def to_pandas(self) -> Any:
        """The time series as a pandas DataFrame indexed by t (s): q, qd, q_des, y, tau_cmd,
        tau per joint ("q[theta]"), SI units.  pandas is not a dependency of tdetsm: where it
        is missing, an ImportError says what to install."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "SimulationResult.to_pandas needs pandas (pip install pandas)"
            ) from None
        data = {
            f"{name}[{joint}]": getattr(self, name)[:, j]
            for name in ("q", "qd", "q_des", "y", "tau_cmd", "tau")
            for j, joint in enumerate(self.joint_names)
        }
        return pd.DataFrame(data, index=pd.Index(self.t, name="t"))

    @property
    def e(self) -> np.ndarray:
        """True tracking error q_d - q at the control instants, rad."""
        return self.q_des - self.q

    @property
    def tde_error_soft(self) -> np.ndarray:
        """S - S_{t-L}: the TDE error the soft terms leave (Fig. 3a), N m."""
        return _delay_difference(self.soft)

    @property
    def tde_error_hard(self) -> np.ndarray:
        """H - H_{t-L}: the TDE error the hard (dry friction) terms leave (Fig. 3b), N m."""
        return _delay_difference(self.hard)

    def window(self, after: float | None = None) -> np.ndarray:
        """Mask of the instants counted in the metrics: t >= 0, or t >= ``after``."""
        return self.t >= (0.0 if after is None else after) - 1e-12

    def rms(self, after: float | None = None) -> np.ndarray:
        """RMS of the true error per column (rad or m), over the trajectory (t >= 0) or t >= after.

        NaN where the window holds no instant (``after`` beyond the end of the run).
        """
        e = self.error[self.window(after)]
        if e.shape[0] == 0:
            return np.full(self.error.shape[1], np.nan)
        return np.sqrt(np.mean(e * e, axis=0))

    def max_error(self, after: float | None = None) -> np.ndarray:
        """Largest absolute true error per column (rad or m)."""
        e = self.error[self.window(after)]
        if e.shape[0] == 0:
            return np.full(self.error.shape[1], np.nan)
        return np.max(np.abs(e), axis=0)

    def tau_rms(self) -> np.ndarray:
        """RMS of the applied torque per joint over the trajectory, N m."""
        tau = self.tau[self.window()]
        return np.sqrt(np.mean(tau * tau, axis=0))

    def saturation_count(self) -> np.ndarray:
        """Control periods in which each joint's torque was saturated (whole run)."""
        return self.saturated.sum(axis=0)

    def chattering(self) -> np.ndarray:
        """The torque's content at the sampling rate per joint, N m: rms of the second
        difference tau_k - 2 tau_{k-1} + tau_{k-2} over the trajectory (t >= 0), / 4 (so
        that a torque alternating +-a between samples measures a)."""
        tau = self.tau[self.window()]
        if tau.shape[0] < 3:
            return np.zeros(tau.shape[1])
        return np.sqrt(np.mean(np.diff(tau, 2, axis=0) ** 2, axis=0)) / 4.0

    def saturated_share(self) -> np.ndarray:
        """The share of the samples (t >= 0) in which each joint's torque was saturated."""
        w = self.window()
        return self.saturated[w].mean(axis=0) if w.any() else np.zeros(self.saturated.shape[1])


def _delay_difference(x: np.ndarray) -> np.ndarray:
    d = np.zeros_like(x)
    d[1:] = x[1:] - x[:-1]
    return d


def control_instants(scenario: Scenario) -> np.ndarray:
    """t_k = -hold + k L, k = 0 .. K, s."""
    L = scenario.gains.period
    k_end = int(round((scenario.hold + scenario.duration) / L))
    return -scenario.hold + L * np.arange(k_end + 1)


class Prepared:
    """One run set up (``engines.prepare`` decides its controller and engine): the gains of a
    compiled law or the controller object, the time grid, reference and sensor noise (made
    when the run is about to run), and how it runs and finishes."""

    def __init__(
        self,
        sc: Scenario,
        label: str,
        gains,
        instance,
        spec: str | None,
        seed: int | None,
        engine: str,
        profile: bool = False,
    ):
        self.start = time.perf_counter()
        self.sc, self.profile = sc, profile
        self.label = label  # the controller's name in the result
        self.gains = gains  # the compiled family's gains (controllers.gains_for), or None
        self.instance = instance  # else: the controller object the driver steps
        self.spec = spec  # what errors name: a plug-in (None: shipped, its failure a divergence)
        self.seed = sc.seed if seed is None else seed
        self.engine = engine

    # the run's inputs, made when it is about to run (a batch checks every case first)
    @functools.cached_property
    def t(self) -> np.ndarray:
        return self.sc.shared("instants", lambda: control_instants(self.sc))

    @functools.cached_property
    def reference(self):
        return self.sc.shared("reference", lambda: self.sc.trajectory.sample(self.t))

    @functools.cached_property
    def noise(self) -> np.ndarray | None:
        rng = np.random.default_rng(self.seed)
        return self.sc.encoder.draw_noise(rng, self.t.shape[0], self.sc.n)

    def controller(self):
        """The controller object the Python driver steps."""
        if self.instance is not None:
            return self.instance
        assert self.gains is not None  # a built-in: Prepared resolved its gains
        return TDEController(self.gains)

    def loop(self):
        """The loop the Python driver steps: the compiled one, or the Python reference."""
        if self.engine == "python":
            return PyLoop(self.sc, self.t, self.reference, self.noise, self.profile)
        return compiled.loop(self.sc, self.t, self.reference, self.noise, self.profile)

    def closed_loop(self):
        """The whole run in the compiled core: its Loop closed by the compiled controller."""
        loop = compiled.loop(self.sc, self.t, self.reference, self.noise, self.profile)
        return compiled._core.ClosedLoop(loop, compiled.tde_controller(self.gains))

    def run(self) -> SimulationResult | SimulationDiverged:
        """Run with the Python driver (``drive``); the result or the divergence."""
        loop, ctrl = self.loop(), self.controller()
        terms, t_ctrl = drive(loop, ctrl, self.reference, self.spec, self.t, self.profile)
        return self._finish(loop, terms, t_ctrl)

    def finish(self, closed) -> SimulationResult | SimulationDiverged:
        """The result of a compiled ClosedLoop after its ``run()``."""
        terms = closed.terms() if closed.loop.status == 0 else None
        return self._finish(closed.loop, terms, closed.time_controller)

    def _finish(self, loop, terms, t_ctrl) -> SimulationResult | SimulationDiverged:
        sc = self.sc
        if loop.status:
            kind = compiled.STATUS[loop.status]
            tk = self.t[loop.fail_k]
            if kind == "torque" and self.spec is not None:
                raise_plugin(
                    self.spec,
                    f"step returned a torque that is not finite at "
                    f"t = {tk:.4f} s on joint {loop.fail_joint + 1}{hold_note(tk)}",
                )
            return diverged(sc, kind, tk, loop.fail_joint, loop.fail_value)
        log = loop.log()
        saturated = log.pop("saturated")
        log.update(terms)
        for name in plugins.TERMS:  # a term the controller does not have (the compiled one: K)
            if name not in log:
                log[name] = np.full(log["q"].shape, np.nan)
        timings = dict(loop.timings, controller=t_ctrl) if self.profile else {}
        return make_result(
            sc,
            self.label,
            self.t,
            self.reference,
            log,
            saturated,
            time.perf_counter() - self.start,
            timings,
        )


def diverged(sc: Scenario, kind: str, tk: float, j: int, value: float) -> SimulationDiverged:
    """The divergence of a run: ``kind`` is state, error, torque or friction."""
    names = sc.robot.joint_names
    where = f"diverged at t = {tk:.4f} s on joint {j + 1} ({names[j]})" if j >= 0 else ""
    if kind == "state":
        what = f"{where}: the state is not finite"
    elif kind == "error":
        what = (
            f"{where}: tracking error {value:.3g} rad exceeds report.divergence_error = "
            f"{sc.divergence_error:g} rad"
        )
    elif kind == "torque":
        what = f"{where}: the controller's torque is not finite"
    elif kind == "friction":
        what = (
            f"stopped at t = {tk:.4f} s: the friction impulse found no consistent stick/slip modes"
        )
    else:
        raise ValueError(f"unknown divergence kind {kind!r}")
    return SimulationDiverged(what + hold_note(tk), t=tk, joint=j if kind != "friction" else None)


def hold_note(tk: float) -> str:
    """What a message adds when its time is negative: the start-up hold."""
    if tk >= 0.0:
        return ""
    return (
        " (t < 0 is the start-up hold, startup.hold: the controller holds the start pose"
        " before the trajectory starts at t = 0)"
    )


def raise_plugin(spec: str, what: str):
    raise PluginError(f"controller {spec!r}: {what}")


def drive(loop, ctrl, reference, spec: str | None, t: np.ndarray, profile: bool = False):
    """The loop of the module docstring with a controller object: sense, step, actuate.

    ``loop`` is a ``_core.Loop`` (the compiled plant) or a ``PyLoop``; ``spec`` names a
    plug-in (None for the built-in controller), whose failures are raised as PluginError.
    After the first measurement and ``reset``, the periods run in ``loop.drive``: the compiled
    loop's, in C++, or ``periods`` below (PyLoop's, and the reference the compiled one is
    held to, bit for bit).  Returns the controller's logged terms (NaN where it has none) and
    its time in ``step``, s."""
    n, K = loop.n, len(t)
    # what the controller is handed cannot change the run: the reference's rows are views of
    # read-only copies, the measurement and the torque fresh arrays every period (y0 and tau0
    # read-only too)
    copies = [np.array(r, dtype=float) for r in reference]
    for c in copies:
        c.flags.writeable = False
    rows = [list(c) for c in copies]  # the rows, indexed cheaply
    tau0 = np.zeros(n)  # the start-up torque (a cold start)
    tau0.flags.writeable = False
    terms = {name: np.full((K, n), np.nan) for name in plugins.TERMS}
    if (y := loop.sense()) is None:
        return terms, 0.0
    y = np.array(y, dtype=float)
    y.flags.writeable = False
    _call(spec, "reset", t[0], ctrl.reset, y, tau0)
    got = loop.drive(ctrl, *rows, y, tau0, profile)
    k = got["periods"]
    if got["failure"] is not None:
        kind, detail = got["failure"]
        if kind == "raised":
            _failed(spec, "step", t[k], detail)
        if kind == "shape":
            what = f"a torque of shape {detail}"
        elif detail == "complex":
            what = "complex numbers, not real torques"
        else:
            what = f"a {detail}, not an array of numbers"

        raise_plugin(
            spec or "built-in",
            f"step returned {what} at t = {t[k]:.4f} s; expected ({n},), one torque per joint"
            + hold_note(t[k]),
        )
    for name, values in got["terms"].items():
        terms[name][:k] = values
    return terms, got["seconds"]


def periods(loop, ctrl, q_des, qd_des, qdd_des, y, tau_prev, profile: bool = False) -> dict:
    """``_core.Loop.drive`` in Python: step ``ctrl`` from the measurement ``y`` and its
    ``tau_prev`` until the loop ends or stops.  The torque is whatever ``np.asarray`` makes
    float64 of shape (n,); after each period each of plugins.TERMS the controller has as n
    numbers is gathered, and one it lacks at any period is not logged.

    A plug-in's hot path: the terms are gathered flat and shaped once at the end."""
    n, k0 = loop.n, loop.k
    sense, actuate, step = loop.sense, loop.actuate, ctrl.step
    flat: dict[str, list] = {name: [] for name in plugins.TERMS}
    clock = time.perf_counter
    seconds = 0.0
    failure: tuple[str, Any] | None = None  # (kind, detail), as Loop.drive has it
    while True:
        k = loop.k
        c0 = clock() if profile else 0.0
        try:
            tau_cmd = step(y, q_des[k], qd_des[k], qdd_des[k], tau_prev)
        except (Exception, SystemExit) as exc:  # a plug-in's sys.exit is its failure too
            failure = ("raised", exc)
            break
        if type(tau_cmd) is not np.ndarray or tau_cmd.dtype != np.float64:
            try:
                if np.iscomplexobj(tau_cmd):  # float64 would drop the imaginary parts
                    failure = ("type", "complex")
                    break
                torque = np.asarray(tau_cmd, dtype=np.float64)
            except Exception:
                failure = ("type", type(tau_cmd).__name__)
                break
        else:
            torque = tau_cmd
        if torque.shape != (n,):
            failure = ("shape", torque.shape)
            break
        if profile:
            seconds += clock() - c0
        if (tau_prev := actuate(torque)) is None:
            break
        for name in list(flat):
            values = _numbers(getattr(ctrl, name, None), n)
            if values is None:
                del flat[name]
            else:
                flat[name].extend(values)
        if (y := sense()) is None:
            break
    done = loop.k - k0
    terms = {name: np.array(values, dtype=float).reshape(done, n) for name, values in flat.items()}
    return {"periods": done, "terms": terms, "seconds": seconds, "failure": failure}


def _numbers(value, n: int) -> Sequence[float] | None:
    """``value`` as n floats (a float64 vector, or a sequence of n items float() takes), or
    None: Loop.drive's rule for a logged term."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1:
        return value.tolist() if value.shape[0] == n else None
    if type(value) is tuple and len(value) == n and all(type(v) is float for v in value):
        return value  # the built-in controller's terms: the common case, taken as they are
    try:
        values = [float(v) for v in value]
    except Exception:
        return None
    return values if len(values) == n else None


def _call(spec: str | None, stage: str, tk: float, method, *args):
    try:
        return method(*args)
    except (Exception, SystemExit) as exc:
        _failed(spec, stage, tk, exc)


def _failed(spec: str | None, stage: str, tk: float, exc: BaseException):
    """A plug-in's exception as a PluginError naming it; the built-in controller's propagates."""
    if spec is None:
        raise exc
    from ..control.sandbox import describe

    raise_plugin(spec, f"{stage} raised at t = {tk:.4f} s: {describe(exc)}{hold_note(tk)}")


class PyLoop:
    """The Python reference of ``_core.Loop`` (core/plant.cpp): the same sense / actuate over
    the Python plant (``eventplant.py``, ``drivetrain.py`` with a drive train, or
    ``plant.py``'s Moreau scheme)."""

    def __init__(self, sc: Scenario, t, reference, noise, profile: bool = False):
        self.sc, self.t, self.noise, self.profile = sc, t, noise, profile
        robot = sc.robot
        self.n = n = robot.n
        self.K = t.shape[0]
        self.k = 0
        self.status, self.fail_k, self.fail_joint, self.fail_value = 0, -1, -1, 0.0
        self.q_des = reference[0]
        self.plant: DrivePlant | EventPlant | Plant
        self.motor: DrivePlant | None = None  # the plant with a drive train, whose motors move
        if sc.drive is not None:
            self.plant = self.motor = DrivePlant(
                robot, sc.friction, sc.disturbance, sc.drive, sc.plant_step
            )
        else:
            make_plant = EventPlant if sc.integrator == "rk4-events" else Plant
            self.plant = make_plant(robot, sc.friction, sc.disturbance, sc.plant_step)
        # what the encoder reads: the motor (drive train, sensor.at = "motor") or the link
        self.on_motor = self.motor is not None and sc.encoder.at == "motor"
        self.plant.reset(np.array(sc.trajectory.start, dtype=float), np.zeros(n), t[0])
        self.plant.profile = profile
        self.nle_data = robot.model.createData()
        self._log = {
            k: np.zeros((self.K, n)) for k in ("q", "qd", "y", "tau_cmd", "tau", "soft", "hard")
        }
        self._saturated = np.zeros((self.K, n), dtype=bool)
        self._read = np.zeros((self.K, n))  # the positions the encoder read, per instant
        self.times = {"sensor": 0.0, "plant": 0.0, "bookkeeping": 0.0}
        self._codes = {name: code for code, name in compiled.STATUS.items()}
        self.latency = sc.encoder.latency
        act = sc.actuator
        self.schedule = None if act.ideal else act.schedule(sc.gains.period, sc.plant_step)
        self.felt = np.zeros(n)  # the torque the arm feels, behind the torque loop

    def _fail(self, kind: str, joint: int, value: float) -> None:
        self.status, self.fail_k = self._codes[kind], self.k
        self.fail_joint, self.fail_value = joint, value
        self.K = self.k
        return None

    def sense(self):
        if self.k >= self.K:
            return None
        c0 = time.perf_counter() if self.profile else 0.0
        k, q, v = self.k, self.plant.q, self.plant.v
        finite = np.isfinite(q) & np.isfinite(v)
        if self.motor is not None:
            finite &= np.isfinite(self.motor.theta) & np.isfinite(self.motor.omega)
        if not finite.all():
            return self._fail("state", int(np.argmin(finite)), np.nan)
        err = np.abs(self.q_des[k] - q)
        j = int(np.argmax(err))
        if err[j] > self.sc.divergence_error:
            return self._fail("error", j, err[j])
        self.q_k, self.v_k = q, v
        self.w_k = v if self.motor is None else self.motor.omega
        # the sensor's latency: y_k of q(t_{k - latency}), the start pose before the run began
        pos = self.motor.theta if self.on_motor and self.motor is not None else q
        self._read[k] = pos
        src = max(k - self.latency, 0)
        seen = self._read[src]
        y = self.sc.encoder.measure(seen, None if self.noise is None else self.noise[k])
        self._log["y"][k] = y
        if self.profile:
            self.times["sensor"] += time.perf_counter() - c0
        return y

    def actuate(self, tau_cmd):
        c0 = time.perf_counter() if self.profile else 0.0
        sc, k = self.sc, self.k
        finite = np.isfinite(tau_cmd)
        if not finite.all():
            return self._fail("torque", int(np.argmin(finite)), np.nan)
        tau = np.clip(tau_cmd, -sc.torque_limit, sc.torque_limit)
        try:
            if self.schedule is None:
                dry = self.plant.advance(tau, sc.substeps).dry
            else:
                dry = self._hold_delayed(tau)
        except FrictionSolveError:
            return self._fail("friction", -1, np.nan)
        c1 = time.perf_counter() if self.profile else 0.0
        log = self._log
        log["q"][k] = self.q_k
        log["qd"][k] = self.v_k
        log["tau_cmd"][k] = tau_cmd
        log["tau"][k] = tau
        log["soft"][k] = soft_terms(
            sc, sc.robot.model, self.nle_data, self.t[k], self.q_k, self.v_k, self.w_k
        )
        log["hard"][k] = dry
        self._saturated[k] = tau != tau_cmd
        self.k += 1
        if self.profile:
            self.times["plant"] += c1 - c0
            self.times["bookkeeping"] += time.perf_counter() - c1
        return tau

    def _hold_delayed(self, applied: np.ndarray) -> np.ndarray:
        """The period in the pieces of the actuator's delay (actuator.py), each felt through
        the torque loop; the period's mean dry friction torque."""
        plan, k, act = self.schedule, self.k, self.sc.actuator
        assert plan is not None

        def command(j: int) -> np.ndarray:  # tau_j as applied (zero before the start)
            return applied if j == k else self._log["tau"][j] if j >= 0 else np.zeros(self.n)

        pieces = [] if plan.early is None else [(command(k - plan.lag - 1), *plan.early)]
        pieces.append((command(k - plan.lag), *plan.late))
        loop = not np.isinf(act.bandwidth)
        total, length = np.zeros(self.n), 0.0
        for u, steps, h in pieces:
            held = Torque(u, self.felt, self.plant.t, act.bandwidth) if loop else u
            T = steps * h
            total += self.plant.advance(held, steps, h).dry * T
            self.felt = act.settle(self.felt, u, T)
            length += T
        return total / length

    def drive(self, ctrl, q_des, qd_des, qdd_des, y, tau_prev, profile: bool = False) -> dict:
        """The periods, as ``_core.Loop.drive``: ``periods`` over this loop."""
        return periods(self, ctrl, q_des, qd_des, qdd_des, y, tau_prev, profile)

    def log(self) -> dict:
        out = {k: v[: self.K] for k, v in self._log.items()}
        out["saturated"] = self._saturated[: self.K]
        return out

    @property
    def timings(self) -> dict:
        # the plant's share splits into the dynamics (disturbance, ABA, CRBA) and the friction
        # solve; what is left of it is the plant loop's own bookkeeping
        p = self.plant.timings
        return {
            "sensor": self.times["sensor"],
            "dynamics": p["dynamics"],
            "friction": p["friction"],
            "bookkeeping": self.times["bookkeeping"]
            + self.times["plant"]
            - p["dynamics"]
            - p["friction"],
        }


def soft_terms(
    sc: Scenario, model, data, tk: float, q: np.ndarray, v: np.ndarray, w=None
) -> np.ndarray:
    """C qd + G + B qd + tau_d at an instant: the soft nonlinearities (eq. 39), N m.  With a
    drive train the viscous friction is the motor's, B w (w: the motor's velocity)."""
    nle = pin.nonLinearEffects(model, data, q, v)
    return nle + sc.friction.viscous * (v if w is None else w) + sc.disturbance.torque(tk, q, v)


def make_result(
    sc: Scenario, controller: str, t, reference, log: dict, saturated, wall: float, timings: dict
) -> SimulationResult:
    """The result object of one run from its logged arrays."""
    q_des, qd_des, qdd_des = reference
    out = sc.output
    if out.space == "cartesian":
        x_des = sc.shared(
            f"frame positions {out.frame} {out.columns}", lambda: frame_positions(out, q_des)
        )
        error = x_des - frame_positions(out, log["q"])
    else:
        error = q_des - log["q"]
    return SimulationResult(  # its own copies of the inputs the runs share (Scenario.shared)
        scenario=sc.name,
        controller=controller,
        joint_names=sc.robot.joint_names,
        settle_time=sc.settle_time,
        t=t.copy(),
        q_des=q_des.copy(),
        qd_des=qd_des.copy(),
        qdd_des=qdd_des.copy(),
        saturated=saturated,
        columns=out.columns,
        space=out.space,
        error=error,
        payload=sc.payload,
        wall_time=wall,
        timings=timings,
        **log,
    )


def frame_positions(output, q: np.ndarray) -> np.ndarray:
    """World position of ``output.frame`` along ``output.columns`` for each row of q, m."""
    model = output.model
    data = model.createData()
    fid = model.getFrameId(output.frame)
    axes = ["XYZ".index(a) for a in output.columns]
    x = np.empty((q.shape[0], len(axes)))
    for k in range(q.shape[0]):
        pin.forwardKinematics(model, data, q[k])
        x[k] = pin.updateFramePlacement(model, data, fid).translation[axes]
    return x
