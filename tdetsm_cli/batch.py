"""Lockstep batches: N runs that share a time grid, stepped together in one loop.

The runs may differ in controller, gains, seed, sensor, friction, payload or armature; they
must share the control period, the hold, the duration, the plant step and the disturbance.
Each control period:

- every run's sensor draws from its own generator (as it would alone);
- one controller object computes eq. (13) for all runs at once on (N, n) arrays;
- the runs whose joints all slide take their RK4 steps together on (N, n) arrays, with one
  ``pin.aba`` call per run and stage (each run keeps its own model: a payload changes it);
  a run in which a friction event occurs, or that has a stuck joint, is advanced by its own
  event plant (``eventplant.py``) from the period's start instead.

Every operation is the one the single run does, element for element, so a run in a batch
gives the same numbers as the same run alone, bit for bit.  A run that diverges is reported as
such and stops; the others go on.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from .controllers import CONTROLLERS, Gains, TDEController, gains_for
from .errors import ScenarioError, SimulationDiverged, UserInputError
from .eventplant import EventPlant, rk4_step
from .friction import FrictionSolveError
from .scenarios import Scenario
from .simulation import LOGGED, _check, _check_torque, control_instants, make_result, soft_terms


def _same_disturbance(a, b) -> bool:
    if len(a.terms) != len(b.terms):
        return False
    for x, y in zip(a.terms, b.terms):
        if type(x) is not type(y):
            return False
        for name in x.__dataclass_fields__:
            if not np.array_equal(getattr(x, name), getattr(y, name)):
                return False
    return True


def check_batchable(scenarios: list[Scenario]) -> None:
    """Raise ``UserInputError`` unless the scenarios can share one lockstep batch."""
    first = scenarios[0]
    for sc in scenarios[1:]:
        same = (sc.n == first.n and sc.gains.period == first.gains.period and sc.hold == first.hold
                and sc.duration == first.duration and sc.plant_step == first.plant_step
                and _same_disturbance(sc.disturbance, first.disturbance))
        if not same:
            raise UserInputError(f"{sc.name} and {first.name} cannot share a batch: they differ in "
                                 "joints, control period, hold, duration, plant step or disturbance")
    bad = [sc.name for sc in scenarios if sc.integrator != "rk4-events"]
    if bad:
        raise UserInputError(f"{bad[0]}: a batch needs plant.integrator = \"rk4-events\"")


def simulate_batch(cases: list[tuple[Scenario, str, int | None]]) -> list:
    """Run ``(scenario, controller, seed)`` cases in lockstep; one result (or the run's
    ``SimulationDiverged``) per case, in order.  Seed None means the scenario's ``run.seed``."""
    start = time.perf_counter()
    scs = [c[0] for c in cases]
    check_batchable(scs)
    for sc, controller, _ in cases:
        if controller not in CONTROLLERS:
            raise UserInputError(f"unknown controller {controller!r}: one of {', '.join(CONTROLLERS)}")
        if controller == "tsm-lpf" and sc.gains.lpf_cutoff is None:
            raise ScenarioError(f"{sc.path}: control.lpf_cutoff: missing: the tsm-lpf controller needs it")
    N, n = len(cases), scs[0].n
    first = scs[0]
    L, h, steps = first.gains.period, first.plant_step, first.substeps
    t = control_instants(first)
    K = t.shape[0]

    # controllers: one object over (N, n); the low-pass form is applied per run below
    per_run = [gains_for(c, sc.gains) for sc, c, _ in cases]
    stack = lambda name: np.array([getattr(g, name) for g in per_run])
    ctrl = TDEController(Gains(m_bar=stack("m_bar"), k_p=stack("k_p"), k_d=stack("k_d"),
                               beta=stack("beta"), gamma=stack("gamma"), period=L))
    lpf = np.array([g.lpf_cutoff is not None for g in per_run])
    a_lpf = np.array([(g.lpf_cutoff or 0.0) * L for g in per_run])[:, None]

    plants = [EventPlant(sc.robot, sc.friction, sc.disturbance, h) for sc in scs]
    rngs = [np.random.default_rng(sc.seed if seed is None else seed) for sc, _, seed in cases]
    refs = [sc.trajectory.sample(t) for sc in scs]
    q_des = np.stack([r[0] for r in refs])
    qd_des = np.stack([r[1] for r in refs])
    qdd_des = np.stack([r[2] for r in refs])
    for p, sc in zip(plants, scs):
        p.reset(np.array(sc.trajectory.start, dtype=float), np.zeros(n), t[0])
    limit = np.stack([sc.torque_limit for sc in scs])
    fr = [sc.friction for sc in scs]
    B = np.stack([f.viscous for f in fr])
    Fc = np.stack([f.coulomb for f in fr])
    Fs = np.stack([f.static for f in fr])
    vs = np.stack([f.stribeck_velocity for f in fr])
    stribeck = np.array([f.has_stribeck for f in fr])[:, None]
    dry_joint = Fs > 0.0
    dist = first.disturbance
    models = [sc.robot.model for sc in scs]
    datas = [m.createData() for m in models]
    nle_datas = [m.createData() for m in models]

    log = {k: np.zeros((N, K, n)) for k in LOGGED}
    saturated = np.zeros((N, K, n), dtype=bool)
    failed: dict[int, SimulationDiverged] = {}
    active = np.ones(N, dtype=bool)
    Q = np.stack([p.q for p in plants])
    V = np.stack([p.v for p in plants])
    Y = np.zeros((N, n))
    tau_prev = None
    t_plant = t[0]

    def level(rows, v):
        """The Stribeck level F(v) of friction.py, row by row (F_c where there is no drop)."""
        x = v / vs[rows]
        fc = Fc[rows]
        return np.where(stribeck[rows], fc + (Fs[rows] - fc) * np.exp(-x * x), fc)

    def accel(rows, tt, q, v, tau, sigma):
        tau_d = dist.torque(tt, q, v)
        f_dry = level(rows, v) * sigma
        u = tau - tau_d - B[rows] * v - f_dry
        a = np.empty_like(q)
        for j, i in enumerate(rows):
            a[j] = pin.aba(models[i], datas[i], q[j], v[j], u[j])
        return a, f_dry, tau_d

    for k in range(K):
        tk = t[k]
        for i in np.flatnonzero(active):
            try:
                _check(scs[i], scs[i].robot, tk, Q[i], V[i], q_des[i, k])
            except SimulationDiverged as exc:
                failed[i], active[i] = exc, False
        for i in np.flatnonzero(active):
            Y[i] = scs[i].encoder.measure(Q[i], rngs[i])
        if k == 0:
            ctrl.reset(Y.copy())
        tau_cmd = ctrl.step(Y.copy(), q_des[:, k], qd_des[:, k], qdd_des[:, k], tau_prev)
        if lpf.any():
            filtered = a_lpf / (1.0 + a_lpf) * tau_cmd + 1.0 / (1.0 + a_lpf) * (
                tau_prev if tau_prev is not None else ctrl.tau0)
            tau_cmd = np.where(lpf[:, None], filtered, tau_cmd)
        for i in np.flatnonzero(active):
            try:
                _check_torque(scs[i].robot, tk, tau_cmd[i])
            except SimulationDiverged as exc:
                failed[i], active[i] = exc, False
        tau = np.clip(tau_cmd, -limit, limit)
        tau = np.where(active[:, None], tau, 0.0)  # a stopped run's row is never integrated

        # -- plant: the all-sliding runs together, the others (and any event) on their own
        q0, v0 = Q.copy(), V.copy()
        dry_T = np.zeros((N, n))
        dist_T = np.zeros((N, n))
        fast = np.array([active[i] and plants[i]._decided and not plants[i].stuck.any()
                         for i in range(N)])
        rows = np.flatnonzero(fast)
        if rows.size:
            sig = np.stack([plants[i].sigma for i in rows])
            q, v, tt = Q[rows], V[rows], t_plant
            tr = tau[rows]
            k1 = accel(rows, tt, q, v, tr, sig)
            redo = np.zeros(rows.size, dtype=bool)
            dsum = np.zeros_like(q)
            tsum = np.zeros_like(q)
            stage = lambda t_, q_, v_: accel(rows, t_, q_, v_, tr, sig)
            for s_ in range(steps):
                target = t_plant + (s_ + 1) * h
                q, v, f_int, d_int = rk4_step(stage, tt, q, v, target - tt, k1)
                dsum = dsum + f_int
                tsum = tsum + d_int
                tt = target
                redo |= np.any(dry_joint[rows] & (v * sig < 0.0), axis=1)
                if s_ < steps - 1:
                    k1 = accel(rows, tt, q, v, tr, sig)
            keep = ~redo
            Q[rows[keep]], V[rows[keep]] = q[keep], v[keep]
            dry_T[rows[keep]], dist_T[rows[keep]] = dsum[keep], tsum[keep]
            for i in rows[keep]:
                p = plants[i]
                p.q, p.v, p.t = Q[i].copy(), V[i].copy(), t_plant + steps * h
            slow = np.flatnonzero(active & ~fast).tolist() + rows[redo].tolist()
        else:
            slow = np.flatnonzero(active).tolist()
        T = steps * h
        periods = {}
        for i in slow:
            p = plants[i]
            p.q, p.v, p.t = q0[i].copy(), v0[i].copy(), t_plant
            try:
                periods[i] = p.advance(tau[i], steps)
            except FrictionSolveError as exc:
                failed[i] = SimulationDiverged(f"stopped at t = {tk:.4f} s: {exc}", t=tk, joint=None)
                active[i] = False
                continue
            Q[i], V[i] = p.q, p.v
        t_plant = t_plant + T

        # -- the log, as the single run writes it
        for i in np.flatnonzero(active):
            log["q"][i, k], log["qd"][i, k] = q0[i], v0[i]
            log["soft"][i, k] = soft_terms(scs[i], models[i], nle_datas[i], tk, q0[i], v0[i])
            log["hard"][i, k] = periods[i].dry if i in periods else dry_T[i] / T
        log["y"][:, k], log["tau_cmd"][:, k], log["tau"][:, k] = Y, tau_cmd, tau
        log["n_hat"][:, k], log["injection"][:, k] = ctrl.n_hat, ctrl.injection
        log["correction"][:, k], log["s"][:, k] = ctrl.correction, ctrl.s
        saturated[:, k] = tau != tau_cmd
        tau_prev = tau
        if not active.any():
            break

    wall = (time.perf_counter() - start) / N
    out = []
    for i, (sc, controller, _) in enumerate(cases):
        if i in failed:
            out.append(failed[i])
            continue
        run_log = {name: log[name][i] for name in LOGGED}
        out.append(make_result(sc, controller, t, (q_des[i], qd_des[i], qdd_des[i]), run_log,
                               saturated[i], wall, {}))
    return out
