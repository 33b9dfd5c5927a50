"""The compiled simulation core (``core/plant.cpp``): built on first use, cached, called by ctypes.

The core is the same algorithm as the Python plant, controller and loop (``eventplant.py``,
``controllers.py``, ``simulation.py``), with Pinocchio's ABA, CRBA and non-linear effects
compiled from the headers the ``pin`` wheel ships (Eigen's come from ``cmeel-eigen``).  It is
compiled once per machine with the C++ compiler (``$CXX``, else ``g++``), in about half a
minute, into ``$TDETSM_CACHE`` (default ``~/.cache/tdetsm``), keyed by a hash of the sources,
the flags, the compiler and the Pinocchio version; later runs load the cached library.

Where it cannot be built (no compiler, no headers, a robot with a joint type it does not
take), tdetsm runs the Python implementation instead and says so once on stderr; the numbers
are the same algorithm's (tests/test_compiled.py compares the two).  ``TDETSM_ENGINE=python``
forces the Python implementation.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SOURCES = ("plant.cpp", "controller.hpp", "friction.hpp")
FLAGS = ["-O2", "-std=c++17", "-shared", "-fPIC", "-pthread", "-DNDEBUG", "-ffp-contract=off",
         # the compile definitions Pinocchio's CMake config exports
         "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
         "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
JOINT_TYPES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2,
               "JointModelRevoluteUnaligned": 3, "JointModelPX": 4, "JointModelPY": 5,
               "JointModelPZ": 6, "JointModelPrismaticUnaligned": 7}
MAXJ = 12  # controller.hpp
STATUS = {1: "state", 2: "error", 3: "torque", 4: "friction", 5: "model"}

_lib = None
_why_not: str | None = None
build_seconds = 0.0  # time this process spent compiling the core (0 when it was cached)
_warned = False

_d = ctypes.POINTER(ctypes.c_double)
_i = ctypes.POINTER(ctypes.c_int)


class RunSpec(ctypes.Structure):
    """Mirror of ``struct RunSpec`` in plant.cpp (same fields, same order)."""

    _fields_ = [
        ("n", ctypes.c_int),
        ("joint_type", _i), ("axis", _d), ("parent", _i), ("placement", _d), ("inertia", _d),
        ("armature", _d), ("gravity", _d),
        ("B", _d), ("Fc", _d), ("Fs", _d), ("vs", _d),
        ("n_terms", ctypes.c_int), ("term_kind", _i), ("term_a", _d), ("term_b", _d),
        ("term_f", _d), ("term_phi", _d),
        ("m_bar", _d), ("k_p", _d), ("k_d", _d), ("beta", _d), ("gamma", _d),
        ("lpf_cutoff", ctypes.c_double),
        ("noise", _d), ("resolution", _d), ("torque_limit", _d),
        ("K", ctypes.c_int), ("t", _d), ("L", ctypes.c_double), ("h", ctypes.c_double),
        ("substeps", ctypes.c_int),
        ("q_des", _d), ("qd_des", _d), ("qdd_des", _d), ("q0", _d),
        ("divergence_error", ctypes.c_double), ("profile", ctypes.c_int),
        ("q", _d), ("qd", _d), ("y", _d), ("tau_cmd", _d), ("tau", _d), ("n_hat", _d),
        ("injection", _d), ("correction", _d), ("s", _d), ("soft", _d), ("hard", _d),
        ("saturated", ctypes.POINTER(ctypes.c_ubyte)),
        ("status", ctypes.c_int), ("fail_k", ctypes.c_int), ("fail_joint", ctypes.c_int),
        ("fail_value", ctypes.c_double), ("events", ctypes.c_long), ("fallbacks", ctypes.c_long),
        ("time_controller", ctypes.c_double), ("time_plant", ctypes.c_double),
        ("time_events", ctypes.c_double), ("time_sensor", ctypes.c_double),
        ("time_log", ctypes.c_double),
    ]


def _prefix() -> Path:
    """The cmeel prefix the pin wheel installs into (its include/ holds Pinocchio's headers)."""
    import pinocchio
    return Path(pinocchio.__file__).resolve().parents[4]


def _cache_dir() -> Path:
    root = os.environ.get("TDETSM_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "tdetsm")
    return Path(root)


def _build() -> Path:
    """The compiled library's path, compiling it first if no cached copy matches."""
    global build_seconds
    import pinocchio
    here = Path(__file__).parent / "core"
    include = _prefix() / "include"
    if not (include / "pinocchio" / "algorithm" / "aba.hpp").exists():
        raise RuntimeError(f"Pinocchio's headers are not in {include}")
    if not (include / "eigen3" / "Eigen" / "Core").exists():
        raise RuntimeError(f"Eigen's headers are not in {include / 'eigen3'} (pip install cmeel-eigen)")
    cxx = os.environ.get("CXX", "g++")
    if shutil.which(cxx) is None:
        raise RuntimeError(f"no C++ compiler ({cxx}) on PATH")
    version = subprocess.run([cxx, "--version"], capture_output=True, text=True, check=False).stdout
    digest = hashlib.sha256()
    for name in SOURCES:
        digest.update((here / name).read_bytes())
    digest.update(" ".join(FLAGS + [cxx, version, pinocchio.__version__, str(include)]).encode())
    cache = _cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    lib = cache / f"tdetsm_core_{digest.hexdigest()[:20]}.so"
    if lib.exists():
        return lib
    import fcntl
    with open(cache / "build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one process compiles; the others wait for it
        if lib.exists():
            return lib
        t0 = time.perf_counter()
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=cache)
        os.close(fd)
        cmd = [cxx, *FLAGS, f"-I{include / 'eigen3'}", f"-I{include}", str(here / "plant.cpp"),
               "-o", tmp]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            os.unlink(tmp)
            first = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr[-300:])
            raise RuntimeError(f"compiling the core failed: {first.strip()}")
        os.replace(tmp, lib)  # atomic: a half-written library is never seen
        build_seconds += time.perf_counter() - t0
    return lib


def library():
    """The loaded core, or None where it cannot be had (``reason()`` says why)."""
    global _lib, _why_not
    if _lib is not None or _why_not is not None:
        return _lib
    if os.environ.get("TDETSM_ENGINE", "").lower() == "python":
        _why_not = "TDETSM_ENGINE=python"
        return None
    try:
        lib = ctypes.CDLL(str(_build()))
    except (RuntimeError, OSError) as exc:
        _why_not = str(exc)
        return None
    lib.tdetsm_run_batch.argtypes = [ctypes.POINTER(ctypes.POINTER(RunSpec)), ctypes.c_int, ctypes.c_int]
    lib.tdetsm_run_batch.restype = None
    lib.tdetsm_controller_steps.argtypes = ([ctypes.c_int, ctypes.c_int] + [_d] * 5
                                            + [ctypes.c_double, ctypes.c_double] + [_d] * 7)
    lib.tdetsm_controller_steps.restype = ctypes.c_double
    lib.tdetsm_friction_solve.argtypes = ([ctypes.c_int] + [_d] * 4 + [ctypes.c_double] + [_d] * 3
                                          + [_i, ctypes.c_int] + [_d] * 3)
    lib.tdetsm_friction_solve.restype = ctypes.c_int
    _lib = lib
    return _lib


def reason() -> str | None:
    """Why the compiled core is not in use (None when it is)."""
    library()
    return _why_not


def supports(robot) -> str | None:
    """None if the compiled core takes this robot's model, else why not."""
    model = robot.model
    if model.nq != model.nv:
        return f"{robot.urdf}: a joint with nq != nv (a continuous joint)"
    if model.nv > MAXJ:
        return f"{robot.urdf}: more than {MAXJ} joints"
    for j in list(model.joints)[1:]:
        if j.shortname() not in JOINT_TYPES:
            return f"{robot.urdf}: joint type {j.shortname()}"
    return None


def engine_for(robot) -> bool:
    """Whether runs on this robot use the compiled core; warns once when they cannot."""
    global _warned
    why = reason() or supports(robot)
    if why is None:
        return True
    if not _warned and os.environ.get("TDETSM_ENGINE", "").lower() != "python":
        print(f"tdetsm: note: the compiled core is not used ({why}); running the Python "
              "implementation, which is about 30 times slower", file=sys.stderr)
        _warned = True
    return False


def _ptr(a: np.ndarray, kind=_d):
    return a.ctypes.data_as(kind)


class CoreRun:
    """One run's ``RunSpec`` and the arrays it points into (kept alive here)."""

    def __init__(self, sc, gains, t: np.ndarray, reference, noise: np.ndarray | None,
                 profile: bool = False):
        robot = sc.robot
        model = robot.model
        n = robot.n
        K = t.shape[0]
        keep = self.keep = []

        def arr(x, dtype=np.float64):
            a = np.ascontiguousarray(x, dtype=dtype)
            keep.append(a)
            return a

        joints = list(model.joints)[1:]
        types = arr([JOINT_TYPES[j.shortname()] for j in joints], np.int32)
        axis = arr([np.asarray(getattr(j.extract(), "axis", np.zeros(3)), dtype=float)
                    for j in joints])
        parent = arr([model.parents[i] for i in range(1, model.njoints)], np.int32)
        place = arr([np.concatenate([model.jointPlacements[i].rotation.ravel(),
                                     model.jointPlacements[i].translation])
                     for i in range(1, model.njoints)])
        inertia = arr([np.concatenate([[model.inertias[i].mass], model.inertias[i].lever,
                                       model.inertias[i].inertia.ravel()])
                       for i in range(1, model.njoints)])
        fr = sc.friction
        terms = [_term(term, n) for term in sc.disturbance.terms]
        kinds, a_terms, b_terms, f_terms, phi_terms = (list(x) for x in zip(*terms)) if terms else ([],) * 5
        T = len(kinds)
        q_des, qd_des, qdd_des = reference
        self.out = {k: np.zeros((K, n)) for k in ("q", "qd", "y", "tau_cmd", "tau", "n_hat",
                                                   "injection", "correction", "s", "soft", "hard")}
        self.saturated = np.zeros((K, n), dtype=np.uint8)
        spec = self.spec = RunSpec()
        spec.n = n
        spec.joint_type = _ptr(types, _i)
        spec.axis = _ptr(axis)
        spec.parent = _ptr(parent, _i)
        spec.placement = _ptr(place)
        spec.inertia = _ptr(inertia)
        spec.armature = _ptr(arr(model.armature))
        spec.gravity = _ptr(arr(model.gravity.linear))
        spec.B, spec.Fc = _ptr(arr(fr.viscous)), _ptr(arr(fr.coulomb))
        spec.Fs, spec.vs = _ptr(arr(fr.static)), _ptr(arr(fr.stribeck_velocity))
        spec.n_terms = T
        spec.term_kind = _ptr(arr(kinds if T else [0], np.int32), _i)
        spec.term_a = _ptr(arr(a_terms if T else np.zeros((1, n))))
        spec.term_b = _ptr(arr(b_terms if T else np.zeros((1, n))))
        spec.term_f = _ptr(arr(f_terms if T else [0.0]))
        spec.term_phi = _ptr(arr(phi_terms if T else [0.0]))
        spec.m_bar, spec.k_p = _ptr(arr(gains.m_bar)), _ptr(arr(gains.k_p))
        spec.k_d, spec.beta = _ptr(arr(gains.k_d)), _ptr(arr(gains.beta))
        spec.gamma = _ptr(arr(gains.gamma))
        spec.lpf_cutoff = -1.0 if gains.lpf_cutoff is None else float(gains.lpf_cutoff)
        spec.noise = _ptr(arr(noise)) if noise is not None else _d()
        spec.resolution = _ptr(arr(sc.encoder.resolution))
        spec.torque_limit = _ptr(arr(sc.torque_limit))
        spec.K = K
        spec.t = _ptr(arr(t))
        spec.L, spec.h, spec.substeps = gains.period, sc.plant_step, sc.substeps
        spec.q_des, spec.qd_des = _ptr(arr(q_des)), _ptr(arr(qd_des))
        spec.qdd_des = _ptr(arr(qdd_des))
        spec.q0 = _ptr(arr(sc.trajectory.start))
        spec.divergence_error = sc.divergence_error
        spec.profile = int(profile)
        for name, a in self.out.items():
            setattr(spec, name, _ptr(a))
        spec.saturated = _ptr(self.saturated, ctypes.POINTER(ctypes.c_ubyte))


def _term(term, n: int) -> tuple:
    """(kind, a, b, f, phi) of one disturbance term, as plant.cpp reads them."""
    name = type(term).__name__
    zero = np.zeros(n)
    if name == "Spring":
        return 0, term.stiffness, term.rest, 0.0, 0.0
    if name == "Sine":
        return 1, term.amplitude, zero, term.frequency, term.phase
    if name == "Constant":
        return 2, term.value, zero, 0.0, 0.0
    raise TypeError(f"the compiled core has no disturbance term {name}")


def run(runs: list[CoreRun], threads: int = 1) -> None:
    """Run the prepared runs on ``threads`` threads (the GIL is released)."""
    lib = library()
    specs = (ctypes.POINTER(RunSpec) * len(runs))(*[ctypes.pointer(r.spec) for r in runs])
    lib.tdetsm_run_batch(specs, len(runs), int(threads))


def controller_steps(gains, y, q_d, qd_d, qdd_d, tau_applied):
    """The compiled controller over a recorded sequence: (tau, terms (K, 4, n), s per step)."""
    lib = library()
    K, n = y.shape
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (gains.m_bar, gains.k_p, gains.k_d, gains.beta, gains.gamma, y, q_d, qd_d, qdd_d,
               tau_applied)]
    tau = np.zeros((K, n))
    terms = np.zeros((K, 4, n))
    lpf = -1.0 if gains.lpf_cutoff is None else float(gains.lpf_cutoff)
    per_step = lib.tdetsm_controller_steps(n, K, *[_ptr(a) for a in arrays[:5]], gains.period,
                                           lpf, *[_ptr(a) for a in arrays[5:]], _ptr(tau),
                                           _ptr(terms))
    return tau, terms, per_step


def friction_solve(friction, h, v, v_free, M, stuck, fixed=False):
    """The compiled friction impulse of one step: (v_next, p_dry, p_visc), or None when it
    found no consistent modes (friction.py's FrictionSolver(friction, h).solve)."""
    lib = library()
    n = len(v)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in
              (friction.viscous, friction.coulomb, friction.static, friction.stribeck_velocity,
               v, v_free, M)]
    st = np.ascontiguousarray(stuck, dtype=np.intc)
    out = [np.zeros(n) for _ in range(3)]
    ok = lib.tdetsm_friction_solve(n, *[_ptr(a) for a in arrays[:4]], float(h),
                                   *[_ptr(a) for a in arrays[4:]],
                                   _ptr(st, _i), int(fixed),
                                   *[_ptr(a) for a in out])
    return tuple(out) if ok else None
