"""The shipped URDFs against the paper's closed forms and against physics identities.

Every random state comes from a seeded ``numpy.random.Generator``, so a failure reproduces.
Tolerances: the closed-form comparisons are between two double-precision evaluations of the
same formula, so they use rtol = atol = 1e-12 (a few hundred ulp for quantities of order 1-100)
unless a comment says otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from scipy.integrate import solve_ivp

from tdetsm_cli.model.robots import load_robot

ROBOTS = ["single_arm", "planar_2dof", "scara", "puma3"]
N_STATES = 50
G_PAPER = 9.8  # the paper's g, m/s^2


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """M(q) from CRBA, symmetrized (crba fills only the upper triangle)."""
    m = pin.crba(model, data, q).copy()
    return np.triu(m) + np.triu(m, 1).T


def random_q(robot, gen: np.random.Generator) -> np.ndarray:
    """A configuration inside the URDF's joint limits."""
    return gen.uniform(robot.lower, robot.upper)


# --------------------------------------------------------------------------------------------
# planar_2dof: Simulation Two's closed form (paper Section 5.2.1)
# --------------------------------------------------------------------------------------------

M1 = M2 = 1.0
L1 = L2 = 1.0


def planar_closed_form(q, qd, g=G_PAPER):
    """M, C(q, qd) qd (derived, see below) and G of two point masses at the link ends."""
    c1, c2, s2 = math.cos(q[0]), math.cos(q[1]), math.sin(q[1])
    c12 = math.cos(q[0] + q[1])
    m11 = L2**2 * M2 + 2 * L1 * L2 * M2 * c2 + L1**2 * (M1 + M2)
    m12 = L2**2 * M2 + L1 * L2 * M2 * c2
    m22 = L2**2 * M2
    mass = np.array([[m11, m12], [m12, m22]])
    # Christoffel symbols of M: only dM11/dq2 = -2 h and dM12/dq2 = -h are nonzero, with
    # h = m2 l1 l2 s2; so (C qd)_1 = -h (2 qd1 qd2 + qd2^2) and (C qd)_2 = +h qd1^2.
    h = M2 * L1 * L2 * s2
    cqd = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    grav = np.array([M2 * L2 * g * c12 + (M1 + M2) * L1 * g * c1, M2 * L2 * g * c12])
    return mass, cqd, grav


def planar_printed_cqd(q, qd):
    """C(q, qd) qd exactly as printed in the paper (second entry has qd2^2: a typo)."""
    h = M2 * L1 * L2 * math.sin(q[1])
    return np.array([-h * qd[1] ** 2 - 2 * h * qd[0] * qd[1], h * qd[1] ** 2])


def planar_pinocchio(model, data, q, qd):
    grav = pin.computeGeneralizedGravity(model, data, q).copy()
    cqd = pin.nonLinearEffects(model, data, q, qd).copy() - grav
    return mass_matrix(model, data, q), cqd, grav


def planar_states(seed):
    gen = rng(seed)
    for _ in range(N_STATES):
        yield gen.uniform(-math.pi, math.pi, 2), gen.uniform(-3.0, 3.0, 2)


def test_planar_2dof_matches_paper_closed_form():
    robot = load_robot("planar_2dof", gravity=G_PAPER)
    data = robot.model.createData()
    for q, qd in planar_states(1):
        m_ref, cqd_ref, g_ref = planar_closed_form(q, qd)
        m, cqd, g = planar_pinocchio(robot.model, data, q, qd)
        np.testing.assert_allclose(m, m_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(cqd, cqd_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g, g_ref, rtol=1e-12, atol=1e-12)


def test_planar_2dof_printed_coriolis_is_a_typo():
    """The paper prints (C qd)_2 = m2 l1 l2 s2 qd2^2; the dynamics give m2 l1 l2 s2 qd1^2."""
    robot = load_robot("planar_2dof", gravity=G_PAPER)
    data = robot.model.createData()
    # A state where the two disagree plainly: only joint 1 moves, so the printed entry is 0
    # while the centrifugal push on joint 2 is m2 l1 l2 sin(q2) qd1^2 = sin(0.7) * 4 = 2.58 N m.
    q, qd = np.array([0.3, 0.7]), np.array([2.0, 0.0])
    _, cqd, _ = planar_pinocchio(robot.model, data, q, qd)
    assert planar_printed_cqd(q, qd)[1] == 0.0
    np.testing.assert_allclose(cqd[1], 4 * math.sin(0.7), rtol=1e-12, atol=1e-12)
    # The printed first entry is right and the second is wrong at (almost) every random state:
    # the difference h (qd1^2 - qd2^2) exceeds 1e-6 N m unless |qd1| = |qd2| or s2 = 0.
    wrong = 0
    for q, qd in planar_states(2):
        _, cqd, _ = planar_pinocchio(robot.model, data, q, qd)
        printed = planar_printed_cqd(q, qd)
        np.testing.assert_allclose(cqd[0], printed[0], rtol=1e-12, atol=1e-12)
        wrong += abs(cqd[1] - printed[1]) > 1e-6
    assert wrong >= N_STATES - 1


# --------------------------------------------------------------------------------------------
# single_arm: Simulation One (paper Section 5.1.1)
# --------------------------------------------------------------------------------------------


def test_single_arm_gravity_and_inertia():
    m, l = 8.163, 0.35
    robot = load_robot("single_arm", gravity=G_PAPER)
    data = robot.model.createData()
    gen = rng(3)
    for theta in gen.uniform(-math.pi, math.pi, N_STATES):
        q = np.array([theta])
        g = pin.computeGeneralizedGravity(robot.model, data, q)
        np.testing.assert_allclose(g, [m * G_PAPER * l * math.sin(theta)], rtol=1e-12, atol=1e-12)
        # I = m l^2 + I_c = 0.9999675 + 3.25e-5 = 1.0 exactly in decimal; float error ~1e-16.
        np.testing.assert_allclose(mass_matrix(robot.model, data, q), [[1.0]], rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# scara: Experiment One (paper Section 6.1.1); link 1's inertia is the URDF's stated choice
# --------------------------------------------------------------------------------------------

SC_L1, SC_L2 = 0.35, 0.29
SC_M1, SC_M2 = 11.17, 6.82
SC_LC1, SC_LC2 = 0.30, 0.18
SC_I1 = SC_M1 * SC_LC1**2 + 1.0e-3  # 1.0063: the printed 1.0 is below m1 lc1^2 (see URDF)
SC_I2 = 0.224  # as printed: centroidal 3.032e-3 + m2 lc2^2


def test_scara_gravity_is_zero():
    robot = load_robot("scara", gravity=G_PAPER)
    data = robot.model.createData()
    gen = rng(4)
    for _ in range(N_STATES):
        g = pin.computeGeneralizedGravity(robot.model, data, random_q(robot, gen))
        np.testing.assert_allclose(g, np.zeros(2), rtol=0, atol=1e-12)


def test_scara_mass_matrix_closed_form():
    robot = load_robot("scara", gravity=G_PAPER)
    data = robot.model.createData()
    gen = rng(5)
    for _ in range(N_STATES):
        q = random_q(robot, gen)
        c2 = math.cos(q[1])
        m11 = SC_I1 + SC_I2 + SC_M2 * SC_L1**2 + 2 * SC_M2 * SC_L1 * SC_LC2 * c2
        m12 = SC_I2 + SC_M2 * SC_L1 * SC_LC2 * c2
        ref = np.array([[m11, m12], [m12, SC_I2]])
        np.testing.assert_allclose(mass_matrix(robot.model, data, q), ref, rtol=1e-12, atol=1e-12)


def test_scara_tool_forward_kinematics():
    robot = load_robot("scara", gravity=G_PAPER)
    data = robot.model.createData()
    tool = robot.model.getFrameId("tool")
    assert tool < robot.model.nframes, "no frame named 'tool'"
    gen = rng(6)
    for _ in range(N_STATES):
        q = random_q(robot, gen)
        pin.framesForwardKinematics(robot.model, data, q)
        p = data.oMf[tool].translation
        ref = [
            SC_L1 * math.cos(q[0]) + SC_L2 * math.cos(q[0] + q[1]),
            SC_L1 * math.sin(q[0]) + SC_L2 * math.sin(q[0] + q[1]),
            0.0,
        ]
        np.testing.assert_allclose(p, ref, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------------------------
# puma3: the URDF against the standard-DH source data (Corke & Armstrong-Helouvry 1994, as in
# robotics-toolbox-python models/DH/Puma560.py), computed here independently of the URDF
# --------------------------------------------------------------------------------------------

PI = math.pi
PUMA_DH = [  # (d, a, alpha), links 1-4 (link 4 only places the wrist centre)
    (0.672, 0.0, PI / 2),
    (0.0, 0.4318, 0.0),
    (0.15005, 0.0203, -PI / 2),
    (0.4318, 0.0, PI / 2),
]
PUMA_BODIES = [  # (DH frame, mass, centre of mass in that frame, centroidal diag inertia)
    (1, 0.0, (0.0, 0.0, 0.0), (0.0, 0.35, 0.0)),  # the source's I1: only Iyy enters
    (2, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    (3, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125)),
    (3, 0.82 + 0.34 + 0.09, (0.0, 0.0, 0.4318), (0.0, 0.0, 0.0)),  # wrist, lumped at (0,0,d4)
]


def dh(theta, d, a, alpha):
    """Standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def rot_z(theta):
    out = np.eye(4)
    c, s = math.cos(theta), math.sin(theta)
    out[:2, :2] = [[c, -s], [s, c]]
    return out


def puma_dh_frames(q):
    """DH frames 0..4 in the base (q4 = 0)."""
    frames = [np.eye(4)]
    for i, (d, a, alpha) in enumerate(PUMA_DH):
        frames.append(frames[-1] @ dh(q[i] if i < 3 else 0.0, d, a, alpha))
    return frames


def link3_made_physical() -> np.ndarray:
    """What urdf/puma3.urdf adds to link 3 (with the wrist) in DH frame 3: its smallest
    principal moment raised by what the triangle inequality misses and a margin of 1e-6
    kg m^2 (so that MuJoCo's check, which has no tolerance, passes after the file's 12 digits),
    delta u u^T.  Worked out here from PUMA_BODIES by the parallel-axis theorem, apart from
    tools/puma3_from_dh.py."""
    parts = [(m, np.array(r), np.diag(i)) for k, m, r, i in PUMA_BODIES if k == 3]
    total = sum(m for m, _, _ in parts)
    c = sum(m * r for m, r, _ in parts) / total
    lumped = sum(
        i + m * (np.dot(r - c, r - c) * np.eye(3) - np.outer(r - c, r - c)) for m, r, i in parts
    )
    w, v = np.linalg.eigh(lumped)
    delta = w[2] - w[0] - w[1]
    assert 0.0073 < delta < 0.0074  # the source breaks it by 0.0074 kg m^2
    return (delta + 1e-6) * np.outer(v[:, 0], v[:, 0])


def puma_dh_dynamics(q, g):
    """M(q) and G(q) from the DH data with geometric Jacobians (no Pinocchio), link 3 made
    physical as the URDF is (``link3_made_physical``)."""
    frames = puma_dh_frames(q)
    mass = np.zeros((3, 3))
    grav = np.zeros(3)
    for k, m, r, inertia in [*PUMA_BODIES, (3, 0.0, (0.0, 0.0, 0.0), link3_made_physical())]:
        rot, p = frames[k][:3, :3], frames[k][:3, :3] @ np.array(r) + frames[k][:3, 3]
        jv, jw = np.zeros((3, 3)), np.zeros((3, 3))
        for j in range(k):  # joint j+1 turns about z of DH frame j
            z, o = frames[j][:3, 2], frames[j][:3, 3]
            jv[:, j], jw[:, j] = np.cross(z, p - o), z
        inertia = np.diag(inertia) if np.ndim(inertia) == 1 else np.asarray(inertia)
        i_world = rot @ inertia @ rot.T
        mass += m * jv.T @ jv + jw.T @ i_world @ jw
        grav += m * g * jv[2, :]  # dV/dq with V = m g z
    return mass, grav


def test_puma3_forward_kinematics_matches_dh():
    """URDF link frame i = DH frame i-1 turned by q_i; tool = DH frame 6 at q4..q6 = 0."""
    robot = load_robot("puma3", gravity=G_PAPER)
    data = robot.model.createData()
    tool = robot.model.getFrameId("tool")
    gen = rng(7)
    for _ in range(N_STATES):
        q = gen.uniform(-PI, PI, 3)
        pin.framesForwardKinematics(robot.model, data, q)
        frames = puma_dh_frames(q)
        for i in range(3):
            np.testing.assert_allclose(
                data.oMi[i + 1].homogeneous, frames[i] @ rot_z(q[i]), rtol=0, atol=1e-12
            )
        # DH frames 5, 6 at q5 = q6 = 0 (d5 = d6 = a5 = a6 = 0): Rx(-pi/2) Rx(0) after frame 4.
        frame6 = frames[4] @ dh(0.0, 0.0, 0.0, -PI / 2) @ dh(0.0, 0.0, 0.0, 0.0)
        np.testing.assert_allclose(data.oMf[tool].homogeneous, frame6, rtol=0, atol=1e-12)


def test_puma3_dynamics_match_dh_source():
    """Inertials placed right, wrist lumped right, link 1's extra moments inert, link 3's
    smallest principal moment raised by the missing amount and the margin."""
    robot = load_robot("puma3", gravity=G_PAPER)
    data = robot.model.createData()
    gen = rng(8)
    for _ in range(N_STATES):
        q = gen.uniform(-PI, PI, 3)
        m_ref, g_ref = puma_dh_dynamics(q, G_PAPER)
        # The URDF's merged link-3 numbers are printed to 12 significant digits: errors
        # ~1e-13 kg m^2 and ~1e-13 m, so 1e-10 (kg m^2, N m) is a safe absolute bound.
        np.testing.assert_allclose(mass_matrix(robot.model, data, q), m_ref, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(robot.model, data, q), g_ref, rtol=1e-10, atol=1e-10
        )


def test_puma3_gravity_near_toolbox_value():
    """The toolbox documents gravload(qn) ~ [0, 31.6, 6.0] N m for the full 6-link arm (g = 9.81).

    Lumping links 4-6 at the wrist centre drops their centre-of-mass offsets; at qn that
    moves joints 2 and 3 by about 0.14 N m (full 6-link DH computation: 31.64, 6.04; this
    URDF: 31.50, 5.90).  0.3 N m covers that plus the documented value's 0.05 rounding.
    """
    robot = load_robot("puma3", gravity=9.81)
    data = robot.model.createData()
    g = pin.computeGeneralizedGravity(robot.model, data, np.array([0.0, PI / 4, PI]))
    np.testing.assert_allclose(g, [0.0, 31.6, 6.0], rtol=0, atol=0.3)


# --------------------------------------------------------------------------------------------
# All robots: physics identities and the paper's limits
# --------------------------------------------------------------------------------------------

PAPER_EFFORT = {"scara": [239.0, 73.6], "puma3": [76.44, 76.44, 38.28]}
STATED_LIMITS = {  # the URDF comments' choices (scara) and the source's ranges (puma3), rad
    "scara": ([-2.6, -2.5], [2.6, 2.5]),
    "puma3": (
        [-160 * PI / 180, -45 * PI / 180, -225 * PI / 180],
        [160 * PI / 180, 225 * PI / 180, 45 * PI / 180],
    ),
}


@pytest.mark.parametrize("name", sorted(PAPER_EFFORT))
def test_effort_and_joint_limits(name):
    robot = load_robot(name)
    # The URDF stores the products as decimals: exact to the last printed digit.
    np.testing.assert_allclose(robot.effort_limit, PAPER_EFFORT[name], rtol=1e-12, atol=0)
    lower, upper = STATED_LIMITS[name]
    # puma3's limits are printed to 12 significant digits: 1e-10 rad bounds the rounding.
    np.testing.assert_allclose(robot.lower, lower, rtol=0, atol=1e-10)
    np.testing.assert_allclose(robot.upper, upper, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_symmetric_positive_definite(name):
    robot = load_robot(name, gravity=G_PAPER)
    model, data = robot.model, robot.model.createData()
    n = robot.n
    gen = rng(9)
    for _ in range(N_STATES):
        q = random_q(robot, gen)
        # Full matrix column by column from inverse dynamics (both triangles computed).
        bias = pin.rnea(model, data, q, np.zeros(n), np.zeros(n)).copy()
        full = np.column_stack(
            [pin.rnea(model, data, q, np.zeros(n), e).copy() - bias for e in np.eye(n)]
        )
        # RNEA and CRBA round differently: 1e-12 on entries of order 0.01-10 kg m^2.
        np.testing.assert_allclose(full, full.T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(full, mass_matrix(model, data, q), rtol=1e-12, atol=1e-12)
        # Positive definite with margin: over 2000 random q the smallest eigenvalue seen was
        # 0.074 kg m^2 (scara; puma3 0.14, planar_2dof 0.17); 1e-6 rules out a singular M.
        assert np.linalg.eigvalsh(full).min() > 1e-6


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_inverse(name):
    robot = load_robot(name, gravity=G_PAPER)
    model, data = robot.model, robot.model.createData()
    gen = rng(10)
    for _ in range(N_STATES):
        q = random_q(robot, gen)
        minv = pin.computeMinverse(model, data, q).copy()
        minv = np.triu(minv) + np.triu(minv, 1).T
        # cond(M) < 50 for these arms (2000 random q), so inverting costs ~50 eps relative;
        # 1e-10 leaves a wide margin.
        np.testing.assert_allclose(
            np.linalg.inv(minv), mass_matrix(model, data, q), rtol=1e-10, atol=1e-12
        )


def total_energy(model, data, q, v):
    return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)


@pytest.mark.parametrize("name", ROBOTS)
def test_energy_conserved_in_free_motion(name):
    """Unactuated, frictionless motion under gravity keeps kinetic + potential energy."""
    robot = load_robot(name, gravity=G_PAPER)
    model, data = robot.model, robot.model.createData()
    n = robot.n
    gen = rng(11)
    q0, v0 = random_q(robot, gen), gen.uniform(-1.0, 1.0, n)

    def rhs(_t, x):
        return np.concatenate([x[n:], pin.aba(model, data, x[:n], x[n:], np.zeros(n))])

    t = np.linspace(0.0, 2.0, 201)
    sol = solve_ivp(
        rhs, (0.0, 2.0), np.concatenate([q0, v0]), method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12
    )
    assert sol.success, sol.message
    kin = np.array([pin.computeKineticEnergy(model, data, x[:n], x[n:]) for x in sol.y.T])
    pot = np.array([pin.computePotentialEnergy(model, data, x[:n]) for x in sol.y.T])
    energy = kin + pot
    # Scale: the energy that changes form during the run (the potential's zero is arbitrary).
    scale = kin.max() + (pot.max() - pot.min())
    assert scale > 1e-3  # the run really moved
    # DOP853 at rtol 1e-10 drifts <= 1.3e-10 relative over these 2 s runs (measured); 1e-7
    # leaves margin yet catches any non-conservative term or an aba inconsistent with the
    # energy (those drift by O(1) relative).
    np.testing.assert_allclose(energy, energy[0], rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("name", ROBOTS)
def test_yourdfpy_loads_and_agrees_with_pinocchio(name):
    """A second URDF parser reads the same kinematics (catches rpy/axis misreadings)."""
    robot = load_robot(name)
    urdf = yourdfpy.URDF.load(
        str(robot.urdf), load_meshes=False, load_collision_meshes=False, build_scene_graph=True
    )
    assert urdf.validate(), urdf.errors
    assert tuple(urdf.actuated_joint_names) == robot.joint_names
    data = robot.model.createData()
    links = [link for link in urdf.link_map if link != urdf.base_link]
    gen = rng(12)
    for _ in range(10):
        q = random_q(robot, gen)
        urdf.update_cfg(q)
        pin.framesForwardKinematics(robot.model, data, q)
        for link in links:
            frame = robot.model.getFrameId(link, pin.FrameType.BODY)
            # Both compose the same few transforms in double precision.
            np.testing.assert_allclose(
                urdf.get_transform(link), data.oMf[frame].homogeneous, rtol=0, atol=1e-12
            )
