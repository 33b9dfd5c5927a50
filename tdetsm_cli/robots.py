"""Robots: a URDF loaded into Pinocchio, with the limits the plant needs.

The URDF alone fixes the geometry; gravity is Pinocchio's default direction (-z), with its
magnitude set by the scenario (the paper uses g = 9.8 m/s^2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import contextlib
import logging
import os
import sys
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
import yourdfpy

logging.getLogger("yourdfpy").setLevel(logging.ERROR)  # its warnings are ours to report, once

from .errors import RobotError
from .paths import resolve, shipped_names


@dataclass(frozen=True)
class Robot:
    """A fixed-base serial arm.

    Attributes
    ----------
    name : robot name (URDF file stem).
    urdf : path of the URDF file.
    model : the Pinocchio model (rigid-body dynamics only; friction is the plant's own layer).
    joint_names : names of the n actuated joints, in the order of q.
    effort_limit : (n,) torque limits from the URDF, N m.
    lower, upper : (n,) joint position limits from the URDF, rad.
    velocity_limit : (n,) velocity limits from the URDF, rad/s.
    """

    name: str
    urdf: Path
    model: pin.Model
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.nv


def with_payload(robot: Robot, mass: float, frame: str = "tool") -> Robot:
    """A copy of ``robot`` with a point mass of ``mass`` kg at ``frame`` (plant only).

    The mass is added to the inertia of the joint that carries the frame, at the frame's
    origin (no rotational inertia of its own).
    """
    model = robot.model.copy()
    if not model.existFrame(frame):
        raise RobotError(f"{robot.urdf}: no frame {frame!r} to attach a payload to")
    f = model.frames[model.getFrameId(frame)]
    point = pin.Inertia(float(mass), np.zeros(3), np.zeros((3, 3)))
    model.inertias[f.parentJoint] = model.inertias[f.parentJoint] + f.placement.act(point)
    return replace(robot, model=model)


def with_armature(robot: Robot, armature: np.ndarray) -> Robot:
    """A copy of ``robot`` with reflected rotor inertia (kg m^2 per joint) on the diagonal of M.

    Pinocchio's ``model.armature``: for a motor of rotor inertia J_m behind a gear of ratio G,
    armature = G^2 J_m.
    """
    model = robot.model.copy()
    model.armature = np.array(armature, dtype=float)
    return replace(robot, model=model)


def known_robots() -> list[str]:
    """Names of the URDFs shipped in ``urdf/``."""
    return shipped_names("urdf", ".urdf")


def resolve_urdf(name_or_path: str | Path) -> Path:
    """A URDF path from a shipped robot's name or a file path."""
    return resolve("urdf", name_or_path, ".urdf", RobotError)


@contextlib.contextmanager
def _stderr_silenced():
    """Send file descriptor 2 to /dev/null for the block (C++ libraries write there)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def check_urdf(path: Path) -> yourdfpy.URDF:
    """Parse and validate a URDF with yourdfpy (meshes are not needed and not loaded)."""
    try:  # strict XML first: yourdfpy would recover from broken XML, and Pinocchio print to stderr
        ElementTree.parse(path)
    except ElementTree.ParseError as exc:
        raise RobotError(f"{path}: not valid XML ({exc})") from None
    except OSError as exc:
        raise RobotError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises lxml / ValueError / KeyError on broken files
        raise RobotError(f"{path}: not a valid URDF ({exc})") from None
    if not urdf.validate():
        raise RobotError(f"{path}: not a valid URDF (yourdfpy's validation failed)")
    return urdf


def describe(robot: Robot) -> dict:
    """Links, joints, limits and total mass of a robot, as plain data."""
    urdf = check_urdf(robot.urdf)
    masses = [robot.model.inertias[i].mass for i in range(1, robot.model.njoints)]
    return {
        "name": robot.name,
        "urdf": str(robot.urdf),
        "links": [link.name for link in urdf.robot.links],
        "joints": list(robot.joint_names),
        "effort_limit": robot.effort_limit.tolist(),
        "lower": robot.lower.tolist(),
        "upper": robot.upper.tolist(),
        "mass": float(sum(masses)),
    }


def load_robot(name_or_path: str | Path, *, gravity: float = 9.81) -> Robot:
    """Load a robot by shipped name (``"planar_2dof"``) or URDF path.

    ``gravity`` is the magnitude in m/s^2 along -z.
    """
    path = resolve_urdf(name_or_path)
    check_urdf(path)
    try:
        with _stderr_silenced():  # urdfdom prints its own parse errors; ours is one line
            model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError on bad XML
        raise RobotError(f"{path}: cannot be loaded as a URDF ({exc})") from None
    if model.nv == 0:
        raise RobotError(f"{path}: the URDF has no movable joint")
    if model.nq != model.nv:
        raise RobotError(
            f"{path}: only revolute and prismatic joints are supported "
            f"(nq = {model.nq}, nv = {model.nv}: a continuous, planar or floating joint)"
        )
    model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
    names = tuple(model.names[j] for j in range(1, model.njoints))
    return Robot(
        name=path.stem,
        urdf=path,
        model=model,
        joint_names=names,
        effort_limit=np.array(model.effortLimit, dtype=float),
        lower=np.array(model.lowerPositionLimit, dtype=float),
        upper=np.array(model.upperPositionLimit, dtype=float),
        velocity_limit=np.array(model.velocityLimit, dtype=float),
    )
