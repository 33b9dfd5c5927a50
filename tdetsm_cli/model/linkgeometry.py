"""What the 3-D replay draws of an arm, each piece in the frame of the link that carries it.

The links are the model's body frames (the URDF's links; a locked joint's links stay links,
fixed to their parent).  Each link node of the replay is placed per frame at Pinocchio's
world pose of the link, ``oMi[joint] * placement``; what hangs on it is fixed in its frame:

- **the URDF's visual meshes** where it has them (example-robot-data's arms): loaded with
  ``pinocchio.buildGeomFromUrdf(..., GeometryType.VISUAL, package_dirs)`` (the URDF's own
  folder and example-robot-data's ``share`` folder, for ``package://example-robot-data/...``),
  boxes, cylinders and spheres turned into triangles here; vertices float32, triangles uint16
  (uint32 past 65,535 vertices).  A URDF whose meshes cannot be loaded, or that hold more than
  ``MAX_MESH_BYTES``, is drawn with capsules, and ``ArmGeometry.note`` says why in one line;
- **capsules** otherwise (the paper's URDFs have no visuals): from each link's origin to each
  child link's origin; a leaf link's to its centre of mass (its ``<inertial>`` origin), so
  that a point-mass arm ends where its mass is.  A root link gets a pedestal;
- **a marker per joint**: a short cylinder along its axis at its origin, in its child link.

The radius of every piece is ``RADIUS_SHARE`` of the longest capsule, so a 1 m arm and a
20 cm one look alike.  Reading the XML, the model and the meshes; nothing here draws.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .robots import Robot, _parse_xml, _stderr_silenced

# The visual meshes a replay embeds at most, per robot, in bytes (float32 vertices and
# the triangles' indices, before base64): example-robot-data's largest arm, the z1, needs
# 2.9 MB, the UR5 1.2 MB; past this the page would take long to open and is drawn with capsules
MAX_MESH_BYTES = 8 * 2**20
RADIUS_SHARE = 0.05  # capsule radius / the longest link (puma3: 22 mm, planar_2dof: 50 mm)
EPS = 1e-9  # m: a child link at its parent's origin gets no capsule


@dataclass(frozen=True)
class ArmGeometry:
    """An arm's drawable pieces; link indices are into ``links``.

    links : the link (body frame) names, the model's order.
    joint_of : per link, the Pinocchio index of the joint that carries it, less one (the
        moving joints from 0, in the model's order), or -1 for a link fixed to the world.
    placement : per link, its pose in its joint's frame (or in the world, joint -1), as
        (4, 4).
    frame_ids : per link, its Pinocchio frame id.
    radius : m, of the capsules (markers and pedestal are sized from it).
    capsules : (link, a, b): a capsule from a to b in the link's frame.
    pedestals : (link, a, b): a cylinder of 2 radii from a to b.
    joints : {name, link, q, origin, axis}: joint markers in their child link's frame, by
        q's column ``q``.
    meshes : (link, (4, 4) placement in the link's frame, vertices (V, 3) float32,
        triangles (T, 3) uint16 or uint32).
    source : "meshes" or "capsules".
    note : why a URDF with visuals is drawn with capsules (None otherwise).
    ends : per link, the far end of its leaf capsule, its centre of mass (None: the link
        has child links, or no centre of mass away from its origin).
    """

    links: tuple[str, ...]
    joint_of: tuple[int, ...]
    placement: tuple[np.ndarray, ...]
    frame_ids: tuple[int, ...]
    radius: float
    capsules: list = field(default_factory=list)
    pedestals: list = field(default_factory=list)
    joints: list = field(default_factory=list)
    meshes: list = field(default_factory=list)
    source: str = "capsules"
    note: str | None = None
    ends: tuple = ()


def _parent_link(model: pin.Model, fid: int) -> int | None:
    """The body frame of the link a body frame hangs from (None for a root link)."""
    f = model.frames[fid].parentFrame
    while f != 0 and model.frames[f].type != pin.FrameType.BODY:
        f = model.frames[f].parentFrame
    return f if f != 0 and f != fid else None


def _coms(path: Path, names: list[str]) -> dict[str, np.ndarray | None]:
    """Each link's ``<inertial><origin xyz>`` in its frame (None where it has no inertial)."""
    out: dict[str, np.ndarray | None] = dict.fromkeys(names)
    for link in _parse_xml(path).findall("link"):
        name = link.get("name")
        node = link.find("inertial")
        if name in out and node is not None:
            origin = node.find("origin")
            xyz = (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()
            out[name] = np.array([float(x) for x in xyz], dtype=float)
    return out


def _axis(model: pin.Model, jid: int) -> np.ndarray:
    """A revolute or prismatic joint's axis in its own frame."""
    short = model.joints[jid].shortname()
    for letter, axis in (("X", (1, 0, 0)), ("Y", (0, 1, 0)), ("Z", (0, 0, 1))):
        if short in (f"JointModelR{letter}", f"JointModelP{letter}"):
            return np.array(axis, dtype=float)
    try:
        return np.asarray(model.joints[jid].extract().axis, dtype=float).reshape(3)
    except (AttributeError, RuntimeError, TypeError, ValueError):
        return np.array([0.0, 0.0, 1.0])


def arm_geometry(robot: Robot) -> ArmGeometry:
    """The pieces of ``robot`` (module docstring): its visual meshes, else capsules."""
    model = robot.model
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    fids = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    names = [model.frames[i].name for i in fids]
    index = {fid: k for k, fid in enumerate(fids)}
    joint_of, placement = [], []
    for fid in fids:
        f = model.frames[fid]
        joint_of.append(f.parentJoint - 1)  # -1: the universe (fixed to the world)
        placement.append(np.array(f.placement.homogeneous))
    coms = _coms(robot.urdf, names)
    segments: list[tuple[int, np.ndarray, np.ndarray]] = []
    has_child = set()
    for fid in fids:
        parent = _parent_link(model, fid)
        if parent is None:
            continue
        rel = (data.oMf[parent].inverse() * data.oMf[fid]).translation
        if np.linalg.norm(rel) > EPS:
            segments.append((index[parent], np.zeros(3), np.array(rel)))
            has_child.add(parent)
    ends: list[np.ndarray | None] = [None] * len(fids)
    for fid in fids:
        com = coms.get(model.frames[fid].name)
        leaf = fid not in has_child and model.frames[fid].parentJoint > 0
        if leaf and com is not None and np.linalg.norm(com) > EPS:
            segments.append((index[fid], np.zeros(3), com))
            ends[index[fid]] = com
    longest = max([float(np.linalg.norm(b - a)) for _, a, b in segments], default=0.0)
    radius = RADIUS_SHARE * longest if longest > 0 else 0.02
    joints = []
    for jid in range(1, model.njoints):
        child = next(
            (
                fid
                for fid in fids
                if model.frames[fid].parentJoint == jid
                and model.frames[model.frames[fid].parentFrame].type == pin.FrameType.JOINT
            ),
            next((fid for fid in fids if model.frames[fid].parentJoint == jid), None),
        )
        if child is None:
            continue
        inv = model.frames[child].placement.inverse()  # joint frame -> link frame
        joints.append(
            {
                "name": model.names[jid],
                "link": index[child],
                "q": int(model.joints[jid].idx_q),
                "origin": inv.translation.tolist(),
                "axis": (inv.rotation @ _axis(model, jid)).tolist(),
            }
        )
    joints.sort(key=lambda j: j["q"])
    roots = [k for k, fid in enumerate(fids) if _parent_link(model, fid) is None]
    pedestals = [(roots[0], np.array([0.0, 0.0, -1.5 * radius]), np.zeros(3))] if roots else []
    meshes, note = _visuals(robot, names)
    return ArmGeometry(
        links=tuple(names),
        joint_of=tuple(joint_of),
        placement=tuple(placement),
        frame_ids=tuple(fids),
        radius=radius,
        capsules=[] if meshes else segments,
        pedestals=[] if meshes else pedestals,
        joints=joints,
        meshes=meshes,
        source="meshes" if meshes else "capsules",
        note=note,
        ends=tuple(ends),
    )


def _has_visuals(path: Path) -> bool:
    return any(link.find("visual") is not None for link in _parse_xml(path).findall("link"))


def _package_dirs(path: Path) -> list[str]:
    """Where ``package://`` and relative mesh names are looked for: the URDF's folder, its
    parents up to two levels (a package's urdf/ folder), example-robot-data's share/."""
    from ..scenario.catalog import erd_root

    dirs = [path.parent, path.parent.parent, path.parent.parent.parent]
    root = erd_root()
    if root is not None:
        dirs.append(root.parent.parent)  # .../share: holds example-robot-data/robots/...
    return [str(d) for d in dict.fromkeys(dirs) if d.is_dir()]


def _reason(exc: Exception, limit: int = 200) -> str:
    """A loader's message on one line: its lines (real, or written as a literal backslash-n
    as Pinocchio's are) joined, and where it is long, its end, which holds the reason."""
    text = str(exc).replace("\\n", "\n")
    joined = " ".join(line.strip() for line in text.splitlines() if line.strip())
    return joined if len(joined) <= limit else "..." + joined[-limit:]


def _visuals(robot: Robot, names: list[str]) -> tuple[list, str | None]:
    """The URDF's visual meshes in their links' frames, or ([], why not) ([], None for a
    URDF without visuals)."""
    path = robot.urdf
    if not _has_visuals(path):
        return [], None
    fallback = f"{path.name}: drawn with capsules"
    try:
        full = pin.buildModelFromUrdf(str(path))
        with _stderr_silenced():  # assimp and urdfdom print their own complaints
            geom = pin.buildGeomFromUrdf(
                full, str(path), pin.GeometryType.VISUAL, package_dirs=_package_dirs(path)
            )
    except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError, one per file
        return [], f"{fallback}: its visual meshes cannot be loaded ({_reason(exc)})"
    out = []
    total = 0
    for obj in geom.geometryObjects:
        link = full.frames[obj.parentFrame].name
        if link not in names:
            return [], f"{fallback}: a visual hangs on {link!r}, which is not a link of the arm"
        try:
            vertices, triangles = _triangles(obj.geometry)
        except ValueError as exc:
            return [], f"{fallback}: {obj.name}: {exc}"
        total += vertices.nbytes + triangles.nbytes
        if total > MAX_MESH_BYTES:
            return [], (
                f"{fallback}: its visual meshes take more than the {MAX_MESH_BYTES // 2**20} MB "
                "a replay embeds"
            )
        in_link = full.frames[obj.parentFrame].placement.inverse() * obj.placement
        out.append((names.index(link), np.array(in_link.homogeneous), vertices, triangles))
    return out, None


def _triangles(geometry) -> tuple[np.ndarray, np.ndarray]:
    """A visual's vertices (V, 3) float32 and triangles (T, 3), in its own frame.  Meshes come
    scaled by the loader (the URDF's ``scale``); boxes, cylinders (along z) and spheres are
    tessellated here."""
    kind = type(geometry).__name__
    if kind.startswith("BVHModel"):
        v = np.asarray(geometry.vertices(), dtype=np.float64).reshape(-1, 3)
        tris = (geometry.tri_indices(i) for i in range(geometry.num_tris))
        t = np.array([(x[0], x[1], x[2]) for x in tris], dtype=np.int64).reshape(-1, 3)
    elif kind == "Box":
        h = np.asarray(geometry.halfSide, dtype=float)
        v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        t = np.array(
            [
                [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
            ]
        )  # fmt: skip
    elif kind == "Cylinder":
        v, t = _cylinder(float(geometry.radius), float(geometry.halfLength))
    elif kind == "Sphere":
        v, t = _sphere(float(geometry.radius))
    else:
        raise ValueError(f"a visual of type {kind} is not drawn")
    if len(v) == 0 or len(t) == 0 or not np.all(np.isfinite(v)):
        raise ValueError("an empty or non-finite mesh")
    if t.min() < 0 or t.max() >= len(v):
        raise ValueError("a triangle names a vertex the mesh does not have")
    dtype = np.uint16 if len(v) <= 65535 else np.uint32
    return v.astype(np.float32), t.astype(dtype)


def _cylinder(r: float, half: float, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    a = 2 * np.pi * np.arange(n) / n
    ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    v = np.vstack(
        [
            np.column_stack([ring, np.full(n, -half)]),
            np.column_stack([ring, np.full(n, half)]),
            [[0, 0, -half], [0, 0, half]],
        ]
    )
    t = []
    for i in range(n):
        j = (i + 1) % n
        t += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return v, np.array(t)


def _sphere(r: float, n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    th = np.pi * np.arange(n + 1) / n
    ph = 2 * np.pi * np.arange(2 * n) / (2 * n)
    v = np.array(
        [[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)] for a in th for b in ph]
    )
    m = 2 * n
    t = []
    for i in range(n):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            t += [[a, a + m, b + m], [a, b + m, b]]
    return r * v, np.array(t)
