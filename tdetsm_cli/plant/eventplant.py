"""The plant integrated by RK4 between friction events, with the events located in the step.

Between stick/slip events the dynamics are smooth: the torque is held over the control period,
a sliding joint feels F(v) sgn(v) + B v with a fixed sign, a stuck joint is held (v = 0) by
whatever friction torque lambda the constrained dynamics need,

    all sliding:  qdd = aba(q, v, tau - tau_d - B v - F(v) sigma)
    some stuck:   M_FF qdd_F = (tau - tau_d - B v - F(v) sigma - nle(q, v))_F,  qdd_S = 0,
                  lambda_S = (tau - tau_d - nle - M qdd)_S             (M, nle from Pinocchio)

so classical RK4 steps of length h (h divides the control period) are accurate to O(h^4).
After each step the event functions are checked: a sliding joint whose velocity changed sign,
a stuck joint whose holding torque |lambda| passed its breakaway level F_s.  The first event in
the step is located on the step length (Illinois false position, to 1e-10 of the step), the
state is moved there, and the new modes are decided by the set-valued friction solve of
``friction.py`` over a vanishing step (which handles coupled joints exactly: stick, or break
away / reverse, the way the joint is pushed); then integration continues to the end of the
period.  Should events pile up in one period (more than MAX_EVENTS, e.g. a chattering
contact), the rest of that period is stepped with the first-order Moreau scheme of
``plant.py``, which is robust at any step.

``core/plant.cpp`` is this class compiled, function for function (the default engine); this
module is the reference it is tested against and the fallback where it cannot be built.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from .. import _core
from ..model.disturbance import Disturbance
from ..model.friction import FrictionSolver, JointFriction
from ..model.robots import Robot, mass_matrix
from .plant import PeriodTorques, Plant

# the event plant's constants, defined once in the core (core.hpp) for both plants
MAX_EVENTS: int = _core.MAX_EVENTS  # per advance, before the Moreau scheme
DECIDE_STEP: float = _core.DECIDE_STEP  # s, the short step of the mode decision
LOCATE_ITER: int = _core.LOCATE_ITER  # most evaluations to locate one event
FALLBACK_STEPS: int = _core.FALLBACK_STEPS  # Moreau steps per remaining period in a fallback


def illinois(G, glo: float, ghi: float, trig: np.ndarray) -> float:
    """The fraction of a step at (just after) its first event, by Illinois false position on
    [0, 1]: ``G(theta, trig)`` gives the smallest normalized event function of the events in
    ``trig`` at that fraction and the events triggered there; glo, ghi its values at the
    ends.  Should another event show up first, the bracket moves to it.  Shared by the rigid
    plant (EventPlant._locate) and the drive train (DrivePlant._locate)."""
    lo, hi = 0.0, 1.0
    last = 0
    for _ in range(LOCATE_ITER):
        if hi - lo <= 1e-10:
            break
        if glo > 0.0 and ghi < 0.0:
            mid = hi - ghi * (hi - lo) / (ghi - glo)  # false position
            mid = min(max(mid, lo + 1e-12), hi - 1e-12)
        else:
            mid = 0.5 * (lo + hi)
        gm, tm = G(mid, trig)
        if (tm & ~trig).any():  # another event comes first: bisect towards it
            hi, ghi, trig, last = mid, -1.0, tm, 0
            continue
        if tm.any():
            hi, ghi = mid, min(gm, -1e-300)
            if last == -1:
                glo *= 0.5  # Illinois: the end kept twice in a row counts half
            last = -1
        else:
            lo, glo = mid, max(gm, 1e-300)
            if last == 1:
                ghi *= 0.5
            last = 1
    return hi


def rk4_step(accel, t, q, v, H, k1):
    """One classical RK4 step of q' = v, v' = a over H in fixed friction modes.

    ``accel(t, q, v)`` returns (a, dry friction torque, tau_d); ``k1`` is its value at the start.
    Returns q, v at t + H and the integrals over the step of the dry friction and of tau_d.
    """
    a1, f1, d1 = k1
    q2, v2 = q + 0.5 * H * v, v + 0.5 * H * a1
    a2, f2, d2 = accel(t + 0.5 * H, q2, v2)
    q3, v3 = q + 0.5 * H * v2, v + 0.5 * H * a2
    a3, f3, d3 = accel(t + 0.5 * H, q3, v3)
    q4, v4 = q + H * v3, v + H * a3
    a4, f4, d4 = accel(t + H, q4, v4)
    w = H / 6.0
    q_new = q + w * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_new = v + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, v_new, w * (f1 + 2.0 * f2 + 2.0 * f3 + f4), w * (d1 + 2.0 * d2 + 2.0 * d3 + d4)


class EventPlant:
    """State (t, q, v) and friction modes of one arm; ``advance(tau, steps)`` like ``Plant``."""

    def __init__(self, robot: Robot, friction: JointFriction, disturbance: Disturbance, h: float):
        self.robot, self.friction, self.disturbance, self.h = robot, friction, disturbance, h
        self.model = robot.model
        self.data = self.model.createData()
        n = robot.n
        self.n = n
        self.decider = FrictionSolver(friction, DECIDE_STEP)
        self.dry = friction.static > 0.0  # joints with dry friction (the others have no events)
        self.profile = False
        self.timings = {"dynamics": 0.0, "friction": 0.0}
        self.events = 0
        self.fallbacks = 0
        self.reset(np.zeros(n), np.zeros(n), 0.0)

    def reset(self, q: np.ndarray, v: np.ndarray, t: float) -> None:
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)
        self.t = float(t)
        self.stuck = self.v == 0.0
        self.sigma = np.sign(self.v)
        self._decided = False  # modes of a state at rest are decided at the first advance

    # -- dynamics in fixed modes ------------------------------------------------------------
    def _accel(self, t, q, v, tau, stuck, sigma):
        """Acceleration, dry-friction torque (lambda on stuck joints) and tau_d."""
        if type(tau) is not np.ndarray:  # an actuator's felt torque over the piece
            tau = tau.at(t)
        fr = self.friction
        tau_d = self.disturbance.torque(t, q, v)
        any_stuck = stuck.any()
        f_dry = fr.sliding_level(v) * sigma
        if any_stuck:
            f_dry = np.where(stuck, 0.0, f_dry)
        u = tau - tau_d - fr.viscous * v - f_dry
        if not any_stuck:
            return pin.aba(self.model, self.data, q, v, u), f_dry, tau_d
        M = mass_matrix(self.model, self.data, q)
        rhs = u - pin.nonLinearEffects(self.model, self.data, q, v)
        a = np.zeros(self.n)
        free = ~stuck
        if free.any():
            a[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free])
        lam = rhs - M @ a
        return a, np.where(stuck, lam, f_dry), tau_d

    def _rk4(self, t, q, v, tau, stuck, sigma, H, k1):
        q_new, v_new, f_int, d_int = rk4_step(
            lambda tt, qq, vv: self._accel(tt, qq, vv, tau, stuck, sigma), t, q, v, H, k1
        )
        v_new[stuck] = 0.0
        return q_new, v_new, f_int, d_int

    def _event_values(self, v, stuck, sigma, k_end) -> np.ndarray:
        """Per joint, a function that turns negative at its event: v sigma on a sliding joint,
        F_s - |lambda| on a stuck one."""
        if k_end is None or not stuck.any():
            return v * sigma
        return np.where(stuck, self.friction.static - np.abs(k_end[1]), v * sigma)

    def _locate(self, t, q, v, tau, stuck, sigma, H, k1, end, trig) -> float:
        """Fraction of the step at (just after) the first event: Illinois false position on
        the triggered joints' event functions, each normalized by its change over the step;
        the bracket moves to an earlier event of another joint should one show up."""
        g0 = self._event_values(v, stuck, sigma, k1)
        g1 = self._event_values(end[1], stuck, sigma, end[2])
        scale = np.where(trig, np.abs(g0) + np.abs(g1), 1.0)
        scale[scale == 0.0] = 1.0

        def G(theta, trig):
            qm, vm, _, _ = self._rk4(t, q, v, tau, stuck, sigma, theta * H, k1)
            km = self._accel(t + theta * H, qm, vm, tau, stuck, sigma)
            g = self._event_values(vm, stuck, sigma, km) / scale
            return float(np.min(np.where(trig, g, np.inf))), self._triggered(
                qm, vm, stuck, sigma, km
            )

        glo = float(np.min(np.where(trig, g0 / scale, np.inf)))
        ghi = float(np.min(np.where(trig, g1 / scale, np.inf)))
        return illinois(G, glo, ghi, trig)

    def _triggered(self, q, v, stuck, sigma, k_end) -> np.ndarray:
        """Joints whose mode is no longer consistent at a step's end state."""
        # a joint without dry friction passes through v = 0 smoothly: no event for it
        slid_through = (~stuck) & self.dry & (v * sigma < 0.0)
        if not stuck.any():
            return slid_through
        lam = k_end[1]
        fs = self.friction.static
        return slid_through | (stuck & (np.abs(lam) > fs * (1.0 + 1e-12) + 1e-300))

    # -- mode changes ------------------------------------------------------------------------
    def _decide(self, t, q, v, tau, stuck, sigma, forced):
        """New (stuck, sigma) at an event state; joints in ``forced`` must change mode."""
        tau_d = self.disturbance.torque(t, q, v)
        felt = tau if type(tau) is np.ndarray else tau.at(t)
        a_free = pin.aba(self.model, self.data, q, v, felt - tau_d)
        M = pin.crba(self.model, self.data, q)
        at_rest = v == 0.0
        decided, _, _ = self.decider.solve(
            v.tolist(), (v + DECIDE_STEP * a_free).tolist(), M.tolist(), at_rest.tolist()
        )
        v_next = np.array(decided)
        new_stuck = at_rest & (v_next == 0.0)
        new_sigma = np.where(at_rest, np.sign(v_next), np.sign(v))
        # A stuck joint flagged for breakaway that the decision keeps stuck (a tie at F_s to
        # round-off): let it slip the way its holding torque says it is pushed.
        keep = forced & stuck & new_stuck
        if keep.any():
            lam = self._accel(t, q, v, tau, stuck, sigma)[1]
            new_stuck = new_stuck & ~keep
            new_sigma = np.where(keep, -np.sign(lam), new_sigma)
        return new_stuck, new_sigma

    # -- one control period --------------------------------------------------------------------
    def advance(self, tau, steps: int, h: float | None = None) -> PeriodTorques:
        """Hold ``tau`` (N m, or an actuator.Torque) over ``steps`` RK4 steps of h (the plant
        step unless given); return the mean torques over those steps."""
        clock = time.perf_counter
        c0 = clock() if self.profile else 0.0
        fric = 0.0
        h = self.h if h is None else h
        T = steps * h
        t0 = self.t
        t_end = t0 + T
        q, v, stuck, sigma = self.q, self.v, self.stuck, self.sigma
        q_start = q.copy()
        dry = np.zeros(self.n)
        dist = np.zeros(self.n)
        if not self._decided:
            stuck, sigma = self._decide(t0, q, v, tau, stuck, sigma, np.zeros(self.n, dtype=bool))
            self._decided = True
        k1 = self._accel(t0, q, v, tau, stuck, sigma)
        trig = self._triggered(q, v, stuck, sigma, k1)
        if trig.any():  # the new torque breaks a stuck joint away at once
            stuck, sigma = self._decide(t0, q, v, tau, stuck, sigma, trig)
            k1 = self._accel(t0, q, v, tau, stuck, sigma)
        t = t0
        events = 0
        k = 0
        while k < steps:
            target = t0 + (k + 1) * h
            H = target - t
            q1, v1, f_int, d_int = self._rk4(t, q, v, tau, stuck, sigma, H, k1)
            last = k == steps - 1
            # the end state's dynamics: needed for a stuck joint's holding torque, and as the
            # next step's first stage inside the period (the next period has a new torque)
            k_end = (
                self._accel(target, q1, v1, tau, stuck, sigma)
                if (stuck.any() or not last)
                else None
            )
            trig = self._triggered(q1, v1, stuck, sigma, k_end)
            if not trig.any():
                q, v, t, k1 = q1, v1, target, k_end
                dry += f_int
                dist += d_int
                k += 1
                continue
            ce = clock() if self.profile else 0.0
            if k_end is None:
                k_end = self._accel(target, q1, v1, tau, stuck, sigma)
            # locate the first event in (t, target] on the step length
            hi = self._locate(t, q, v, tau, stuck, sigma, H, k1, (q1, v1, k_end), trig)
            He = hi * H
            q, v, f_int, d_int = self._rk4(t, q, v, tau, stuck, sigma, He, k1)
            t = t + He
            dry += f_int
            dist += d_int
            ke = self._accel(t, q, v, tau, stuck, sigma)
            trig = self._triggered(q, v, stuck, sigma, ke)
            v = np.where(trig & ~stuck, 0.0, v)  # a sliding joint reaching rest: exactly at rest
            stuck, sigma = self._decide(t, q, v, tau, stuck, sigma, trig)
            k1 = self._accel(t, q, v, tau, stuck, sigma)
            events += 1
            self.events += 1
            if self.profile:
                fric += clock() - ce
            if events > MAX_EVENTS:
                if t_end - t > 1e-9 * T:  # hand the rest of the period to the Moreau scheme
                    q, v, stuck, d_rest, f_rest = self._fallback(t, t_end, q, v, tau)
                    dry += f_rest
                    dist += d_rest
                    sigma = np.sign(v)
                    self._decided = False
                break  # (an event storm in the last 1e-9 of the period: the state stands)
        self.q, self.v, self.t, self.stuck, self.sigma = q, v, t_end, stuck, sigma
        if self.profile:
            # dynamics: the RK4 steps; friction: locating the events and deciding the modes
            self.timings["friction"] += fric
            self.timings["dynamics"] += clock() - c0 - fric
        visc = self.friction.viscous * (q - q_start) / T
        return PeriodTorques(dry=dry / T, viscous=visc, tau_d=dist / T)

    def _fallback(self, t, t_end, q, v, tau):
        """The rest of a period with the first-order Moreau scheme (robust to chattering)."""
        self.fallbacks += 1
        steps = FALLBACK_STEPS
        sub = Plant(self.robot, self.friction, self.disturbance, (t_end - t) / steps)
        sub.reset(q, v, t)
        torques = sub.advance(tau, steps)
        T = t_end - t
        return sub.q, sub.v, sub.stuck, torques.tau_d * T, torques.dry * T
