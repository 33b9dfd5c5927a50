"""The compiled core: ``tdetsm_cli._core``, built from ``core/`` when the package is installed.

``pip install .`` compiles it (scikit-build-core, CMakeLists.txt, nanobind) against the
headers of the ``pin`` wheel; nothing compiles at run time.  It holds the same algorithms as
the Python implementation (``eventplant.py``, ``plant.py``'s friction solve, ``sensors.py``,
``controllers.py``, the loop of ``simulation.py``) as typed objects:

    Plant(...)           the arm under friction and disturbance; reset(q, v, t); advance(tau)
    measure(q, noise, r) the sensor
    Loop(plant, ...)     the loop around a controller: sense() -> y, actuate(tau) -> tau applied
    TDEController(...)   eq. (13) compiled, a controller of the plug-in protocol
    ClosedLoop(loop, c)  a Loop closed by the compiled controller; run() (the GIL released)

The extension checks every array it is handed (dtype, C order, shape) and names the argument
when one is off.  This module lays a scenario out in the arrays the extension takes; the
codes it uses (joint types, disturbance kinds, run status, MAXJ) are read from the extension.
"""

from __future__ import annotations

import numpy as np

from .. import _core

JOINT_TYPES: dict[str, int] = _core.JOINT_TYPES
TERM_KINDS: dict[str, int] = _core.TERM_KINDS
TERM_SLOTS: dict[str, dict[str, str]] = _core.TERM_SLOTS
STATUS: dict[int, str] = _core.STATUS
MAXJ: int = _core.MAXJ
ESTIMATOR_KINDS: dict[str, int] = _core.ESTIMATOR_KINDS  # the law's codes (td_law.h)


def supports(robot) -> str | None:
    """None if the compiled plant takes this robot's model, else why not."""
    model = robot.model
    if model.nq != model.nv:
        return f"{robot.urdf}: a joint with nq != nv (a continuous joint)"
    if model.nv > MAXJ:
        return f"{robot.urdf}: more than {MAXJ} joints"
    for j in list(model.joints)[1:]:
        if j.shortname() not in JOINT_TYPES:
            return f"{robot.urdf}: joint type {j.shortname()}"
    return None


def _f(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


def _i(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.int32)


def plant_arrays(sc) -> dict:
    """The keyword arguments of ``_core.Plant`` for a scenario's robot, friction, disturbance
    and plant step."""
    model = sc.robot.model
    n = sc.n
    joints = list(model.joints)[1:]
    terms = [_term(term, n) for term in sc.disturbance.terms]
    T = len(terms)
    fr = sc.friction
    return {
        "joint_type": _i([JOINT_TYPES[j.shortname()] for j in joints]),
        "parent": _i([model.parents[i] for i in range(1, model.njoints)]),
        "axis": _f(
            [np.asarray(getattr(j.extract(), "axis", np.zeros(3)), dtype=float) for j in joints]
        ).reshape(n, 3),
        "placement": _f(
            [
                np.concatenate(
                    [
                        model.jointPlacements[i].rotation.ravel(),
                        model.jointPlacements[i].translation,
                    ]
                )
                for i in range(1, model.njoints)
            ]
        ),
        "inertia": _f(
            [
                np.concatenate(
                    [
                        [model.inertias[i].mass],
                        model.inertias[i].lever,
                        model.inertias[i].inertia.ravel(),
                    ]
                )
                for i in range(1, model.njoints)
            ]
        ),
        "armature": _f(model.armature),
        "gravity": _f(model.gravity.linear),
        "viscous": _f(fr.viscous),
        "coulomb": _f(fr.coulomb),
        "static": _f(fr.static),
        "stribeck_velocity": _f(fr.stribeck_velocity),
        "term_kind": _i([t[0] for t in terms]),
        "term_a": _f([t[1] for t in terms]).reshape(T, n),
        "term_b": _f([t[2] for t in terms]).reshape(T, n),
        "term_f": _f([t[3] for t in terms]),
        "term_phi": _f([t[4] for t in terms]),
        "h": float(sc.plant_step),
        "substeps": int(sc.substeps),
        **_drive_arrays(sc),
    }


def _drive_arrays(sc) -> dict:
    """The drive train's arrays (core.hpp's PlantSpec), or none."""
    d = sc.drive
    if d is None:
        return {}
    return {
        "drive_stiffness": _f(d.stiffness),
        "drive_backlash": _f(d.backlash),
        "drive_inertia": _f(d.inertia),  # J = N^2 J_m, decided in drivetrain.py
        "drive_damping": _f(np.zeros(sc.n) if d.damping is None else d.damping),
    }


def _term(term, n: int) -> tuple:
    """(kind, a, b, f, phi) of one disturbance term, each slot filled from the field the core's
    TERM_SLOTS names for its class (core.hpp); a term the core does not know raises."""
    name = type(term).__name__
    if name not in TERM_KINDS:
        raise TypeError(f"the compiled core has no disturbance term {name}")
    fields = TERM_SLOTS[name]

    def slot(key: str, empty):
        return getattr(term, fields[key]) if key in fields else empty

    zero = np.zeros(n)
    return TERM_KINDS[name], slot("a", zero), slot("b", zero), slot("f", 0.0), slot("phi", 0.0)


def plant(sc) -> _core.Plant:
    """The compiled plant of a scenario, at rest at the trajectory's start."""
    p = _core.Plant(**plant_arrays(sc))
    p.reset(_f(sc.trajectory.start), np.zeros(sc.n), 0.0)
    return p


def loop(
    sc, t: np.ndarray, reference, noise: np.ndarray | None, profile: bool = False
) -> _core.Loop:
    """One run's ``_core.Loop``: its own plant, the instants, the reference and the noise,
    and the timing of the sensor and the actuator (actuator.py's Schedule)."""
    q_des, qd_des, qdd_des = reference
    act = sc.actuator
    timing: dict[str, int | float | bool] = {}
    if sc.encoder.latency:
        timing["latency"] = int(sc.encoder.latency)
    if sc.drive is not None and sc.encoder.at == "motor":
        timing["on_motor"] = True
    if not act.ideal:
        plan = act.schedule(sc.gains.period, sc.plant_step)
        timing.update(lag=plan.lag, late_steps=plan.late[0], late_h=plan.late[1])
        if plan.early is not None:
            timing.update(early_steps=plan.early[0], early_h=plan.early[1])
        timing["bandwidth"] = float(act.bandwidth)
    return _core.Loop(
        plant(sc),
        _f(t),
        _f(q_des),
        _f(qd_des),
        _f(qdd_des),
        _f(sc.trajectory.start),
        None if noise is None else _f(noise),
        _f(sc.encoder.resolution),
        _f(sc.torque_limit),
        float(sc.divergence_error),
        bool(profile),
        **timing,
    )


def law_fields(gains) -> dict:
    """The fields of the C law's state (core/law/td_law.h: td_gains and td_estimator) for a
    member's gains (``controllers.gains_for``), decided here once for the core and for
    ``tdetsm export``: per joint m_bar, k_p, k_d, beta, gamma (n,); L; lpf_cutoff (< 0:
    none); the estimator's code (the core's ESTIMATOR_KINDS), its coefficients (3, n) and,
    with the torque as its input, 1 / M_bar (n,) (else None)."""
    est = gains.estimator
    kind, k, b = 0, np.zeros((3, len(gains.m_bar))), None
    if est is not None and not est.is_difference:
        kind = ESTIMATOR_KINDS[est.kind]
        k = _f(est.coefficients(float(gains.period)))
        if est.params.get("input") == "torque":
            b = _f(1.0 / np.asarray(gains.m_bar, dtype=float))
    return {
        "m_bar": _f(gains.m_bar),
        "k_p": _f(gains.k_p),
        "k_d": _f(gains.k_d),
        "beta": _f(gains.beta),
        "gamma": _f(gains.gamma),
        "L": float(gains.period),
        "lpf_cutoff": -1.0 if gains.lpf_cutoff is None else float(gains.lpf_cutoff),
        "estimator": kind,
        "estimator_k": k,
        "inverse_m_bar": b,
    }


def tde_controller(gains) -> _core.TDEController:
    """The compiled eq. (13) controller of a member's gains (``law_fields``)."""
    f = law_fields(gains)
    extra: dict = {}
    if f["estimator"]:
        extra["estimator"], extra["estimator_k"] = f["estimator"], f["estimator_k"]
    if f["inverse_m_bar"] is not None:
        extra["inverse_m_bar"] = f["inverse_m_bar"]
    return _core.TDEController(
        f["m_bar"],
        f["k_p"],
        f["k_d"],
        f["beta"],
        f["gamma"],
        f["L"],
        None if f["lpf_cutoff"] < 0 else f["lpf_cutoff"],
        **extra,
    )


def controller_steps(gains, y, q_d, qd_d, qdd_d, tau_applied):
    """The compiled controller over a recorded sequence: (tau, terms (K, 4, n), s per step)."""
    got = tde_controller(gains).steps(_f(y), _f(q_d), _f(qd_d), _f(qdd_d), _f(tau_applied))
    K, n = np.shape(y)
    return got["tau"], got["terms"].reshape(K, 4, n), got["seconds_per_step"]


def friction_solve(friction, h, v, v_free, M, stuck, fixed=False):
    """The compiled friction impulse of one step: (v_next, p_dry, p_visc), or None when it
    found no consistent modes (friction.py's FrictionSolver(friction, h).solve)."""
    return _core.friction_solve(
        _f(friction.viscous),
        _f(friction.coulomb),
        _f(friction.static),
        _f(friction.stribeck_velocity),
        float(h),
        _f(v),
        _f(v_free),
        _f(M),
        np.ascontiguousarray(stuck, dtype=bool),
        bool(fixed),
    )
