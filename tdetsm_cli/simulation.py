"""The simulation loop: trajectory -> sensor -> controller -> actuator -> plant, at rate 1/L.

    for each control instant t_k = -hold + k L:
        y_k = encoder(q(t_k))                      measured positions (noise, quantization)
        tau_k = controller(y_k, q_d(t_k), tau_{k-1})   model-free, eq. (13) family
        tau_k <- saturate(tau_k)                   actuator limits; this is what is fed back
        plant.advance(tau_k, L / h steps)          zero-order hold over the period

Errors are the true tracking errors q_d(t_k) - q(t_k) at the control instants (the plant's
position, not the measurement).

The loop runs in the compiled core (``core/plant.cpp`` via ``compiled.py``) where it can be
built; ``run_python`` below is the same loop in Python, the reference the core mirrors
and the fallback where it cannot (tests/test_compiled.py compares the two).  The sensor noise
of a run is drawn up front (``Encoder.draw_noise``), so both see the same numbers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from . import compiled
from .controllers import CONTROLLERS, TDEController, gains_for
from .errors import ScenarioError, SimulationDiverged, UserInputError
from .friction import FrictionSolveError
from .eventplant import EventPlant
from .plant import Plant
from .scenarios import Scenario


@dataclass
class SimulationResult:
    """One run.  Arrays are (K,) for ``t`` and (K, n) otherwise, SI units.

    t : control instants, s (negative during the start-up hold).
    q, qd : true joint positions (rad) and velocities (rad/s) at the instants.
    q_des, qd_des, qdd_des : desired trajectory.   y : measured positions.
    tau_cmd : the controller's torque; tau : the applied (saturated) torque, N m.
    n_hat : TDE estimate tau_{t-L} - M_bar qdd_{t-L}.   injection : M_bar u_0.
    correction : M_bar beta sig(s)^gamma (the TSM torque).   s : the sliding variable (3).
    soft : C qd + G + B qd + tau_d at the instants (the TDE-compatible "soft" terms, eq. 39).
    hard : Coulomb/stiction torque, averaged over the period after each instant (eq. 40).
    saturated : (K, n) bool, the commanded torque exceeded the limit.
    columns, error : the report's space and the true error in it, (K, m): the joint error
    q_d - q (rad), or the frame's world position from forward kinematics of q_d minus that of
    q (m).  ``rms`` and ``max_error`` measure ``error``.
    payload : kg carried at the end effector in the plant.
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
    soft: np.ndarray
    hard: np.ndarray
    saturated: np.ndarray
    columns: tuple = ()
    error: np.ndarray = None
    payload: float = 0.0
    wall_time: float = 0.0
    timings: dict = field(default_factory=dict)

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


LOGGED = ("q", "qd", "y", "tau_cmd", "tau", "n_hat", "injection", "correction", "s", "soft", "hard")


def _delay_difference(x: np.ndarray) -> np.ndarray:
    d = np.zeros_like(x)
    d[1:] = x[1:] - x[:-1]
    return d


def control_instants(scenario: Scenario) -> np.ndarray:
    """t_k = -hold + k L, k = 0 .. K, s."""
    L = scenario.gains.period
    k_end = int(round((scenario.hold + scenario.duration) / L))
    return -scenario.hold + L * np.arange(k_end + 1)


def simulate(scenario: Scenario, controller: str = "tsm", *, seed: int | None = None,
             profile: bool = False, engine: str = "auto") -> SimulationResult:
    """Run one scenario with one controller of the family.

    ``seed`` (default: the scenario's ``run.seed``) seeds the sensor noise: the same scenario,
    controller and seed give the same arrays, bit for bit.  ``profile`` records where the
    wall time goes (``result.timings``: dynamics, friction events, controller, sensor,
    bookkeeping, in s), at some cost in speed.

    The default integrator runs in the compiled core (``compiled.py``) where it can be built,
    else in Python (``eventplant.py``); ``plant.integrator = "moreau"`` runs in Python.
    ``engine = "python"`` runs the Python implementation in any case (to cross-check).

    Raises ``SimulationDiverged`` when the state turns non-finite or the error passes the
    scenario's ``report.divergence_error``.
    """
    outcome = Prepared(scenario, controller, seed, profile, engine)
    if outcome.compiled:
        compiled.run([outcome.core])
        result = outcome.finish(profile)
    else:
        result = run_python(outcome, profile)
    if isinstance(result, SimulationDiverged):
        raise result
    return result


class Prepared:
    """One run set up: validated controller, gains, time grid, reference and sensor noise;
    with ``core``, the compiled core's arguments when the run goes there."""

    def __init__(self, sc: Scenario, controller: str, seed: int | None, profile: bool = False,
                 engine: str = "auto"):
        self.start = time.perf_counter()
        if controller not in CONTROLLERS:
            raise UserInputError(f"unknown controller {controller!r}: one of {', '.join(CONTROLLERS)}")
        if controller == "tsm-lpf" and sc.gains.lpf_cutoff is None:
            raise ScenarioError(f"{sc.path}: control.lpf_cutoff: missing: the tsm-lpf controller needs it")
        self.sc, self.controller = sc, controller
        self.gains = gains_for(controller, sc.gains)
        self.t = control_instants(sc)
        self.reference = sc.trajectory.sample(self.t)
        rng = np.random.default_rng(sc.seed if seed is None else seed)
        self.noise = sc.encoder.draw_noise(rng, self.t.shape[0], sc.n)
        if engine not in ("auto", "python"):
            raise UserInputError(f"unknown engine {engine!r}: auto or python")
        self.compiled = (engine == "auto" and sc.integrator == "rk4-events"
                         and compiled.engine_for(sc.robot))
        self.core = (compiled.CoreRun(sc, self.gains, self.t, self.reference, self.noise, profile)
                     if self.compiled else None)

    def finish(self, profile: bool = False) -> SimulationResult | SimulationDiverged:
        """The result of the compiled run (or its divergence)."""
        spec, sc = self.core.spec, self.sc
        if spec.status:
            return diverged(sc, compiled.STATUS[spec.status], self.t[spec.fail_k],
                            spec.fail_joint, spec.fail_value)
        timings = {}
        if profile:
            timings = {"dynamics": spec.time_plant, "friction": spec.time_events,
                       "controller": spec.time_controller, "sensor": spec.time_sensor,
                       "bookkeeping": spec.time_log}
        log = self.core.out
        saturated = self.core.saturated.astype(bool)
        self.core = None  # the arrays now belong to the result
        return make_result(sc, self.controller, self.t, self.reference, log, saturated,
                           time.perf_counter() - self.start, timings)


def diverged(sc: Scenario, kind: str, tk: float, j: int, value: float) -> SimulationDiverged:
    """The divergence of a run: ``kind`` is state, error, torque or friction."""
    names = sc.robot.joint_names
    where = f"diverged at t = {tk:.4f} s on joint {j + 1} ({names[j]})" if j >= 0 else ""
    if kind == "state":
        return SimulationDiverged(f"{where}: the state is not finite", t=tk, joint=j)
    if kind == "error":
        return SimulationDiverged(
            f"{where}: tracking error {value:.3g} rad exceeds report.divergence_error = "
            f"{sc.divergence_error:g} rad", t=tk, joint=j)
    if kind == "torque":
        return SimulationDiverged(f"{where}: the controller's torque is not finite", t=tk, joint=j)
    if kind == "friction":
        return SimulationDiverged(f"stopped at t = {tk:.4f} s: the friction impulse found no "
                                  "consistent stick/slip modes", t=tk, joint=None)
    raise RuntimeError(f"the compiled core could not build the model of {sc.robot.urdf}")


def run_python(run: Prepared, profile: bool) -> SimulationResult | SimulationDiverged:
    """The loop of the module docstring in Python (the reference the compiled core mirrors)."""
    sc = run.sc
    robot = sc.robot
    n = robot.n
    ctrl = TDEController(run.gains)
    make_plant = EventPlant if sc.integrator == "rk4-events" else Plant
    plant = make_plant(robot, sc.friction, sc.disturbance, sc.plant_step)
    t = run.t
    K = t.shape[0]
    q_des, qd_des, qdd_des = run.reference
    plant.reset(np.array(sc.trajectory.start, dtype=float), np.zeros(n), t[0])
    steps = sc.substeps
    limit = sc.torque_limit
    nle_data = robot.model.createData()
    noise = run.noise

    log = {k: np.zeros((K, n)) for k in LOGGED}
    saturated = np.zeros((K, n), dtype=bool)
    timings = {"plant": 0.0, "controller": 0.0, "sensor": 0.0, "bookkeeping": 0.0}
    plant.profile = profile
    clock = time.perf_counter

    tau_prev = None
    for k in range(K):
        tk = t[k]
        q, v = plant.q, plant.v
        bad = _check(sc, tk, q, v, q_des[k])
        if bad:
            return bad
        c0 = clock() if profile else 0.0
        y = sc.encoder.measure(q, None if noise is None else noise[k])
        if k == 0:
            ctrl.reset(y)
        c1 = clock() if profile else 0.0
        tau_cmd = ctrl.step(y, q_des[k], qd_des[k], qdd_des[k], tau_prev)
        if not np.all(np.isfinite(tau_cmd)):
            return diverged(sc, "torque", tk, int(np.argmin(np.isfinite(tau_cmd))), np.nan)
        tau = np.clip(tau_cmd, -limit, limit)
        c2 = clock() if profile else 0.0
        try:
            period = plant.advance(tau, steps)
        except FrictionSolveError:
            return diverged(sc, "friction", tk, -1, np.nan)
        c3 = clock() if profile else 0.0
        log["q"][k] = q
        log["qd"][k] = v
        log["y"][k] = y
        log["tau_cmd"][k] = tau_cmd
        log["tau"][k] = tau
        log["n_hat"][k] = ctrl.n_hat
        log["injection"][k] = ctrl.injection
        log["correction"][k] = ctrl.correction
        log["s"][k] = ctrl.s
        log["soft"][k] = soft_terms(sc, robot.model, nle_data, tk, q, v)
        log["hard"][k] = period.dry
        saturated[k] = tau != tau_cmd
        tau_prev = tau
        if profile:
            c4 = clock()
            timings["sensor"] += c1 - c0
            timings["controller"] += c2 - c1
            timings["plant"] += c3 - c2
            timings["bookkeeping"] += c4 - c3
    if profile:
        # the plant's share splits into the dynamics (disturbance, ABA, CRBA) and the friction
        # solve; what is left of it is the plant loop's own bookkeeping
        plant_total = timings.pop("plant")
        timings["dynamics"] = plant.timings["dynamics"]
        timings["friction"] = plant.timings["friction"]
        timings["bookkeeping"] += plant_total - timings["dynamics"] - timings["friction"]
    return make_result(sc, run.controller, t, run.reference, log, saturated,
                       time.perf_counter() - run.start, timings)


def soft_terms(sc: Scenario, model, data, tk: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C qd + G + B qd + tau_d at an instant: the soft nonlinearities (eq. 39), N m."""
    nle = pin.nonLinearEffects(model, data, q, v)
    return nle + sc.friction.viscous * v + sc.disturbance.torque(tk, q, v)


def make_result(sc: Scenario, controller: str, t, reference, log: dict, saturated, wall: float,
                timings: dict) -> SimulationResult:
    """The result object of one run from its logged arrays."""
    q_des, qd_des, qdd_des = reference
    out = sc.output
    if out.space == "cartesian":
        error = frame_positions(out, q_des) - frame_positions(out, log["q"])
    else:
        error = q_des - log["q"]
    return SimulationResult(
        scenario=sc.name, controller=controller, joint_names=sc.robot.joint_names,
        settle_time=sc.settle_time, t=t, q_des=q_des, qd_des=qd_des, qdd_des=qdd_des,
        saturated=saturated, columns=out.columns, error=error, payload=sc.payload,
        wall_time=wall, timings=timings, **log,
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


def _check(sc: Scenario, tk: float, q: np.ndarray, v: np.ndarray,
           q_d: np.ndarray) -> SimulationDiverged | None:
    """The divergence of a state that is not finite or too far off, else None."""
    finite = np.isfinite(q) & np.isfinite(v)
    if not finite.all():
        return diverged(sc, "state", tk, int(np.argmin(finite)), np.nan)
    err = np.abs(q_d - q)
    j = int(np.argmax(err))
    if err[j] > sc.divergence_error:
        return diverged(sc, "error", tk, j, err[j])
    return None


def run_controllers(scenario: Scenario, controllers: list[str] | None = None, *,
                    seed: int | None = None) -> dict[str, SimulationResult | SimulationDiverged]:
    """Run several controllers on the same plant and noise; a divergence is kept, not raised."""
    outcomes: dict[str, SimulationResult | SimulationDiverged] = {}
    for name in controllers or scenario.controllers:
        try:
            outcomes[name] = simulate(scenario, name, seed=seed)
        except SimulationDiverged as exc:
            outcomes[name] = exc
    return outcomes
