"""Disturbance layer: the torques tau_d of eq. (1), M qdd + C qd + G + F + tau_d = tau.

tau_d sits on the load side of eq. (1), as in the paper: the joint feels tau - tau_d.
A scenario lists terms; their sum is tau_d(t, q, qdot), per joint, in N m:

    spring    tau_d = K (q - q_rest)          restoring: the spring pulls the joint back
    sine      tau_d = A sin(2 pi f t + phi)
    constant  tau_d = c

Simulation One's spring: the paper prints d = -K theta in eq. (38), with the same flipped
sign convention as its friction terms (see the reading notes); a physical spring restores,
so here tau_d = +K theta on the load side.  Simulation Two's tau_d = sin(4 pi t) is a sine
term with A = 1 N m, f = 2 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Spring:
    stiffness: np.ndarray  # K, N m/rad, (n,)
    rest: np.ndarray  # q_rest, rad, (n,)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.stiffness * (q - self.rest)


@dataclass(frozen=True)
class Sine:
    amplitude: np.ndarray  # A, N m, (n,)
    frequency: float  # f, Hz
    phase: float  # phi, rad

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * t + self.phase)


@dataclass(frozen=True)
class Constant:
    value: np.ndarray  # c, N m, (n,)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.value


@dataclass(frozen=True)
class Disturbance:
    """The sum of a scenario's disturbance terms."""

    terms: tuple = ()

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if not self.terms:
            return np.zeros_like(q)
        total = self.terms[0].torque(t, q, v)
        for term in self.terms[1:]:
            total = total + term.torque(t, q, v)
        return total
