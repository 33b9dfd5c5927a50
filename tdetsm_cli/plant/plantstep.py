"""The RK4 plant step: chosen from the plant's fastest modes along the reference (the viscous
friction's decay; with a drive train, its coupled oscillations), or a given step checked
against RK4's stability limit.  Reading a scenario asks it for the step; it integrates
nothing (eventplant.py and drivetrain.py do).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..model.drive import drive_eigenvalues
from ..model.robots import Robot, mass_matrix

RK4_LIMIT = 2.785  # RK4 is stable on x' = -r x for h r <= 2.785 (its interval on the real axis)
AUTO_RATE = 1.0  # plant.step = "auto": h r <= 1, the fastest viscous mode resolved (RK4 keeps
# 0.375 of it per step against the exact exp(-1) = 0.368)
MAX_SUBSTEPS = 1000  # per control period, for "auto"
AUTO_OSCILLATION = 0.2  # plant.step = "auto" with a drive train: h |lambda| <= 0.2 for its
# fastest mode (RK4 then loses 4e-7 of an undamped mode's amplitude and 3e-6 rad of phase)


def viscous_rate(robot: Robot, viscous: np.ndarray, qs: np.ndarray) -> tuple[float, int]:
    """The fastest decay of the viscous friction over the poses qs: the largest r with
    B x = r M(q) x, 1/s, and the joint its mode moves most (-1 without viscous friction).

    RK4 treats B v explicitly: a step h with h r above RK4_LIMIT makes that mode grow by a
    factor each step instead of decaying; a light wrist with its URDF's damping (xArm7's
    joint 7: B = 2 N m s/rad, M = 1.4e-4 kg m^2) needs h < 0.2 ms.  The Stribeck drop of the
    dry friction is left out: its negative slope acts only while a joint passes through
    |v| ~ v_s, with a bounded impulse (F_s - F_c) h per step, and cannot make a run grow."""
    if not np.any(viscous > 0):
        return 0.0, -1
    data = robot.model.createData()
    B = np.diag(viscous)
    rate, joint = 0.0, -1
    for q in qs:
        w, x = scipy.linalg.eigh(B, mass_matrix(robot.model, data, q))
        if w[-1] > rate:
            rate, joint = float(w[-1]), int(np.argmax(np.abs(x[:, -1])))
    return rate, joint


class StepError(ValueError):
    """A plant step this integrator cannot take; the message says why (scenarios.py names the
    file and the key plant.step)."""


def choose_step(
    step: float | str,
    period: float,
    robot: Robot,
    viscous: np.ndarray,
    poses: np.ndarray,
    drive=None,
) -> float:
    """The RK4 plant step: ``step = "auto"`` gives period / k for the least k with
    h r <= AUTO_RATE, r the fastest viscous decay over the poses (``viscous_rate``); with a
    drive train (drive.Drive), ``_drive_step``.  A step given in s past RK4's stability
    limit is refused (the run would blow up).  StepError when no step will do (auto past
    MAX_SUBSTEPS) or the given one is refused."""
    if drive is not None:
        return _drive_step(step, period, robot, viscous, poses, drive)
    rate, joint = viscous_rate(robot, viscous, poses)
    if step == "auto":
        k = max(1, math.ceil(period * rate / AUTO_RATE - 1e-9))
        if k > MAX_SUBSTEPS:
            raise StepError(
                f'"auto": the viscous friction of joint {robot.joint_names[joint]} '
                f"decays at {rate:.4g} 1/s, which needs more than {MAX_SUBSTEPS} RK4 steps "
                'per control period; use integrator = "moreau" (implicit friction)'
            )
        return period / k
    h = float(step)
    if h * rate > RK4_LIMIT:
        raise StepError(
            f"{h:g} s is past RK4's stability limit for the viscous friction of "
            f"joint {robot.joint_names[joint]} (it decays at {rate:.4g} 1/s: the step must be "
            f'below {RK4_LIMIT / rate:.3g} s); leave it out ("auto") or make it shorter'
        )
    return h


def rk4_growth(z: np.ndarray) -> np.ndarray:
    """|R(z)|, RK4's amplification of a mode x' = lambda x over a step, z = h lambda."""
    return np.abs(1.0 + z + z * z / 2.0 + z**3 / 6.0 + z**4 / 24.0)


def _drive_step(step, period, robot, viscous, poses, drive) -> float:
    """choose_step with a drive train: from the eigenvalues lambda of the coupled link, motor
    and transmission (drive.drive_eigenvalues), whose viscous friction acts on the
    motors.  "auto": the least k with h |lambda| <= AUTO_OSCILLATION for every mode (RK4 then
    loses 4e-7 of an undamped mode's amplitude and 3e-6 rad of its phase per step); a step
    given in s is refused where RK4 amplifies a mode, |R(h lambda)| > 1."""
    lam = drive_eigenvalues(robot, drive, viscous, poses)
    fastest = float(np.max(np.abs(lam)))
    if step == "auto":
        k = max(1, math.ceil(period * fastest / AUTO_OSCILLATION - 1e-9))
        if k > MAX_SUBSTEPS:
            raise StepError(
                f'"auto": the drive train\'s fastest mode, |lambda| = {fastest:.4g} 1/s, needs '
                f"more than {MAX_SUBSTEPS} RK4 steps per control period; lower drive.stiffness "
                "or drive.damping, or raise drive.motor_inertia"
            )
        return period / k
    h = float(step)
    growth = rk4_growth(h * lam)
    if np.any(growth > 1.0 + 1e-12):
        worst = lam[int(np.argmax(growth))]
        raise StepError(
            f"{h:g} s is past RK4's stability limit for the drive train: its mode "
            f"lambda = {worst.real:.4g}{worst.imag:+.4g}i 1/s grows {float(growth.max()):.4g}x "
            'a step; leave it out ("auto") or make it shorter'
        )
    return h
