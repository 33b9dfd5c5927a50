"""[drive]: the drive train of each joint as a spec (``Drive``), and the modes of its linear
part on an arm (``drive_eigenvalues``), from which the plant step is chosen.

The drive train's dynamics and their integration are drivetrain.py's (``DrivePlant``); this
module holds what reading a scenario needs of it, and imports no integrator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robots import Robot, mass_matrix


@dataclass(frozen=True)
class Drive:
    """Per-joint drive train, (n,) arrays, SI units.

    stiffness : K, N m/rad at the link.   backlash : b, rad, the whole gap (0: none).
    motor_inertia : J_m, kg m^2 at the motor.   gear_ratio : N (motor turns per link turn).
    damping : D, N m s/rad on the twist rate at the link (0: none).
    """

    stiffness: np.ndarray
    backlash: np.ndarray
    motor_inertia: np.ndarray
    gear_ratio: np.ndarray
    damping: np.ndarray | None = None

    @property
    def inertia(self) -> np.ndarray:
        """J = N^2 J_m, the motor's inertia seen at the link, kg m^2."""
        return self.gear_ratio**2 * self.motor_inertia

    def torque(self, x: np.ndarray, rate: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """tau_s = K dz(x) + D x_dot at a twist x and twist rate, in the contact modes
        ``contact`` (-1, 0, +1; ignored without a gap); exactly 0 inside the gap."""
        half = 0.5 * self.backlash
        spring = self.stiffness * (x - contact * half)  # in contact; = K x without a gap
        if self.damping is not None:
            spring = spring + self.damping * rate
        return np.where((half > 0.0) & (contact == 0.0), 0.0, spring)


def drive_eigenvalues(
    robot: Robot, drive: Drive, viscous: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """The eigenvalues of the drive train's linear part at each pose, 1/s: the link (M(q))
    and the motors (J) joined by the transmission (K, D), the motors' viscous friction B, in
    contact (the gap closed).  x = (q, theta):
        blockdiag(M, J) x_dd + [[D, -D], [-D, D + B]] x_d + [[K, -K], [-K, K]] x = 0.
    The coupled modes, not each joint's own: on a coupled arm the fastest is faster than any
    joint's sqrt(K (1/J + 1/M_ii)).  plantstep.choose_step resolves them."""
    n = robot.n
    data = robot.model.createData()
    K, J, B = np.diag(drive.stiffness), np.diag(drive.inertia), np.diag(viscous)
    D = np.zeros((n, n)) if drive.damping is None else np.diag(drive.damping)
    stiff = np.block([[K, -K], [-K, K]])
    damp = np.block([[D, -D], [-D, D + B]])
    out = []
    for q in poses:
        M = mass_matrix(robot.model, data, np.asarray(q, dtype=float))
        inv = np.linalg.inv(np.block([[M, np.zeros((n, n))], [np.zeros((n, n)), J]]))
        A = np.block([[np.zeros((2 * n, 2 * n)), np.eye(2 * n)], [-inv @ stiff, -inv @ damp]])
        out.append(np.linalg.eigvals(A))
    return np.concatenate(out)
