"""Desired trajectories q_d(t) with exact (analytic) velocity and acceleration.

Each trajectory returns ``(q_d, qd_d, qdd_d)`` as (len(t), n) arrays for a vector of times
(s), in rad, rad/s, rad/s^2.  Before t = 0 (the start-up hold phase) every trajectory holds its
initial point at rest; after its last knot a quintic trajectory holds its last point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
