"""Sensor layer: what the controller sees of the arm, the measured joint positions.

    y_k = Q(q(t_k - latency) + noise_k),   Q(x) = r * round(x / r)

noise is uniform on [-a, a] or Gaussian with standard deviation sigma (seeded); r is the
encoder's joint resolution, 2 pi / (counts per revolution x gear ratio) for an encoder at the
motor shaft.  Q rounds to the nearest count (a mid-tread quantizer, unbiased); r = 0 means an
ideal, unquantized sensor.  The latency is a whole number of control periods (the
sample reaches the controller that many periods late); before the run began the arm rested at
its start pose.  It is applied by the loops (simulation.PyLoop, core/plant.cpp's Loop), which
keep the positions the latency reaches back to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Encoder:
    """Per-joint position sensor.  Arrays are (n,), SI units."""

    resolution: np.ndarray  # r, rad; 0 = not quantized
    noise: str  # "none", "uniform" or "gaussian"
    noise_amplitude: np.ndarray  # a (uniform half-width) or sigma (gaussian), rad
    latency: int = 0  # control periods
    at: str = "motor"  # with a drive train (drivetrain.py): read the motor, or the link

    @property
    def noisy(self) -> bool:
        """Whether a seed changes the measurements: the seed draws only this noise."""
        return self.noise != "none"

    def draw_noise(self, rng: np.random.Generator, K: int, n: int) -> np.ndarray | None:
        """The additive noise of K samples of n joints, (K, n) rad, or None without noise.

        Drawn in one call: the generator fills the array in order, so row k is what K
        separate draws of n values would give at sample k.
        """
        if self.noise == "uniform":
            return rng.uniform(-1.0, 1.0, size=(K, n)) * self.noise_amplitude
        if self.noise == "gaussian":
            return rng.standard_normal(size=(K, n)) * self.noise_amplitude
        return None

    def measure(self, q: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """The measured positions for true positions q and this sample's noise (a row of
        ``draw_noise``)."""
        y = q if noise is None else q + noise
        r = self.resolution
        if np.any(r > 0.0):
            safe = np.where(r > 0.0, r, 1.0)
            y = np.where(r > 0.0, np.round(y / safe) * safe, y)
        return y


def encoder_resolution(counts_per_rev: float, gear_ratio: float) -> float:
    """Joint resolution, rad, of an encoder of ``counts_per_rev`` on the motor shaft."""
    return 2.0 * np.pi / (counts_per_rev * gear_ratio)
