"""``tdetsm view``: saved runs replayed in 3-D, one self-contained HTML page.

    replay_html(folders, magnify=None, fps=60, layout="side") -> str    the page
    write_replay(folders, output, ...) -> Path                          written whole

Per run the page shows the arm's links at the playback rate, the desired end-effector path
(dashed, ``style.DESIRED``) and the actual one in the run's colour
(``style.colours``), drawn as desired + K (actual - desired), the joints that stick, a time
slider, play/pause and the speed.  Several runs stand side by side (``layout="side"``) or
overlaid, the first solid and the others translucent (``"ghost"``; one robot only).

- **Frames** are saved samples, never interpolated: for each instant t0 + k / fps the
  nearest saved sample, the last one always included.  Per frame the page holds Pinocchio's
  pose of every moving joint (``oMi``, float64, 12 numbers: the rotation and translation) and
  composes each link's pose ``oMi * placement`` in float64; float32 is only what the GPU is
  given.  ``tdetsmLinkTransforms()`` therefore equals Pinocchio's ``oMf`` of the saved q at the
  frame's stored instant to a few units of the last place (the tests hold it to 1e-12).
- **The paths** are at the frames' instants too (the actual path's tip is the arm's tool at
  every frame): world positions from Pinocchio's forward kinematics of q_des and q, at the
  scenario's report frame (cartesian scenarios), else a frame named ``tool``, else the last
  link's end (its centre of mass where it has one: planar_2dof's tip mass), stored as the
  desired position and the error actual - desired (float32; the error is formed in float64
  first, so a micrometre error keeps its digits on a metre-long path).
- **K**, unless given: the largest error over every run and frame drawn as about a tenth of
  the size of the path: K = 0.1 size / max error, rounded down to 1, 2 or 5 times a power of
  ten, at least 1 (size: the diagonal of the desired paths' bounding box, or the longest link
  for a path that does not move).  The page has an input for it.
- **Sticking**: a joint is drawn in ``STUCK`` while its saved qd is exactly 0.  Both plants
  hold a stuck joint's velocity at exactly 0 (the event plant integrates only the sliding
  joints, the Moreau plant's impulse solve zeroes it); a sliding joint's velocity is
  exactly 0 at a sample by chance only.  A joint at rest without friction shows as stuck.
  With a drive train (``[drive]``) it is the motor that sticks, whose state a saved run does
  not keep: no joint is marked.
- **Geometry**: ``linkgeometry.arm_geometry`` (the URDF's visual meshes, or capsules); a
  robot whose meshes cannot be embedded is drawn with capsules and ``note`` says so once.

**Why a renderer of our own** (``viewer/replay.js``, 33 kB) and not meshcat or three.js:
the repository holds no copied third-party code; meshcat 0.3.2 is 2021 code around three.js
r132, needs its zmq server even to export a static page, and can neither colour a sticking
joint nor expose test hooks; three.js alone is over 500 kB minified.  Ours draws what the
replay needs (Lambert-shaded triangles, line strips, an orbit camera) with WebGL 1.

The page loads nothing: the script, its style and the data are inlined, and a
Content-Security-Policy ``default-src 'none'`` with the script's and the style's sha256
forbids every fetch.  It opens from disk without a server.  Test hooks on ``window``:
``tdetsmSeek(t)`` (shows the frame nearest to t; returns its stored time, the first run's),
``tdetsmLinkTransforms()`` ({run index: {link: 16 numbers, column-major world matrix}}) and
``tdetsmInfo()`` (runs, frames, the current instants, stuck joints, K, the layout, WebGL).
"""

from __future__ import annotations

import base64
import hashlib
import html
import json
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import UserInputError
from ..model.linkgeometry import RADIUS_SHARE, ArmGeometry, arm_geometry
from ..scenario.paths import show_path, write_whole
from . import style

VIEWER = Path(__file__).resolve().parent / "viewer"
LAYOUTS = ("side", "ghost")
STUCK = "#FF00FF"  # magenta: none of style's controller colours is near it
MAX_FPS = 1000.0  # frames per second of simulated time; past the sample rate, every sample
SUFFIXES = (".html", ".htm")
SIZE_SHARE = 0.1  # the largest error is drawn as about this share of the path's size


def check_output(path: str | Path, option: str = "--output") -> Path:
    """The page's file, refused before anything is read: .html or .htm, in a folder that
    exists, not a folder itself."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise UserInputError(f"{option} {show_path(path)}: the file must end in .html or .htm")
    if not path.parent.is_dir():
        raise UserInputError(
            f"{option} {show_path(path)}: no folder {show_path(path.parent)} (make it first)"
        )
    if path.is_dir():
        raise UserInputError(f"{option} {show_path(path)}: is a folder")
    return path


def check_options(magnify: float | None, fps: float, layout: str) -> None:
    if magnify is not None and not (math.isfinite(magnify) and 0 < magnify <= 1e12):
        raise UserInputError(f"--magnify {magnify:g}: must be a number > 0 (and at most 1e12)")
    if not (math.isfinite(fps) and 1 <= fps <= MAX_FPS):
        raise UserInputError(f"--fps {fps:g}: must be from 1 to {MAX_FPS:g} frames per second")
    if layout not in LAYOUTS:
        raise UserInputError(f"--layout {layout}: must be one of {', '.join(LAYOUTS)}")


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """The saved samples shown: the nearest to each t[0] + k / fps, the last one included,
    in order and without repeats."""
    if len(t) == 1:
        return np.zeros(1, dtype=np.int64)
    count = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    want = t[0] + np.arange(count) / fps
    hi = np.clip(np.searchsorted(t, want), 1, len(t) - 1)
    lo = hi - 1
    nearest = np.where(np.abs(t[hi] - want) < np.abs(t[lo] - want), hi, lo)
    return np.unique(np.append(nearest, len(t) - 1))


def nice_floor(x: float) -> float:
    """The largest of 1, 2 or 5 times a power of ten that is at most x (x > 0)."""
    p = 10.0 ** math.floor(math.log10(x))
    return max(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p <= x * (1 + 1e-12))


def default_magnify(
    paths: Sequence[np.ndarray], errors: Sequence[np.ndarray], size: float
) -> float:
    """K of the module docstring: ``paths`` the desired (F, 3), ``errors`` actual - desired."""
    worst = max((float(np.max(np.linalg.norm(e, axis=1))) for e in errors if len(e)), default=0.0)
    every = np.vstack(list(paths))
    extent = float(np.linalg.norm(every.max(axis=0) - every.min(axis=0)))
    scale = extent if extent > size * 1e-3 else size
    if not worst > 0 or not scale > 0:
        return 1.0
    return max(1.0, nice_floor(SIZE_SHARE * scale / worst))


def _b64(a: np.ndarray, dtype) -> str:
    return base64.b64encode(
        np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
    ).decode("ascii")


def _tip(sc, model: pin.Model, geo: ArmGeometry) -> tuple[int, np.ndarray, str]:
    """(frame id, offset in that frame, what it is) of the end-effector point."""
    if sc.output.space == "cartesian" and sc.output.frame:
        fid = model.getFrameId(sc.output.frame)
        return fid, np.zeros(3), f"frame {sc.output.frame} (the report's)"
    if model.existFrame("tool"):
        return model.getFrameId("tool"), np.zeros(3), "frame tool"
    k = len(geo.links) - 1
    if geo.ends[k] is not None:
        return geo.frame_ids[k], np.asarray(geo.ends[k], float), f"{geo.links[k]}'s centre of mass"
    return geo.frame_ids[k], np.zeros(3), f"frame {geo.links[k]}"


def _robot_key(sc) -> tuple:
    return (str(Path(sc.robot.urdf).resolve()), sc.robot.joint_names, sc.robot.locked)


def _robot_block(sc, geo: ArmGeometry) -> dict:
    def m16(h: np.ndarray) -> list[float]:
        return [float(x) for x in np.asarray(h, dtype=float).T.reshape(16)]  # column-major

    return {
        "name": sc.robot.name,
        "urdf": show_path(sc.robot.urdf),
        "source": geo.source,
        "radius": geo.radius,
        "links": [
            {"name": n, "joint": j, "placement": m16(p)}
            for n, j, p in zip(geo.links, geo.joint_of, geo.placement, strict=True)
        ],
        "capsules": [[k, *map(float, a), *map(float, b)] for k, a, b in geo.capsules],
        "pedestals": [[k, *map(float, a), *map(float, b)] for k, a, b in geo.pedestals],
        "joints": geo.joints,
        "meshes": [
            {
                "link": k,
                "placement": m16(h),
                "vertices": _b64(v, np.float32),
                "triangles": _b64(t, t.dtype),
                "index": "u16" if t.dtype == np.uint16 else "u32",
            }
            for k, h, v, t in geo.meshes
        ],
    }


def _run_block(folder: Path, meta: dict, arrays: dict, sc, geo: ArmGeometry, fps: float) -> dict:
    """A run's frames: instants, joint poses, stuck joints, desired path and error."""
    model = sc.robot.model
    data = model.createData()
    t = arrays["t"]
    idx = frame_indices(t, fps)
    fid, offset, what = _tip(sc, model, geo)
    nj = model.njoints - 1
    poses = np.empty((len(idx), nj, 12))
    desired = np.empty((len(idx), 3))
    actual = np.empty((len(idx), 3))
    for k, i in enumerate(idx):
        pin.forwardKinematics(model, data, arrays["q_des"][i])
        desired[k] = pin.updateFramePlacement(model, data, fid).act(offset)
        pin.forwardKinematics(model, data, arrays["q"][i])
        actual[k] = pin.updateFramePlacement(model, data, fid).act(offset)
        for j in range(nj):
            M = data.oMi[j + 1]
            poses[k, j, :9] = M.rotation.T.reshape(9)  # column-major
            poses[k, j, 9:] = M.translation
    error = actual - desired
    q_col = [j["q"] for j in geo.joints]
    stuck = arrays["qd"][idx][:, q_col] == 0.0
    return {
        "name": folder.name or str(folder),
        "folder": show_path(folder),
        "controller": meta["controller"],
        "scenario": meta["scenario"],
        "tip": what,
        "frames": len(idx),
        "t": _b64(t[idx], np.float64),
        "poses": _b64(poses, np.float64),
        "stuck": _b64(stuck, np.uint8),
        "desired": _b64(desired, np.float32),
        "error": _b64(error, np.float32),
        "max_error": float(np.max(np.linalg.norm(error, axis=1))),
        "_desired": desired,
        "_error": error,
    }


def _default_note(message: str) -> None:
    print(f"tdetsm: note: {message}", file=sys.stderr)


def replay_html(
    folders: Sequence[str | Path],
    *,
    magnify: float | None = None,
    fps: float = 60.0,
    layout: str = "side",
    note: Callable[[str], None] | None = None,
) -> str:
    """The replay page of saved run ``folders`` (module docstring).  Each folder is checked
    whole first (``saved.load_saved``: run.json, run.npz, the scenario and its URDF); runs of
    different robots stand side by side only.  ``note`` gets each one-line note (a robot drawn
    with capsules because its meshes cannot be embedded); by default it goes to stderr."""
    from .. import __version__
    from ..results import saved

    check_options(magnify, fps, layout)
    if not folders:
        raise UserInputError("view: give at least one saved run folder")
    loaded = [(Path(f), *saved.load_saved(f)) for f in folders]
    keys = [_robot_key(sc) for _, _, _, sc in loaded]
    if layout == "ghost" and len(set(keys)) > 1:
        other = next(k for k, key in enumerate(keys) if key != keys[0])
        raise UserInputError(
            f"--layout ghost: {show_path(loaded[0][0])} is a {loaded[0][3].robot.name} and "
            f"{show_path(loaded[other][0])} a {loaded[other][3].robot.name}; ghosts overlay "
            "runs of one robot (use --layout side)"
        )
    say = note or _default_note
    robots: dict[tuple, tuple[int, ArmGeometry]] = {}
    blocks: list[dict] = []
    runs: list[dict] = []
    for (folder, meta, arrays, sc), key in zip(loaded, keys, strict=True):
        if key not in robots:
            geo = arm_geometry(sc.robot)
            if geo.note:
                say(geo.note)
            robots[key] = (len(blocks), geo)
            blocks.append(_robot_block(sc, geo))
        which, geo = robots[key]
        run = _run_block(folder, meta, arrays, sc, geo, fps)
        run["robot"] = which
        runs.append(run)
    size = max(g.radius / RADIUS_SHARE for _, g in robots.values())  # the longest link
    paths, errors = [r.pop("_desired") for r in runs], [r.pop("_error") for r in runs]
    K = magnify if magnify is not None else default_magnify(paths, errors, size)
    for r, colour in zip(runs, style.colours([r["controller"] for r in runs]), strict=True):
        r["colour"] = colour
    payload = {
        "tdetsm": __version__,
        "fps": fps,
        "layout": layout,
        "magnify": K,
        "magnify_given": magnify is not None,
        "colours": {"desired": style.DESIRED, "stuck": STUCK},
        "robots": blocks,
        "runs": runs,
    }
    return page(payload)


def _inline(text: str, what: str) -> str:
    if "</script" in text.lower() or "</style" in text.lower():
        raise RuntimeError(f"viewer/{what} holds a closing tag; it cannot be inlined")
    return text


def _sha256(text: str) -> str:
    return "sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode()


def page(payload: dict) -> str:
    """The template with the style, the data and the script inlined, and the CSP that allows
    exactly that script and that style."""
    template = (VIEWER / "replay.html").read_text(encoding="utf-8")
    css = _inline((VIEWER / "replay.css").read_text(encoding="utf-8"), "replay.css")
    js = _inline((VIEWER / "replay.js").read_text(encoding="utf-8"), "replay.js")
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False)
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    csp = (
        f"default-src 'none'; script-src '{_sha256(js)}'; style-src '{_sha256(css)}'; "
        "base-uri 'none'; form-action 'none'"
    )
    names = ", ".join(r["name"] for r in payload["runs"])
    values = {
        "CSP": csp,
        "TITLE": html.escape(f"tdetsm replay: {names}"),
        "STYLE": css,
        "DATA": data,
        "SCRIPT": js,
    }
    for mark in values:
        if template.count("{{" + mark + "}}") != 1:
            raise RuntimeError(f"viewer/replay.html: {{{{{mark}}}}} must appear once")
    # one pass over the template: what is inserted is not searched again
    return re.sub(r"\{\{([A-Z]+)\}\}", lambda m: values[m.group(1)], template)


def write_replay(
    folders: Sequence[str | Path],
    output: str | Path,
    *,
    magnify: float | None = None,
    fps: float = 60.0,
    layout: str = "side",
    note: Callable[[str], None] | None = None,
) -> Path:
    """Write the replay page to ``output`` (checked first: ``check_output``), whole or not at
    all: to a temporary file beside it, then renamed."""
    path = check_output(output)
    check_options(magnify, fps, layout)
    text = replay_html(folders, magnify=magnify, fps=fps, layout=layout, note=note)
    write_whole(path, text)
    return path
