"""The simulation loop: trajectory -> sensor -> controller -> actuator -> plant, at rate 1/L.

    for each control instant t_k = -hold + k L:
        y_k = encoder(q(t_k))                      measured positions (noise, quantization)
        tau_k = controller(y_k, q_d(t_k), tau_{k-1})   model-free, eq. (13) family
        tau_k <- saturate(tau_k)                   actuator limits; this is what is fed back
        plant.advance(tau_k, L / h steps)          zero-order hold over the period

Errors are the true tracking errors q_d(t_k) - q(t_k) at the control instants (the plant's
position, not the measurement).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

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
             profile: bool = False) -> SimulationResult:
    """Run one scenario with one controller of the family.

    ``seed`` (default: the scenario's ``run.seed``) seeds the sensor noise: the same scenario,
    controller and seed give the same arrays, bit for bit.  ``profile`` records where the
    wall time goes (``result.timings``: dynamics, friction, controller, sensor, bookkeeping,
    in s), at some cost in speed.

    Raises ``SimulationDiverged`` when the state turns non-finite or the error passes the
    scenario's ``report.divergence_error``.
    """
    start = time.perf_counter()
    sc = scenario
    robot = sc.robot
    n = robot.n
    if controller not in CONTROLLERS:
        raise UserInputError(f"unknown controller {controller!r}: one of {', '.join(CONTROLLERS)}")
    if controller == "tsm-lpf" and sc.gains.lpf_cutoff is None:
        raise ScenarioError(f"{sc.path}: control.lpf_cutoff: missing: the tsm-lpf controller needs it")
    gains = gains_for(controller, sc.gains)
    ctrl = TDEController(gains)
    make_plant = EventPlant if sc.integrator == "rk4-events" else Plant
    plant = make_plant(robot, sc.friction, sc.disturbance, sc.plant_step)
    rng = np.random.default_rng(sc.seed if seed is None else seed)
    t = control_instants(sc)
    K = t.shape[0]
    q_des, qd_des, qdd_des = sc.trajectory.sample(t)
    q0 = np.array(sc.trajectory.start, dtype=float)
    plant.reset(q0, np.zeros(n), t[0])
    steps = sc.substeps
    limit = sc.torque_limit
    nle_data = robot.model.createData()

    log = {k: np.zeros((K, n)) for k in LOGGED}
    saturated = np.zeros((K, n), dtype=bool)
    timings = {"plant": 0.0, "controller": 0.0, "sensor": 0.0, "bookkeeping": 0.0}
    plant.profile = profile
    clock = time.perf_counter

    tau_prev = None
    for k in range(K):
        tk = t[k]
        q, v = plant.q, plant.v
        _check(sc, robot, tk, q, v, q_des[k])
        c0 = clock() if profile else 0.0
        y = sc.encoder.measure(q, rng)
        if k == 0:
            ctrl.reset(y)
        c1 = clock() if profile else 0.0
        tau_cmd = ctrl.step(y, q_des[k], qd_des[k], qdd_des[k], tau_prev)
        _check_torque(robot, tk, tau_cmd)
        tau = np.clip(tau_cmd, -limit, limit)
        c2 = clock() if profile else 0.0
        try:
            period = plant.advance(tau, steps)
        except FrictionSolveError as exc:
            raise SimulationDiverged(f"stopped at t = {tk:.4f} s: {exc}", t=tk, joint=None) from None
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
    return make_result(sc, controller, t, (q_des, qd_des, qdd_des), log, saturated,
                       time.perf_counter() - start, timings)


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


def _check_torque(robot, tk: float, tau_cmd: np.ndarray) -> None:
    if not np.all(np.isfinite(tau_cmd)):
        j = int(np.argmin(np.isfinite(tau_cmd)))
        raise SimulationDiverged(
            f"diverged at t = {tk:.4f} s on joint {j + 1} ({robot.joint_names[j]}): "
            "the controller's torque is not finite", t=tk, joint=j)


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


def _check(sc: Scenario, robot, tk: float, q: np.ndarray, v: np.ndarray, q_d: np.ndarray) -> None:
    finite = np.isfinite(q) & np.isfinite(v)
    if not finite.all():
        j = int(np.argmin(finite))
        raise SimulationDiverged(
            f"diverged at t = {tk:.4f} s on joint {j + 1} ({robot.joint_names[j]}): "
            "the state is not finite", t=tk, joint=j)
    err = np.abs(q_d - q)
    j = int(np.argmax(err))
    if err[j] > sc.divergence_error:
        raise SimulationDiverged(
            f"diverged at t = {tk:.4f} s on joint {j + 1} ({robot.joint_names[j]}): tracking "
            f"error {err[j]:.3g} rad exceeds report.divergence_error = {sc.divergence_error:g} rad",
            t=tk, joint=j)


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
