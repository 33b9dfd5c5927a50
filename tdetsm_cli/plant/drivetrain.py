"""The drive train: a motor behind a gear and a compliant, backlashed transmission, per joint.

    M(q) qdd + C(q, qd) qd + G(q) + tau_d = tau_s                   the link side (Pinocchio)
    J th_dd + B th_d + F(th_d) = tau - tau_s                        the motor side
    tau_s = K dz(th - q) + D (th_d - qd)   in contact;   tau_s = 0 inside the gap
    dz(x) = x - (b/2) sgn(x)

th is the motor's angle divided by the gear ratio N (the motor seen at the link), J = N^2 J_m
its inertia there, K the transmission's stiffness at the link, D its damping (the flexspline's
structural loss, a Kelvin-Voigt element) and b its backlash (the whole gap).  The actuator's
torque tau (what the controller commands, at the link, as everywhere in tdetsm) acts on the
motor.  The joint's friction moves to the motor side: in a geared
joint most of the loss is in the motor's bearings and the gear's input (a harmonic drive's
wave generator), so ``[friction]``'s values, at the link, act on th_d instead of q_d.

A motor with dry friction sticks and slips as a rigid joint does (friction.py), but it is
alone in its equation (its inertia J is a scalar, the transmission a force), so its mode
decision is the scalar one: at rest it stays stuck while |tau - tau_s| <= F_s, and otherwise
slides the way that torque pushes.  The gap is a mode too: in the gap (c = 0) the link feels
exactly no drive torque; in contact on either side (c = +-1) the spring is linear, and the
contact lasts while the teeth press: it opens when K (c x - b/2) + D c x_dot would turn
negative (teeth push, never pull), not only when the twist is back inside the gap.  Between
events the dynamics are smooth and RK4 integrates them (eventplant.rk4_step's scheme); the
events (a motor stopping or breaking away, the gap closing or opening) are located in the
step by Illinois false position, as eventplant.py locates stick/slip.

Encoders sit on the motor (y = Q(th)) unless ``sensor.at = "link"``.  This is the Python
reference of the compiled plant's drive train (core/plant.cpp, Arm::advance_drive).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .. import _core
from ..model.disturbance import Disturbance
from ..model.drive import Drive
from ..model.friction import JointFriction
from ..model.robots import Robot
from .eventplant import illinois
from .plant import PeriodTorques

MAX_EVENTS: int = _core.MAX_EVENTS  # per advance (core.hpp); past it, modes change at step
# ends only (a fallback)


@dataclass
class _Modes:
    stuck: np.ndarray  # bool (n,): the motor at rest, held by its friction
    sigma: np.ndarray  # (n,): the sliding motor's direction
    contact: np.ndarray  # (n,): -1, 0 (in the gap) or +1


class DrivePlant:
    """State (t, q, v, theta, omega) of an arm with a drive train, advanced a period at a time.

    The interface of eventplant.EventPlant: ``reset``, ``advance(tau, steps, h)``, ``q``,
    ``v``, ``t``, ``timings``; and the motor side, ``theta`` and ``omega`` (at the link)."""

    def __init__(
        self,
        robot: Robot,
        friction: JointFriction,
        disturbance: Disturbance,
        drive: Drive,
        h: float,
    ):
        self.robot, self.friction, self.disturbance, self.drive = (
            robot,
            friction,
            disturbance,
            drive,
        )
        self.model = robot.model
        self.data = self.model.createData()
        self.n = robot.n
        self.h = float(h)
        self.J = drive.inertia
        self.dry = friction.static > 0.0
        self.gap = drive.backlash > 0.0
        self.profile = False
        self.timings = {"dynamics": 0.0, "friction": 0.0}
        self.events = 0
        self.fallbacks = 0
        self.reset(np.zeros(self.n), np.zeros(self.n), 0.0)

    def reset(self, q, v, t, theta=None, omega=None) -> None:
        """The link at (q, v), the motor at (theta, omega): by default with the transmission
        relaxed (theta = q) and moving with the link."""
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)
        self.theta = self.q.copy() if theta is None else np.array(theta, dtype=float)
        self.omega = self.v.copy() if omega is None else np.array(omega, dtype=float)
        self.t = float(t)
        self._modes = _Modes(
            stuck=self.omega == 0.0,
            sigma=np.sign(self.omega),
            contact=self._contact(self.theta - self.q, self.omega - self.v),
        )
        self._decided = False

    # -- dynamics in fixed modes ------------------------------------------------------------
    def _engaged(self, x: np.ndarray, rate: np.ndarray, side: np.ndarray) -> np.ndarray:
        """The contact force the teeth on side ``side`` (+-1) would carry at a twist x and
        twist rate, positive when it presses: K (side x - b/2) + D side x_dot."""
        D = 0.0 if self.drive.damping is None else self.drive.damping
        return self.drive.stiffness * (side * x - 0.5 * self.drive.backlash) + D * side * rate

    def _contact(self, x: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """The gap's mode at a twist x and rate: in contact on the side of x where the twist
        reaches past b/2 and the contact presses (teeth push, never pull); in the gap else."""
        side = np.sign(x)
        press = (np.abs(x) >= 0.5 * self.drive.backlash) & (self._engaged(x, rate, side) > 0.0)
        return np.where(self.gap & press, side, 0.0)

    def _accel(self, t, s, tau, m: _Modes):
        """(qdd, th_dd), the motor's dry friction torque (its holding torque where stuck),
        tau_d and tau_s at a state s = (q, v, theta, omega)."""
        q, v, th, w = s
        if type(tau) is not np.ndarray:  # an actuator's felt torque over the piece
            tau = tau.at(t)
        fr = self.friction
        tau_s = self.drive.torque(th - q, w - v, m.contact)
        tau_d = self.disturbance.torque(t, q, v)
        qdd = pin.aba(self.model, self.data, q, v, tau_s - tau_d)
        u = tau - tau_s - fr.viscous * w
        f = np.where(m.stuck, u, fr.sliding_level(w) * m.sigma)
        thdd = np.where(m.stuck, 0.0, (u - f) / self.J)
        return (qdd, thdd), f, tau_d, tau_s

    def _rk4(self, t, s, tau, m, H, k1):
        """One classical RK4 step in fixed modes; the stuck motors kept at rest.  Returns the
        state at t + H and the integrals over the step of the motor's dry friction and tau_d."""

        def f(tt, x):
            return self._accel(tt, x, tau, m)

        def moved(stage, k, c):  # s + c (the stage's velocities, the stage's accelerations)
            (qdd, thdd), vs, ws = k[0], stage[1], stage[3]
            return (q + c * vs, v + c * qdd, th + c * ws, w + c * thdd)

        q, v, th, w = s
        k2 = f(t + 0.5 * H, s2 := moved(s, k1, 0.5 * H))
        k3 = f(t + 0.5 * H, s3 := moved(s2, k2, 0.5 * H))
        k4 = f(t + H, s4 := moved(s3, k3, H))
        c = H / 6.0
        out = (
            q + c * (v + 2.0 * s2[1] + 2.0 * s3[1] + s4[1]),
            v + c * (k1[0][0] + 2.0 * k2[0][0] + 2.0 * k3[0][0] + k4[0][0]),
            th + c * (w + 2.0 * s2[3] + 2.0 * s3[3] + s4[3]),
            np.where(m.stuck, 0.0, w + c * (k1[0][1] + 2.0 * k2[0][1] + 2.0 * k3[0][1] + k4[0][1])),
        )
        f_int = c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        d_int = c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        return out, f_int, d_int

    # -- events ----------------------------------------------------------------------------
    def _event_values(self, s, m: _Modes, k) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, functions that turn negative at an event: (motor, gap).  Motor: omega
        sigma on a sliding motor with dry friction, F_s - |lambda| on a stuck one; gap: the
        distance into the mode's side of b/2."""
        q, _, th, w = s
        motor = np.where(m.stuck, self.friction.static - np.abs(k[1]), w * m.sigma)
        motor = np.where(self.dry | m.stuck, motor, 1.0)  # no dry friction: no motor events
        # the gap: in contact, the contact force (it opens when the teeth would pull); in the
        # gap, the distance to its edge, then the force the teeth would press with past it
        x, half, rate = th - q, 0.5 * self.drive.backlash, w - s[1]
        side = np.where(m.contact == 0.0, np.sign(x), m.contact)
        force = self._engaged(x, rate, side)
        inside = np.where(np.abs(x) <= half, half - np.abs(x), -force)
        gap = np.where(self.gap, np.where(m.contact == 0.0, inside, force), 1.0)
        return motor, gap

    def _triggered(self, s, m: _Modes, k) -> np.ndarray:
        """(2n,) bool: the events whose mode is no longer consistent at a state."""
        motor, gap = self._event_values(s, m, k)
        breaks = m.stuck & (np.abs(k[1]) > self.friction.static * (1.0 + 1e-12) + 1e-300)
        return np.concatenate([np.where(m.stuck, breaks, motor < 0.0), gap < 0.0])

    def _locate(self, t, s, tau, m, H, k1, end, trig) -> float:
        """Fraction of the step at (just after) the first event: Illinois false position on
        the triggered event functions, each normalized by its change over the step."""
        g0 = np.concatenate(self._event_values(s, m, k1))
        g1 = np.concatenate(self._event_values(end[0], m, end[1]))
        scale = np.where(trig, np.abs(g0) + np.abs(g1), 1.0)
        scale[scale == 0.0] = 1.0

        def G(theta, trig):
            sm, _, _ = self._rk4(t, s, tau, m, theta * H, k1)
            km = self._accel(t + theta * H, sm, tau, m)
            g = np.concatenate(self._event_values(sm, m, km)) / scale
            return float(np.min(np.where(trig, g, np.inf))), self._triggered(sm, m, km)

        glo = float(np.min(np.where(trig, g0 / scale, np.inf)))
        ghi = float(np.min(np.where(trig, g1 / scale, np.inf)))
        return illinois(G, glo, ghi, trig)

    def _decide(self, t, s, tau, m: _Modes, trig) -> tuple[tuple, _Modes]:
        """New modes for the triggered motors and gaps (trig: (2n,) bool) at an event state.
        A sliding motor reaching rest is put exactly at rest; a motor at rest sticks while
        |tau - tau_s| <= F_s and slides the way that torque pushes otherwise."""
        q, v, th, w = s
        n = self.n
        motor_trig, gap_trig = trig[:n], trig[n:]
        w = np.where(motor_trig & ~m.stuck, 0.0, w)  # a sliding motor reaching rest
        contact = np.where(gap_trig, self._contact(th - q, w - v), m.contact)
        felt = tau if type(tau) is np.ndarray else tau.at(t)
        push = felt - self.drive.torque(th - q, w - v, contact)  # at rest: no viscous torque
        at_rest = w == 0.0
        hold = at_rest & self.dry & (np.abs(push) <= self.friction.static)
        stuck = np.where(motor_trig, hold, m.stuck) & at_rest
        sigma = np.where(at_rest, np.where(stuck, 0.0, np.sign(push)), np.sign(w))
        return (q, v, th, w), _Modes(stuck=stuck, sigma=sigma, contact=contact)

    # -- one control period --------------------------------------------------------------------
    def advance(self, tau, steps: int, h: float | None = None) -> PeriodTorques:
        """Hold ``tau`` (N m, or an actuator.Torque) over ``steps`` RK4 steps of h (the plant
        step unless given); the mean torques over them (dry: the motors' dry friction)."""
        clock = time.perf_counter
        c0 = clock() if self.profile else 0.0
        fric = 0.0
        h = self.h if h is None else h
        T = steps * h
        t0 = self.t
        s = (self.q, self.v, self.theta, self.omega)
        th_start = self.theta.copy()
        m = self._modes
        dry = np.zeros(self.n)
        dist = np.zeros(self.n)
        if not self._decided:  # the motors at rest and every gap, at the first period
            start = np.concatenate([self.omega == 0.0, np.ones(self.n, dtype=bool)])
            s, m = self._decide(t0, s, tau, m, start)
            self._decided = True
        k1 = self._accel(t0, s, tau, m)
        trig = self._triggered(s, m, k1)
        if trig.any():  # the new torque breaks a stuck motor away at once
            s, m = self._decide(t0, s, tau, m, trig)
            k1 = self._accel(t0, s, tau, m)
        t, events, k = t0, 0, 0
        while k < steps:
            target = t0 + (k + 1) * h
            H = target - t
            s1, f_int, d_int = self._rk4(t, s, tau, m, H, k1)
            k_end = self._accel(target, s1, tau, m)
            trig = self._triggered(s1, m, k_end)
            if not trig.any() or events >= MAX_EVENTS:
                if trig.any():  # an event storm: the modes change at the step's end
                    self.fallbacks += 1
                    s1, m = self._decide(target, s1, tau, m, trig)
                    k_end = self._accel(target, s1, tau, m)
                s, t, k1 = s1, target, k_end
                dry += f_int
                dist += d_int
                k += 1
                continue
            ce = clock() if self.profile else 0.0
            hi = self._locate(t, s, tau, m, H, k1, (s1, k_end), trig)
            He = hi * H
            s, f_int, d_int = self._rk4(t, s, tau, m, He, k1)
            t = t + He
            dry += f_int
            dist += d_int
            ke = self._accel(t, s, tau, m)
            now = self._triggered(s, m, ke)  # the event located (the bracket's end has it)
            s, m = self._decide(t, s, tau, m, now if now.any() else trig)
            k1 = self._accel(t, s, tau, m)
            events += 1
            self.events += 1
            if self.profile:
                fric += clock() - ce
        self.q, self.v, self.theta, self.omega = s
        self.t, self._modes = t0 + T, m
        if self.profile:
            self.timings["friction"] += fric
            self.timings["dynamics"] += clock() - c0 - fric
        visc = self.friction.viscous * (self.theta - th_start) / T
        return PeriodTorques(dry=dry / T, viscous=visc, tau_d=dist / T)

    def spring_torque(self) -> np.ndarray:
        """tau_s, the drive torque the link feels now, N m."""
        return self.drive.torque(self.theta - self.q, self.omega - self.v, self._modes.contact)
