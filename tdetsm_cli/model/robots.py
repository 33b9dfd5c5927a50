"""Robots: a URDF loaded into Pinocchio, with the limits the plant needs.

The URDF alone fixes the geometry; gravity is Pinocchio's default direction (-z), with its
magnitude set by the scenario (the paper uses g = 9.8 m/s^2).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from ..scenario.catalog import ERD_ARMS, erd_arms, erd_root, known_robots
from ..scenario.paths import resolve, shipped_names, unknown

logging.getLogger("yourdfpy").setLevel(logging.ERROR)  # its warnings are ours to report, once

if TYPE_CHECKING:
    import yourdfpy  # imported by check_urdf: it takes 0.7 s (trimesh, scipy)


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
    damping, friction : (n,) the URDF's ``<dynamics damping friction>`` (0 where it gives
    none): viscous N m s/rad and Coulomb N m, the plant's default friction.
    locked : joints of the URDF held fixed (removed from the model).
    nonphysical : links whose principal moments break the triangle inequality, allowed by
    ``load_robot(allow_nonphysical_inertia=True)`` (each "link: A, B, C kg m^2").
    """

    name: str
    urdf: Path
    model: pin.Model
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    damping: np.ndarray  # the URDF's <dynamics damping>, N m s/rad (0 where none)
    friction: np.ndarray  # the URDF's <dynamics friction>, N m (0 where none)
    locked: tuple[str, ...] = ()
    nonphysical: tuple[str, ...] = ()

    @property
    def prismatic(self) -> tuple[bool, ...]:
        """Per joint, whether it slides (a prismatic joint: q in m, its effort in N) rather
        than turns (revolute: rad, N m)."""
        return tuple(j.shortname().startswith("JointModelP") for j in list(self.model.joints)[1:])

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


_LOWER: dict[int, tuple] = {}


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia M(q), symmetric (crba fills only the upper triangle: mirror it)."""
    M = pin.crba(model, data, q).copy()
    n = M.shape[0]
    lower = _LOWER.get(n)
    if lower is None:
        lower = _LOWER[n] = np.tril_indices(n, -1)
    M[lower] = M.T[lower]
    return M


CONTINUOUS_RANGE = 4.0 * np.pi  # rad: a continuous joint becomes revolute on [-4 pi, 4 pi]


def resolve_urdf(name_or_path: str | Path) -> Path:
    """A URDF path from a robot's name (``urdf/`` or example-robot-data) or a file path."""
    name = str(name_or_path)
    if name in ERD_ARMS and name not in shipped_names("urdf", ".urdf"):
        found = erd_arms().get(name)
        if found is None:
            root = erd_root()
            where = f"in {root}" if root else "(example-robot-data is not installed)"
            raise RobotError(
                f"robot {name!r}: example-robot-data's {ERD_ARMS[name]} is not there {where}"
            )
        return found
    try:
        return resolve("urdf", name_or_path, ".urdf", RobotError)
    except RobotError as exc:
        if Path(name).suffix == ".urdf" or Path(name).exists():
            raise
        raise RobotError(unknown("robot", str(name), known_robots(), ".urdf")) from exc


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


def _parse_xml(path: Path) -> ElementTree.Element:
    """The URDF's XML, parsed strictly: yourdfpy would recover from broken XML, and Pinocchio
    print to stderr."""
    try:
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise RobotError(f"{path}: {size:,} bytes; a URDF may have at most {MAX_URDF_BYTES:,}")
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise RobotError(f"{path}: not valid XML ({exc})") from None
    except OSError as exc:
        raise RobotError(f"{path}: cannot be read ({exc.strerror})") from None
    if root is None:
        raise RobotError(f"{path}: not valid XML (no root element)")
    stack = [(root, 1)]  # the depth, walked without recursion (tostring and yourdfpy recurse)
    while stack:
        node, depth = stack.pop()
        if depth > MAX_URDF_DEPTH:
            raise RobotError(f"{path}: XML nested deeper than {MAX_URDF_DEPTH} elements")
        stack.extend((child, depth + 1) for child in node)
    return root


def check_urdf(path: Path) -> yourdfpy.URDF:
    """Parse and validate a URDF with yourdfpy (meshes are not needed and not loaded)."""
    _parse_xml(path)
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            str(path), load_meshes=False, build_scene_graph=False, load_collision_meshes=False
        )
    except Exception as exc:  # yourdfpy raises lxml / ValueError / KeyError on broken files
        raise RobotError(f"{path}: not a valid URDF ({exc})") from None
    if not urdf.validate():
        raise RobotError(f"{path}: not a valid URDF (yourdfpy's validation failed)")
    return urdf


def describe(robot: Robot) -> dict:
    """Links, joints, limits and total mass of a robot, as plain data."""
    links = _parse_xml(robot.urdf).findall("link")
    masses = [robot.model.inertias[i].mass for i in range(1, robot.model.njoints)]
    return {
        "name": robot.name,
        "urdf": str(robot.urdf),
        "links": [link.get("name") for link in links],
        "joints": list(robot.joint_names),
        "effort_limit": robot.effort_limit.tolist(),
        "velocity_limit": robot.velocity_limit.tolist(),
        "lower": robot.lower.tolist(),
        "upper": robot.upper.tolist(),
        "mass": float(sum(masses)),
        "source": "example-robot-data" if robot.name in ERD_ARMS else "urdf/",
    }


MAX_URDF_BYTES = 64 * 2**20  # example-robot-data's largest arms are under 1 MB
# Past the compiled core's 12 joints the plant is Python's: a period of a frictionless chain
# costs about 0.65 ms at 64 joints and 17 ms at 200 (measured); no arm has more than 64
# joints (a humanoid has about 40).
MAX_JOINTS = 64
MAX_URDF_DEPTH = 64  # a URDF is flat: robot > link > inertial > inertia is 4 deep
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# The largest link mass (kg) or inertia entry (kg m^2) taken: an industrial arm's heaviest
# link is about 1e3 kg, so past 1e6 a value is in the wrong units, and at 1e300 M(q) v
# overflows.
MAX_INERTIAL = 1e6


def _arm_xml(path: Path) -> str:
    """The URDF's text for Pinocchio: continuous joints as revolute on [-4 pi, 4 pi] (the same
    dynamics; q stays one angle per joint), a floating or planar joint refused."""
    root = _parse_xml(path)
    for link in root.iter("link"):  # urdfdom would read a bad value as no inertia at all
        for tag, keys in (("mass", ("value",)), ("inertia", INERTIA_KEYS)):
            for node in link.iter(tag):
                for key in keys:
                    text = node.get(key, "0")
                    unit = "kg" if tag == "mass" else "kg m^2"
                    try:
                        ok = math.isfinite(float(text))
                    except ValueError:
                        ok = False
                    if not ok:
                        raise RobotError(
                            f"{path}: link {link.get('name')!r}: <{tag} {key}={text!r}> is not a "
                            f"finite number ({unit})"
                        )
                    if abs(float(text)) > MAX_INERTIAL:
                        raise RobotError(
                            f"{path}: link {link.get('name')!r}: <{tag} {key}={text!r}> is "
                            f"beyond {MAX_INERTIAL:g} {unit} (is it in SI units?)"
                        )
    _check_tree(path, root)
    for joint in root.iter("joint"):
        kind = joint.get("type")
        if kind in ("floating", "planar"):
            raise RobotError(
                f"{path}: joint {joint.get('name')!r} is {kind}: tdetsm simulates "
                "fixed-base arms (revolute and prismatic joints)"
            )
        if kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ElementTree.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-CONTINUOUS_RANGE))
            limit.set("upper", repr(CONTINUOUS_RANGE))
    return ElementTree.tostring(root, encoding="unicode")


def nonphysical_links(root: ElementTree.Element) -> list[tuple[str, np.ndarray]]:
    """Links whose principal moments of inertia A <= B <= C break A + B >= C, with them.

    Every rigid body has A + B >= C (A + B - C = 2 times the integral of the mass times its
    squared distance along C's axis); equality is a flat plate.  The tolerance, 1e-9 of C,
    is round-off of an inertia written to 12 digits, not a margin."""
    out = []
    for link in root.findall("link"):
        node = link.find("inertial/inertia")
        if node is None:
            continue
        v = {k: float(node.get(k, "0")) for k in INERTIA_KEYS}
        inertia = np.array(
            [
                [v["ixx"], v["ixy"], v["ixz"]],
                [v["ixy"], v["iyy"], v["iyz"]],
                [v["ixz"], v["iyz"], v["izz"]],
            ]
        )
        a, b, c = np.linalg.eigvalsh(inertia)  # ascending
        if a >= -1e-12 * abs(c) and a + b < c - 1e-9 * abs(c):  # (a < 0: not PSD, said later)
            out.append((str(link.get("name")), np.array([a, b, c])))
    return out


def _check_tree(path: Path, root: ElementTree.Element) -> None:
    """The joints join the links into one tree: each joint between two distinct links, no
    link the child of two joints, no cycle.  (urdfdom drops a joint that is its own
    parent's child without a word, and the arm loses a joint.)"""
    # the robot's own links and joints (a <transmission> names joints too)
    links = {link.get("name") for link in root.findall("link")}
    parent_of: dict[str, str | None] = {}  # child link -> its joint
    up: dict[str, str] = {}  # child link -> parent link
    for joint in root.findall("joint"):
        name = joint.get("name")
        ends: list[str] = []
        for end in ("parent", "child"):
            node = joint.find(end)
            link = None if node is None else node.get("link")
            if link is None or link not in links:
                raise RobotError(f"{path}: joint {name!r}: its {end} link {link!r} is not a link")
            ends.append(link)
        parent, child = ends
        if parent == child:
            raise RobotError(f"{path}: joint {name!r} joins link {child!r} to itself")
        if child in parent_of:
            raise RobotError(
                f"{path}: link {child!r} is the child of two joints "
                f"({parent_of[child]!r} and {name!r})"
            )
        parent_of[child] = name
        up[child] = parent
    rooted: set[str] = set()  # links whose chain of parents ends at a root
    for start in up:
        chain, link = {start}, start
        while link in up and link not in rooted:
            link = up[link]
            if link in chain:
                raise RobotError(f"{path}: the joints form a cycle through link {link!r}")
            chain.add(link)
        rooted.update(chain)


def _check_inertia(path: Path, model: pin.Model) -> None:
    """Every body inertia positive semi-definite; M(q) positive definite at mid-range."""
    for i in range(1, model.njoints):
        I = model.inertias[i]
        if not (
            np.isfinite(I.mass) and np.isfinite(I.inertia).all() and np.isfinite(I.lever).all()
        ):
            raise RobotError(
                f"{path}: the link carried by joint {model.names[i]!r} has a mass, centre of "
                f"mass or inertia that is not a finite number (mass {I.mass:g} kg): give its "
                "<inertial> finite values"
            )
        eig = np.linalg.eigvalsh(I.inertia)
        if I.mass < 0 or eig.min() < -1e-12 * max(1.0, eig.max()):
            raise RobotError(
                f"{path}: the inertia carried by joint {model.names[i]!r} is not "
                f"positive semi-definite (mass {I.mass:g}, eigenvalues "
                f"{', '.join(f'{e:.3g}' for e in eig)})"
            )
    bad = np.flatnonzero(~(model.lowerPositionLimit <= model.upperPositionLimit))
    if bad.size:
        j = int(bad[0])
        raise RobotError(
            f"{path}: joint {model.names[j + 1]!r}: its limits are reversed or not numbers "
            f"(lower {model.lowerPositionLimit[j]:g} > upper {model.upperPositionLimit[j]:g})"
        )
    q = np.clip(np.zeros(model.nq), model.lowerPositionLimit, model.upperPositionLimit)
    M = mass_matrix(model, model.createData(), q)
    eig = np.linalg.eigvalsh(M)
    if eig.min() <= 0.0:
        j = int(np.argmin(np.diag(M)))
        raise RobotError(
            f"{path}: the joint-space inertia is not positive definite "
            f"(smallest eigenvalue {eig.min():.3g}; joint {model.names[j + 1]!r} "
            "moves no mass: give its child link an inertia, or lock it)"
        )


def load_robot(
    name_or_path: str | Path,
    *,
    gravity: float = 9.81,
    lock: Sequence[str] = (),
    validate: bool = True,
    allow_nonphysical_inertia: bool = False,
) -> Robot:
    """Load a robot by name (``"planar_2dof"``, ``"ur5"``) or URDF path.

    ``gravity`` is the magnitude in m/s^2 along -z.  ``lock`` names joints held fixed (at 0,
    or at the middle of their range when 0 is outside it) and removed from the model, e.g.
    a gripper's fingers.  Meshes are never loaded: the dynamics need none.

    ``validate=False`` skips yourdfpy's validation (``check_urdf``; importing yourdfpy takes
    0.7 s) and the triangle inequality of the links' inertias, for ``tdetsm robots``' listing
    and for a controller's nominal model of an arm the plant has loaded.  The XML is parsed
    strictly either way, and Pinocchio parses the URDF.

    A link whose principal moments break the triangle inequality (``nonphysical_links``) is
    refused, naming the file, the link and the moments, unless
    ``allow_nonphysical_inertia``: then the robot loads and lists it in ``nonphysical``.
    """
    path = resolve_urdf(name_or_path)
    if validate:
        check_urdf(path)
    bad = nonphysical_links(_parse_xml(path)) if validate else []
    if bad and not allow_nonphysical_inertia:
        link, (a, b, c) = bad[0]
        raise RobotError(
            f"{path}: link {link!r}: principal moments {a:.4g}, {b:.4g}, {c:.4g} kg m^2 break "
            f"the triangle inequality A + B >= C (short by {c - a - b:.3g}), which every rigid "
            "body obeys; correct the inertia, or set robot.allow_nonphysical_inertia = true"
        )
    xml = _arm_xml(path)
    try:
        with _stderr_silenced():  # urdfdom prints its own parse errors; ours is one line
            model = pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError on bad XML
        raise RobotError(f"{path}: cannot be loaded as a URDF ({exc})") from None
    if model.nv == 0:
        raise RobotError(f"{path}: the URDF has no movable joint")
    if model.nq != model.nv:
        raise RobotError(
            f"{path}: only revolute and prismatic joints are supported "
            f"(nq = {model.nq}, nv = {model.nv})"
        )
    lock = tuple(lock)
    if lock:
        names: list[str] | tuple[str, ...] = [model.names[j] for j in range(1, model.njoints)]
        unknown = [j for j in lock if j not in names]
        if unknown:
            raise RobotError(
                f"{path}: lock: no movable joint {unknown[0]!r} (joints: {', '.join(names)})"
            )
        if len(set(lock)) == len(names):
            raise RobotError(f"{path}: lock: every joint would be locked")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        q_ref = np.where((lo <= 0.0) & (hi >= 0.0), 0.0, 0.5 * (lo + hi))
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in lock], q_ref)
    unprintable = [n for n in model.names if not n.isprintable()]
    if unprintable:  # joint names head the tables' columns
        raise RobotError(
            f"{path}: joint name {unprintable[0]!r} holds control characters; "
            "joint names must be printable text"
        )
    if model.nv > MAX_JOINTS:
        raise RobotError(
            f"{path}: {model.nv} movable joints; tdetsm takes at most {MAX_JOINTS} "
            "(lock joints with robot.lock)"
        )
    _check_inertia(path, model)
    model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
    return Robot(
        name=path.stem if str(name_or_path) not in ERD_ARMS else str(name_or_path),
        urdf=path,
        model=model,
        joint_names=tuple(model.names[j] for j in range(1, model.njoints)),
        effort_limit=np.array(model.effortLimit, dtype=float),
        lower=np.array(model.lowerPositionLimit, dtype=float),
        upper=np.array(model.upperPositionLimit, dtype=float),
        velocity_limit=np.array(model.velocityLimit, dtype=float),
        damping=np.array(model.damping, dtype=float),
        friction=np.array(model.friction, dtype=float),
        locked=lock,
        nonphysical=tuple(f"{link}: {a:.4g}, {b:.4g}, {c:.4g} kg m^2" for link, (a, b, c) in bad),
    )
