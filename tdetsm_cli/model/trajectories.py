"""Desired trajectories q_d(t) with exact (analytic) velocity and acceleration.

Each trajectory returns ``(q_d, qd_d, qdd_d)`` as (len(t), n) arrays for a vector of times
(s), in rad, rad/s, rad/s^2.  Before t = 0 (the start-up hold phase) every trajectory holds its
initial point at rest; after its last knot a quintic trajectory holds its last point.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from .robots import Robot


class Trajectory(Protocol):
    """What a run needs of a reference: samples, and the point it holds before t = 0."""

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    @property
    def start(self) -> np.ndarray: ...


@dataclass(frozen=True)
class DecayingSine:
    """Simulation One: theta_d = A (1 - exp(-w t)) sin(w t), w = 2 pi / period."""

    amplitude: np.ndarray  # A, rad, (n,)
    period: float  # p, s

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        w = 2.0 * np.pi / self.period
        tc = np.maximum(t, 0.0)[:, None]
        on = (t >= 0.0)[:, None]
        g = np.exp(-w * tc)
        s, c = np.sin(w * tc), np.cos(w * tc)
        # theta = A (1 - g) s with g' = -w g, s' = w c, c' = -w s
        q = (1.0 - g) * s
        qd = w * g * s + (1.0 - g) * w * c
        qdd = -w * w * g * s + 2.0 * w * w * g * c - (1.0 - g) * w * w * s
        A = self.amplitude[None, :]
        return A * q, np.where(on, A * qd, 0.0), np.where(on, A * qdd, 0.0)

    @property
    def start(self) -> np.ndarray:
        return np.zeros_like(self.amplitude)


@dataclass(frozen=True)
class QuinticSegments:
    """Rest-to-rest fifth-order segments through knots (Simulation Two, Table 1).

    times : (m,) knot times, s, increasing, times[0] = 0.
    positions : (m, n) knot positions, rad.  Velocity and acceleration are zero at each knot.
    """

    times: np.ndarray
    positions: np.ndarray

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        tk, pk = self.times, self.positions
        tc = np.clip(t, tk[0], tk[-1])
        i = np.clip(np.searchsorted(tk, tc, side="right") - 1, 0, len(tk) - 2)
        T = (tk[i + 1] - tk[i])[:, None]
        x = ((tc - tk[i])[:, None]) / T
        dq = pk[i + 1] - pk[i]
        # s(x) = 10 x^3 - 15 x^4 + 6 x^5: s(0) = 0, s(1) = 1, s', s'' = 0 at both ends
        s = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        ds = 30.0 * x * x * (1.0 - x) ** 2
        dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
        moving = ((t > tk[0]) & (t < tk[-1]))[:, None]
        q = pk[i] + dq * s
        return q, np.where(moving, dq * ds / T, 0.0), np.where(moving, dq * dds / (T * T), 0.0)

    @property
    def start(self) -> np.ndarray:
        return self.positions[0]


def _quintic_blend(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s(x) = 10 x^3 - 15 x^4 + 6 x^5 on [0, 1] (clamped outside) and its first two derivatives."""
    x = np.clip(x, 0.0, 1.0)
    s = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
    ds = 30.0 * x * x * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return s, ds, dds


@dataclass(frozen=True)
class PlanarCircle:
    """A two-link planar arm's tip drawing a circle once, from rest to rest (Fig. 9).

    The tip runs at angle phi(t) = phi0 + 2 pi s(t / period) on the circle of ``radius`` about
    ``centre`` (s the rest-to-rest quintic), so it starts and ends at rest.  Joint positions
    come from exact inverse kinematics of the arm with links l1, l2 (``elbow`` = +1 or -1
    picks the branch), velocities from the inverse Jacobian, and accelerations from
    J^-1 (xdd - Jdot qd): no numerical differentiation.
    """

    centre: np.ndarray  # (2,), m
    radius: float  # m
    period: float  # s, one revolution
    links: np.ndarray  # (l1, l2), m
    elbow: float = 1.0
    phi0: float = 0.0  # rad, the start point's angle on the circle

    def cartesian(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip position, velocity and acceleration, (len(t), 2) each, SI units."""
        s, ds, dds = _quintic_blend(np.asarray(t, dtype=float) / self.period)
        phi = self.phi0 + 2.0 * np.pi * s
        w = 2.0 * np.pi * ds / self.period
        alpha = 2.0 * np.pi * dds / self.period**2
        c, si = np.cos(phi), np.sin(phi)
        r = self.radius
        x = self.centre[None, :] + r * np.stack([c, si], axis=1)
        xd = r * w[:, None] * np.stack([-si, c], axis=1)
        xdd = r * alpha[:, None] * np.stack([-si, c], axis=1) - r * (w * w)[:, None] * np.stack(
            [c, si], axis=1
        )
        return x, xd, xdd

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, xd, xdd = self.cartesian(t)
        l1, l2 = self.links
        D = (x[:, 0] ** 2 + x[:, 1] ** 2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        q2 = self.elbow * np.arccos(np.clip(D, -1.0, 1.0))
        q1 = np.arctan2(x[:, 1], x[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        s1, c1 = np.sin(q1), np.cos(q1)
        s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
        # J = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]], det J = l1 l2 sin(q2)
        j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
        j21, j22 = l1 * c1 + l2 * c12, l2 * c12
        det = j11 * j22 - j12 * j21

        def solve(b):
            return np.stack(
                [(j22 * b[:, 0] - j12 * b[:, 1]) / det, (-j21 * b[:, 0] + j11 * b[:, 1]) / det],
                axis=1,
            )

        qd = solve(xd)
        w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
        jdot_qd = np.stack(
            [-l1 * c1 * w1 * w1 - l2 * c12 * w12 * w12, -l1 * s1 * w1 * w1 - l2 * s12 * w12 * w12],
            axis=1,
        )
        qdd = solve(xdd - jdot_qd)
        return np.stack([q1, q2], axis=1), qd, qdd

    @property
    def start(self) -> np.ndarray:
        return self.sample(np.zeros(1))[0][0]


@dataclass(frozen=True)
class LuChaotic:
    """Joint references driven by the Lu chaotic system (Experiment One, chaotic trajectory).

        x1' = a (x2 - x1),   x2' = -x1 x3 + c x2,   x3' = x1 x2 - b x3        (Lu and Chen 2002)

    Joint j follows state ``states[j]``: q_j(t) = q0_j + w(t) gain_j (x(tau) - x(0)), with
    tau = time_scale * t (native time units per second) and w a quintic ramp from 0 to 1 over
    ``blend`` seconds so that the reference starts from rest at q0.  The ODE is integrated once
    (DOP853, rtol = atol = 1e-12, dense output); velocity and acceleration come from the
    right-hand side f(x) and its derivative (df/dx) f(x), not from differencing.
    """

    a: float
    b: float
    c: float
    x0: np.ndarray  # (3,)
    states: tuple  # state index (0-based) per joint
    gain: np.ndarray  # (n,), rad per state unit
    q0: np.ndarray  # (n,), rad
    time_scale: float  # native time units per second
    blend: float  # s
    t_end: float  # s, last time that will be sampled

    def __post_init__(self):
        from scipy.integrate import solve_ivp

        sol = solve_ivp(
            self._f,
            (0.0, self.time_scale * self.t_end),
            self.x0,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
            dense_output=True,
        )
        object.__setattr__(self, "_sol", sol.sol)

    _sol: Any = field(init=False, repr=False, compare=False)  # the dense solution of (28)

    def _f(self, tau, x):
        x1, x2, x3 = x
        return np.array([self.a * (x2 - x1), -x1 * x3 + self.c * x2, x1 * x2 - self.b * x3])

    def states_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, dx/dtau, d2x/dtau2 at times t (s), each (len(t), 3)."""
        tau = self.time_scale * np.clip(np.asarray(t, dtype=float), 0.0, self.t_end)
        x = self._sol(tau).T
        x1, x2, x3 = x[:, 0], x[:, 1], x[:, 2]
        f = np.stack([self.a * (x2 - x1), -x1 * x3 + self.c * x2, x1 * x2 - self.b * x3], axis=1)
        f1, f2, f3 = f[:, 0], f[:, 1], f[:, 2]
        # (df/dx) f with df/dx = [[-a, a, 0], [-x3, c, -x1], [x2, x1, -b]]
        g = np.stack(
            [
                -self.a * f1 + self.a * f2,
                -x3 * f1 + self.c * f2 - x1 * f3,
                x2 * f1 + x1 * f2 - self.b * f3,
            ],
            axis=1,
        )
        return x, f, g

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        x, f, g = self.states_at(t)
        idx = list(self.states)
        ts = self.time_scale
        z = (x[:, idx] - self.x0[idx][None, :]) * self.gain
        zd = f[:, idx] * self.gain * ts
        zdd = g[:, idx] * self.gain * ts * ts
        on = (t >= 0.0)[:, None]
        zd, zdd = np.where(on, zd, 0.0), np.where(on, zdd, 0.0)
        if self.blend > 0.0:
            w, wd, wdd = _quintic_blend(t / self.blend)
            wd, wdd = wd / self.blend, wdd / self.blend**2
        else:
            w, wd, wdd = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
        w, wd, wdd = w[:, None], wd[:, None], wdd[:, None]
        q = self.q0[None, :] + w * z
        qd = wd * z + w * zd
        qdd = wdd * z + 2.0 * wd * zd + w * zdd
        return q, qd, qdd

    @property
    def start(self) -> np.ndarray:
        return np.array(self.q0, dtype=float)


def plan_moves(
    robot: Robot,
    period: float,
    *,
    moves: int,
    rest: float,
    margin: float,
    speed: float,
    accel: float,
    seed: int,
    shortest: float,
) -> QuinticSegments:
    """Rest-to-rest quintic moves of every joint between seeded random points inside its
    limits (``kind = "moves"``), each move as slow as its most limited joint needs:

        T = max_i max( 1.875 |dq_i| / (speed v_i),  sqrt(5.774 |dq_i| M_ii / (accel tau_i)) )

    1.875 and 10/sqrt(3) = 5.774 are the peak speed and acceleration of the quintic per unit
    move and time; v_i, tau_i are the URDF's velocity and effort limits and M_ii the larger
    diagonal inertia of the move's two ends (the trajectory is planned with the model; the
    controller never sees it).  Points keep ``margin`` of each joint's range clear of its
    limits (a range is taken no wider than [-pi, pi]); the first point is the middle.  Every
    move and rest (``rest`` s at each point, none if 0) lasts a whole number of control
    periods, a move at least ``shortest`` s."""
    from .robots import mass_matrix

    lo = np.maximum(robot.lower, -math.pi)
    hi = np.minimum(robot.upper, math.pi)
    width = hi - lo
    lo, hi = lo + margin * width, hi - margin * width
    rng = np.random.default_rng(seed)
    points = [0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(moves)]
    v_lim = np.where(robot.velocity_limit > 0, robot.velocity_limit, np.inf)
    tau_lim = np.where(robot.effort_limit > 0, robot.effort_limit, np.inf)
    data = robot.model.createData()

    def inertia(q):
        return np.diag(mass_matrix(robot.model, data, q)).copy()

    def up(x):  # a whole number of control periods
        return math.ceil(x / period - 1e-9) * period

    times, knots = [0.0], [points[0]]
    if rest > 0:
        times.append(up(rest))
        knots.append(points[0])
    for a, b in itertools.pairwise(points):
        dq = np.abs(b - a)
        m = np.maximum(inertia(a), inertia(b))
        T = max(
            shortest,
            float(np.max(1.875 * dq / (speed * v_lim))),
            float(np.max(np.sqrt(10.0 / math.sqrt(3.0) * dq * m / (accel * tau_lim)))),
        )
        times.append(times[-1] + up(T))
        knots.append(b)
        if rest > 0:
            times.append(times[-1] + up(rest))
            knots.append(b)
    return QuinticSegments(times=np.array(times), positions=np.array(knots))
