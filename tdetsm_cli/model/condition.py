"""The paper's condition for the time-delay estimation to work, reported from the plant side.

Lemma 2 of the paper: the TDE error stays bounded when

    || I - M(q)^-1 M_bar || < 1                                              (Lemma 2)

(the spectral norm: the largest singular value), M(q) the joint-space inertia of the arm
(armature and payload included) and M_bar the controller's constant diagonal.  Only the
plant side can evaluate it: the controller never sees M.  It is evaluated here along the
desired trajectory (where the arm is, to within the tracking error), once per scenario: the
same for every controller that uses the scenario's M_bar.  The instants are the control
instants of the trajectory (t >= 0), every one up to SAMPLES of them, else every k-th with
the smallest k that keeps at most SAMPLES (at 20 s, 1000 to 2000 instants: 50 or more per
second, far above the trajectories' content; a
Pinocchio crba per instant would add 0.3 s to a 0.1 s run).  ``tde_condition`` gives the
largest value and the share of the instants where it is below 1.  The condition is
sufficient, not necessary: sim-two's runs are stable where it fails on half the trajectory.
"""

from __future__ import annotations

import numpy as np

from ..scenario.scenarios import Scenario
from .robots import mass_matrix

SAMPLES = 2000  # instants at most (module docstring)


def lemma2_norms(sc: Scenario, q: np.ndarray, m_bar: np.ndarray | None = None) -> np.ndarray:
    """||I - M(q_k)^-1 M_bar||_2 at each row q_k of q, (K,); M_bar the scenario's unless
    given.  With a drive train the TDE's torque accelerates the rigid equivalent
    M(q) + diag(J) (J = N^2 J_m) below the transmission's modes and the motors' J alone above
    them: the norm is the larger of the two (J alone is diagonal: max |1 - M_bar_i / J_i|)."""
    model = sc.robot.model  # the plant's arm: armature and payload in M
    data = model.createData()
    M = np.array([mass_matrix(model, data, qk) for qk in q])  # (K, n, n)
    m = np.asarray(sc.gains.m_bar if m_bar is None else m_bar, dtype=float)
    if sc.drive is not None:
        M = M + np.diag(sc.drive.inertia)
    A = np.eye(sc.n) - np.linalg.solve(M, np.broadcast_to(np.diag(m), M.shape))
    norms = np.linalg.norm(A, ord=2, axis=(1, 2))
    if sc.drive is not None:
        norms = np.maximum(norms, float(np.max(np.abs(1.0 - m / sc.drive.inertia))))
    return norms


def trajectory_poses(sc: Scenario) -> np.ndarray:
    """The desired positions at the instants the condition is evaluated at (module docstring)."""
    from ..loop.simulation import control_instants

    t = control_instants(sc)
    t = t[t >= -1e-12]
    t = t[:: -(-len(t) // SAMPLES)] if len(t) > SAMPLES else t
    return sc.trajectory.sample(t)[0]


def tde_condition(sc: Scenario, m_bar: np.ndarray | None = None) -> dict:
    """{"max": the largest ||I - M^-1 M_bar|| over the trajectory, "share_below_1": the share
    of its control instants where the norm is below 1}; M_bar the scenario's unless given."""
    norms = lemma2_norms(sc, trajectory_poses(sc), m_bar)
    return {"max": float(norms.max()), "share_below_1": float(np.mean(norms < 1.0))}


def divergence_hint(sc: Scenario) -> str:
    """What a divergence message adds where the scenario's M_bar breaks Lemma 2 somewhere on
    the trajectory ("" where it holds throughout): the paper's condition is sufficient, so a
    broken one is a hint, not the cause."""
    got = tde_condition(sc)
    if got["max"] < 1.0:
        return ""
    return (
        f"; the TDE condition (Lemma 2) is broken at the scenario's M_bar: max ||I - M^-1 "
        f"M_bar|| = {got['max']:.3g} over the trajectory, below 1 on "
        f"{100 * got['share_below_1']:.0f} % of it (a smaller M_bar, or tdetsm tune --guard)"
    )
