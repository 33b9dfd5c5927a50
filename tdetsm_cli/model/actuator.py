"""The actuator: what stands between the controller's torque and the arm.

    tau_k = sat(tau_cmd_k)                      the torque limit; what the controller feeds back
    u(t)  = tau_{k-m-1}  on [t_k, t_k + f)      the delay d = m L + f, 0 <= f < L
            tau_{k-m}    on [t_k + f, t_{k+1})  (tau_j = 0 for j < 0: a cold start)
    tau_dot = w_a (u - tau)                     a first-order torque loop of bandwidth w_a

A computation and bus delay d makes the torque computed at t_k act from t_k + d; a delay that
is not a whole number of periods switches the torque inside a period.  A finite bandwidth w_a
(rad/s) makes the torque the arm feels follow u(t) with the time constant 1 / w_a; since u is
piecewise constant, the felt torque is exact in closed form,

    tau(t) = u + (tau(t_s) - u) exp(-w_a (t - t_s))     over a piece of constant u from t_s,

and the plant integrates its dynamics under that torque (no stiff state is added).  The
controller's tau_prev stays its own last output (after saturation): a real controller does
not know the torque its drive happens to be giving.  With d = 0 and w_a = inf (the defaults)
the actuator is the ideal zero-order hold of the paper.

``Actuator.schedule`` decides how a period splits into pieces of plant steps; the compiled
loop is handed that schedule (``compiled.loop``) and the Python loop follows it
(``simulation.PyLoop``), so both engines step the same pieces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Schedule:
    """How one control period is stepped: ``lag`` whole periods of delay, then the pieces.

    early : (steps, h) of the piece [t_k, t_k + f) that still feels tau_{k-lag-1}, or None
    when the delay is a whole number of periods.  late : (steps, h) of the rest, which feels
    tau_{k-lag}.  Without a delay: lag = 0, early = None, late = (substeps, plant step).
    """

    lag: int
    early: tuple[int, float] | None
    late: tuple[int, float]


@dataclass(frozen=True)
class Actuator:
    """The drive's torque path.  torque_limit (n,) N m (inf: none); delay s, in [0, 2 L];
    bandwidth w_a rad/s (inf: the torque follows its command at once)."""

    torque_limit: np.ndarray
    delay: float = 0.0
    bandwidth: float = math.inf

    @property
    def ideal(self) -> bool:
        """No delay and no torque dynamics: the paper's zero-order hold."""
        return self.delay == 0.0 and math.isinf(self.bandwidth)

    def schedule(self, period: float, plant_step: float) -> Schedule:
        """Split a period L into the pieces of the delay: d = lag L + f.  Each piece is stepped
        with the least number of equal plant steps no longer than the plant step h."""
        substeps = int(round(period / plant_step))
        ratio = self.delay / period
        lag = int(round(ratio))
        if abs(ratio - lag) <= 1e-9:  # a whole number of periods (2 L included)
            return Schedule(lag, None, (substeps, plant_step))
        lag = math.floor(ratio)
        f = self.delay - lag * period
        return Schedule(lag, _steps(f, plant_step), _steps(period - f, plant_step))

    def settle(self, tau: np.ndarray, u: np.ndarray, duration: float) -> np.ndarray:
        """The felt torque after ``duration`` s of a constant command u, from tau."""
        if math.isinf(self.bandwidth):
            return u
        return u + (tau - u) * math.exp(-self.bandwidth * duration)


def _steps(length: float, h: float) -> tuple[int, float]:
    steps = max(1, math.ceil(length / h - 1e-9))
    return steps, length / steps


@dataclass
class Torque:
    """The felt torque over one piece: u + (tau_0 - u) exp(-w (t - t_0)), or u where w = inf.

    The plants (eventplant.py, drivetrain.py, plant.py) take this where they take a held
    torque."""

    u: np.ndarray
    tau_0: np.ndarray
    t_0: float
    w: float

    def at(self, t: float) -> np.ndarray:
        return self.u + (self.tau_0 - self.u) * math.exp(-self.w * (t - self.t_0))
