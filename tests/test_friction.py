"""Set-valued implicit joint friction (tdetsm_cli/model/friction.py) through the plant and directly.

Each friction property has its own test.  Every random case comes from a seeded
``numpy.random.Generator``, so a failure reproduces.  Tolerances are stated, with their
justification, next to each comparison.  Exactness claims (a stuck joint keeps q bit-identical,
v exactly 0.0) are checked with ``==`` on floats, never approximately.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from tdetsm_cli.model.disturbance import Disturbance
from tdetsm_cli.model.friction import JointFriction, friction_impulse
from tdetsm_cli.model.robots import load_robot
from tdetsm_cli.plant.plant import Plant

G_PAPER = 9.8  # the paper's g, m/s^2
EPS = np.finfo(float).eps


def friction(B, Fc, Fs, vs) -> JointFriction:
    return JointFriction(
        np.atleast_1d(np.asarray(B, dtype=float)),
        np.atleast_1d(np.asarray(Fc, dtype=float)),
        np.atleast_1d(np.asarray(Fs, dtype=float)),
        np.atleast_1d(np.asarray(vs, dtype=float)),
    )


def stribeck(Fc, Fs, vs, v):
    """F(v) = F_c + (F_s - F_c) exp(-(v / v_s)^2), written out independently of the package."""
    return Fc + (Fs - Fc) * math.exp(-((v / vs) ** 2))


def rotor_inertia() -> float:
    """single_arm's inertia about its joint as Pinocchio has it (1.0 up to one ulp)."""
    robot = load_robot("single_arm", gravity=0.0)
    return float(pin.crba(robot.model, robot.model.createData(), np.zeros(1))[0, 0])


def free_rotor(fr: JointFriction, h: float) -> Plant:
    return Plant(load_robot("single_arm", gravity=0.0), fr, Disturbance(), h)


# --------------------------------------------------------------------------------------------
# 1. Stiction holds
# --------------------------------------------------------------------------------------------

N_HOLD = 5000  # plant steps, each one checked


def _assert_held_every_step(plant: Plant, tau: np.ndarray, held: np.ndarray, steps: int):
    """Advance one plant step at a time; on ``held`` joints q never changes by a bit and v is
    +0.0 exactly (no -0.0, i.e. no sign flip) after every step.  Returns the per-step dry torque
    and state history."""
    q0 = plant.q.copy()
    qs, vs, dry = [], [], []
    for _ in range(steps):
        pt = plant.advance(tau, 1)
        assert np.all(plant.q[held] == q0[held]), "a held joint moved"
        assert np.all(plant.v[held] == 0.0), "a held joint has nonzero velocity"
        assert not np.any(np.signbit(plant.v[held])), "a held joint's velocity flipped to -0.0"
        assert np.all(plant.stuck[held])
        qs.append(plant.q.copy())
        vs.append(plant.v.copy())
        dry.append(pt.dry.copy())
    return np.array(qs), np.array(vs), np.array(dry)


@pytest.mark.parametrize("sign", [+1.0, -1.0])
def test_stiction_holds_free_rotor_below_breakaway(sign):
    Fs = 3.0
    fr = friction(B=0.5, Fc=2.0, Fs=Fs, vs=0.1)
    plant = free_rotor(fr, 1e-3)
    plant.reset(np.array([0.37]), np.zeros(1), 0.0)
    tau = np.array([sign * 0.9 * Fs])
    _, _, dry = _assert_held_every_step(plant, tau, np.array([True]), N_HOLD)
    # While stuck the dry friction is the holding torque, which balances tau exactly up to the
    # round-off of M v_free / h (|M v_free| ~ h tau, so ~ 1e-15 relative): atol 1e-12 N m.
    np.testing.assert_allclose(dry[:, 0], tau[0], rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("q0", [[0.0, 0.0], [0.2, -0.4]])
def test_stiction_holds_planar_2dof_against_gravity(q0):
    robot = load_robot("planar_2dof", gravity=G_PAPER)
    data = robot.model.createData()
    G = pin.computeGeneralizedGravity(robot.model, data, np.array(q0))
    Fs = np.array([40.0, 15.0])
    assert np.all(np.abs(G) < Fs)  # the premise: both joints loaded below breakaway
    if q0 == [0.0, 0.0]:
        # the brief's numbers: G = [m2 l2 g + (m1 + m2) l1 g, m2 l2 g] = [29.4, 9.8] N m
        np.testing.assert_allclose(G, [29.4, 9.8], rtol=1e-12, atol=0.0)
    fr = friction(B=[1.0, 1.0], Fc=[30.0, 10.0], Fs=Fs, vs=[0.1, 0.1])
    plant = Plant(robot, fr, Disturbance(), 1e-4)
    plant.reset(np.array(q0), np.zeros(2), 0.0)
    _, _, dry = _assert_held_every_step(plant, np.zeros(2), np.array([True, True]), N_HOLD)
    # Holding torque = -G (eq. (1) with qdd = qd = 0, tau = 0: F = -G); round-off of
    # M v_free / h with |v_free| ~ h |G| / m: ~1e-13 N m, atol 1e-10 N m.
    np.testing.assert_allclose(dry, np.tile(-G, (N_HOLD, 1)), rtol=0.0, atol=1e-10)


def test_stiction_one_joint_held_other_slides_coupled():
    """planar_2dof at q = 0: joint 1 (F_s = 40 N m) holds, joint 2 (F_s = 5 < its 9.8 N m
    gravity load) slides down.  The held joint takes the reaction of the sliding one through M:
    with q1 frozen, joint 2 is a 1-DOF pendulum  qdd2 = (-m2 l2 g cos q2 + F_c2) / (m2 l2^2)
    (v2 < 0, Coulomb opposing), and the held joint's friction torque is exactly the one eq. (1)
    asks for, F1 = -(M qdd + C qd + G)_1 with qdd1 = 0."""
    robot = load_robot("planar_2dof", gravity=G_PAPER)
    model, data = robot.model, robot.model.createData()
    Fc2, Fs2, vs2 = 3.0, 5.0, 0.1
    fr = friction(B=[0.0, 0.0], Fc=[30.0, Fc2], Fs=[40.0, Fs2], vs=[0.1, vs2])
    h = 1e-4
    steps = 6000  # 0.6 s: joint 2 falls through ~1.1 rad; joint 1's hold stays below ~32 N m
    plant = Plant(robot, fr, Disturbance(), h)
    plant.reset(np.zeros(2), np.zeros(2), 0.0)
    q_prev, v_prev = plant.q.copy(), plant.v.copy()
    q0 = plant.q.copy()
    for k in range(steps):
        pt = plant.advance(np.zeros(2), 1)
        assert plant.q[0] == q0[0] and plant.v[0] == 0.0, f"joint 1 moved at step {k}"
        assert plant.v[1] < 0.0, f"joint 2 stopped or reversed at step {k}"
        # Discrete identity of one plant step: -p / h = tau - rnea(q, v, (v_next - v) / h),
        # exact up to round-off ~ |M| |v| eps / h ~ 1e-11 N m for |v| < 3 rad/s: atol 1e-8.
        qdd = (plant.v - v_prev) / h
        F_eq1 = -pin.rnea(model, data, q_prev, v_prev, qdd)
        np.testing.assert_allclose(pt.dry, F_eq1, rtol=0.0, atol=1e-8)
        # joint 2 breaks away at F_s, then slides at the Stribeck level of its initial speed
        F2 = Fs2 if k == 0 else stribeck(Fc2, Fs2, vs2, v_prev[1])
        assert pt.dry[1] == pytest.approx(-F2, rel=0.0, abs=1e-8)
        q_prev, v_prev = plant.q.copy(), plant.v.copy()
    assert plant.q[1] < -1.0  # it really slid

    def pendulum(t, y):
        return [y[1], -G_PAPER * math.cos(y[0]) + stribeck(Fc2, Fs2, vs2, y[1])]

    ref = solve_ivp(pendulum, (0.0, steps * h), [0.0, 0.0], rtol=1e-11, atol=1e-12)
    # First-order scheme: the q2 error is ~ h t |qdot2|max / 2 ~ 1e-4 * 0.6 * 3.3 / 2 ~ 1e-4
    # rad (measured 1.09e-4 at h = 1e-4 and 2.18e-4 at 2e-4: first order); allow 3e-4 rad.
    # The v2 error is measured 2.4e-5 rad/s (also first order); allow 1e-4 rad/s.  A solver
    # that ignored the coupling (diagonal M) would put joint 2 off by O(1).
    assert abs(plant.q[1] - ref.y[0, -1]) < 3e-4
    assert abs(plant.v[1] - ref.y[1, -1]) < 1e-4


# --------------------------------------------------------------------------------------------
# 2. Breakaway at F_s
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sign", [+1.0, -1.0])
def test_breakaway_at_static_level(sign):
    Fs, Fc, vs = 2.0003, 1.0, 0.1  # F_s off the ramp's grid by 0.3 increments: no tie
    dtau = 1e-3  # ramp increment per plant step, N m
    h = 1e-3
    plant = free_rotor(friction(B=0.0, Fc=Fc, Fs=Fs, vs=vs), h)
    q0 = np.array([0.25])
    plant.reset(q0, np.zeros(1), 0.0)
    first_moving, first_dry = None, None
    for k in range(1, 3001):
        tau = sign * k * dtau
        pt = plant.advance(np.array([tau]), 1)
        if plant.v[0] != 0.0:
            first_moving, first_dry = abs(tau), pt.dry[0]
            break
        # still stuck: exactly still, and only while below breakaway
        assert plant.q[0] == q0[0]
        assert abs(tau) < Fs, f"no breakaway although |tau| = {abs(tau)} > F_s = {Fs}"
    assert first_moving is not None, "never broke away"
    # the first moving step's torque is within one ramp increment of F_s (and above it)
    assert Fs < first_moving <= Fs + dtau
    assert np.sign(plant.v[0]) == sign  # moves the way it is pushed
    # a joint breaking away feels the breakaway level F_s in that step (docstring rule);
    # round-off of p / h ~ 1e-13 N m: atol 1e-10
    assert first_dry == pytest.approx(sign * Fs, rel=0.0, abs=1e-10)
    # and keeps moving afterwards (tau > F_s >= F(v))
    for k in range(100):
        v_before = plant.v[0]
        plant.advance(np.array([sign * (first_moving + k * dtau)]), 1)
        assert sign * plant.v[0] > sign * v_before > 0.0


# --------------------------------------------------------------------------------------------
# 3. Sliding at the Coulomb level; Stribeck curve
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("v0", [3.0, -2.0])
def test_pure_coulomb_linear_deceleration_then_rest(v0):
    Fc = 2.0
    h, L = 1e-4, 10  # plant step, steps per 1 ms control period
    I = rotor_inertia()
    plant = free_rotor(friction(B=0.0, Fc=Fc, Fs=Fc, vs=1.0), h)
    plant.reset(np.array([0.1]), np.array([v0]), 0.0)
    t_stop = abs(v0) * I / Fc
    n_periods = int(round((t_stop + 0.5) / (L * h)))
    ts, vs_, qs = [0.0], [v0], [0.1]
    for _ in range(n_periods):
        plant.advance(np.zeros(1), L)
        ts.append(plant.t)
        vs_.append(plant.v[0])
        qs.append(plant.q[0])
    ts, vs_, qs = map(np.array, (ts, vs_, qs))
    moving = np.abs(vs_) > 0.0
    # no sign flip, ever
    assert np.all(np.sign(vs_[moving]) == np.sign(v0))
    # Each sliding step removes exactly h F_c / I from |v| (implicit Coulomb, constant level),
    # so v(t_k) = v0 - sgn(v0) F_c t_k / I holds to accumulated round-off (~1e4 steps * eps *
    # |v0| ~ 1e-11 rad/s): atol 1e-9 rad/s.
    before = ts < t_stop - 2 * h
    np.testing.assert_allclose(
        vs_[before], v0 - np.sign(v0) * Fc * ts[before] / I, rtol=0.0, atol=1e-9
    )
    # It stops within one plant step of t_stop (the last partial step sticks) ...
    first_rest = int(np.argmax(~moving))
    assert not moving[first_rest] and abs(ts[first_rest] - t_stop) <= L * h + h
    # ... and stays exactly at rest: v == 0.0 and q bit-identical from then on.
    assert np.all(vs_[first_rest:] == 0.0)
    assert np.all(qs[first_rest:] == qs[first_rest])
    # Stopping distance v0^2 I / (2 F_c).  q advances with the end-of-step velocity (a right
    # Riemann sum of the linear v(t)), which comes up short by h |v0| / 2 (+ O(h^2)): allow
    # h |v0|, twice the leading error.
    d = qs[-1] - qs[0]
    assert abs(d - np.sign(v0) * v0**2 * I / (2 * Fc)) <= h * abs(v0)


def test_stribeck_level_after_breakaway():
    Fc, Fs, vs = 1.0, 2.0, 0.1
    tau_hold = 1.5  # between F_c and F_s
    h = 1e-3
    plant = free_rotor(friction(B=0.0, Fc=Fc, Fs=Fs, vs=vs), h)
    plant.reset(np.zeros(1), np.zeros(1), 0.0)
    # at rest, tau_hold alone does not break it loose
    for _ in range(50):
        plant.advance(np.array([tau_hold]), 1)
    assert plant.v[0] == 0.0
    # a kick above F_s breaks it away and brings it past the speed where F(v) < tau_hold
    while plant.v[0] < 1.5 * vs:
        plant.advance(np.array([2.5]), 1)
    levels, speeds = [], []
    for _ in range(3000):  # 3 s of constant tau_hold: accelerates at (tau_hold - F(v)) / I
        v_start = plant.v[0]
        pt = plant.advance(np.array([tau_hold]), 1)
        assert plant.v[0] > v_start > 0.0  # keeps sliding, speeding up
        # One plant step per call: the recorded dry torque is the impulse / h, which the
        # docstring sets to F(v) at the step's initial speed.  Round-off of p / h:
        # |M v| eps / h ~ 2 * 2e-16 / 1e-3 ~ 1e-12 N m: atol 1e-10 N m.
        assert pt.dry[0] == pytest.approx(stribeck(Fc, Fs, vs, v_start), rel=0.0, abs=1e-10)
        levels.append(pt.dry[0])
        speeds.append(v_start)
    levels, speeds = np.array(levels), np.array(speeds)
    assert np.all(np.diff(levels) <= 0.0)  # the level falls as the speed grows (to F_c)
    fast = speeds > 5 * vs
    assert fast.sum() > 1000
    # At v >> v_s: F - F_c = (F_s - F_c) exp(-25) ~ 1.4e-11 N m: within 1e-9 of F_c.
    np.testing.assert_allclose(levels[fast], Fc, rtol=0.0, atol=1e-9)


# --------------------------------------------------------------------------------------------
# Random solver cases, shared by 4 and 5
# --------------------------------------------------------------------------------------------


def random_case(gen: np.random.Generator, n: int, smooth: float = 0.0):
    """A random step: SPD M (eigenvalues 1e-2..10), h, friction levels (F_s >= F_c, some equal,
    some B = 0), stuck flags (v = 0 there), v and v_free scaled so that stick, slip and mixed
    outcomes all occur.  ``smooth``: the share of joints without dry friction (F_c = F_s = 0)."""
    Q, _ = np.linalg.qr(gen.normal(size=(n, n)))
    M = Q @ np.diag(10 ** gen.uniform(-2, 1, n)) @ Q.T
    M = 0.5 * (M + M.T)
    h = 10 ** gen.uniform(-4, -2)
    Fc = gen.uniform(0.0, 20.0, n)
    Fs = Fc + gen.uniform(0.0, 10.0, n) * (gen.random(n) < 0.7)
    if smooth:
        dry = gen.random(n) >= smooth
        Fc, Fs = Fc * dry, Fs * dry
    B = gen.uniform(0.0, 10.0, n) * (gen.random(n) < 0.6)
    vs = 10 ** gen.uniform(-2, 0, n)
    stuck = gen.random(n) < 0.4
    v = gen.normal(size=n) * 10 ** gen.uniform(-4, 0)
    v[stuck] = 0.0
    v_free = v + h * np.linalg.solve(M, gen.normal(size=n) * 2.0 * max(Fs.max(), 1.0))
    return friction(B, Fc, Fs, vs), M, h, v, v_free, stuck


def level(fr: JointFriction, v: np.ndarray, stuck: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """The docstring's dry level for each joint given its mode: Stribeck at the initial speed
    for a joint that keeps sliding the way it went, F_s otherwise.  Independent code."""
    out = np.array(fr.static, dtype=float)
    for i in range(len(v)):
        if mode[i] != 0 and not stuck[i] and mode[i] * v[i] > 0.0:
            out[i] = stribeck(fr.coulomb[i], fr.static[i], fr.stribeck_velocity[i], v[i])
    return out


def ke(M, v):
    return 0.5 * float(v @ M @ v)


# --------------------------------------------------------------------------------------------
# 4. Never adds energy
# --------------------------------------------------------------------------------------------


def test_friction_impulse_never_adds_energy():
    gen = np.random.default_rng(20110401)
    n_cases, mixed = 400, 0
    for case in range(n_cases):
        n = int(gen.integers(1, 5))
        fr, M, h, v, v_free, stuck = random_case(gen, n)
        v_next, p_dry, p_visc = friction_impulse(fr, v, v_free, M, h, stuck)
        # KE round-off: a few eps of KE itself: 1e-12 relative to the larger KE (+1e-300 for
        # an all-zero case).
        scale = ke(M, v_free) + ke(M, v_next) + 1e-300
        assert ke(M, v_next) <= ke(M, v_free) + 1e-12 * scale, f"case {case}: energy added"
        slide = v_next != 0.0
        mixed += bool(slide.any() and (~slide).any())
        # sliding: the dry impulse opposes v_next (strictly where the level is positive)
        lev = level(fr, v, stuck, np.sign(v_next))
        for i in np.flatnonzero(slide):
            assert p_dry[i] * v_next[i] <= 0.0, f"case {case} joint {i}: dry impulse along v"
            if lev[i] > 0.0:
                assert np.sign(p_dry[i]) == -np.sign(v_next[i])
            assert p_visc[i] * v_next[i] <= 0.0
        # stuck: the holding impulse is within the breakaway bound; round-off of
        # M (v_next - v_free) ~ 1e-12 of |M| |v_free|.
        tol = 1e-12 * (np.abs(M).max() * np.abs(v_free).max() + h * fr.static.max())
        for i in np.flatnonzero(~slide):
            assert abs(p_dry[i]) <= h * fr.static[i] + tol, f"case {case} joint {i}"
            assert p_visc[i] == 0.0
    assert mixed >= n_cases // 10  # the cases do exercise mixed stick/slip


# --------------------------------------------------------------------------------------------
# 5. The coupled solve is exact
# --------------------------------------------------------------------------------------------


def brute_force_modes(fr, M, h, v, v_free, stuck, slack):
    """All consistent mode assignments in {-1, 0, +1}^n, by enumeration (numpy, independent
    of the package): sliding joints' velocities from the linear system, then every sign and
    every holding bound checked (with a relative ``slack`` in the accepting direction, so that
    a case on a boundary is not rejected by round-off)."""
    n = len(v)
    Mvf = M @ v_free
    hB = h * fr.viscous
    consistent = []
    for mode in itertools.product((-1.0, 0.0, 1.0), repeat=n):
        mode = np.array(mode)
        S = np.flatnonzero(mode != 0.0)
        v_next = np.zeros(n)
        if S.size:
            lev = level(fr, v, stuck, mode)
            A = M[np.ix_(S, S)] + np.diag(hB[S])
            v_next[S] = np.linalg.solve(A, Mvf[S] - h * lev[S] * mode[S])
        p = M @ v_next - Mvf
        vscale = np.abs(v_next).max() + np.abs(v_free).max() + 1e-300
        pscale = np.abs(M).max() * vscale + h * fr.static.max()
        ok = all(v_next[i] * mode[i] > -slack * vscale for i in S)
        ok = ok and all(
            abs(p[i]) <= h * fr.static[i] + slack * pscale for i in range(n) if mode[i] == 0.0
        )
        if ok:
            consistent.append(tuple(mode))
    return consistent


@pytest.mark.parametrize("n", [2, 3])
def test_coupled_solve_is_exact(n):
    gen = np.random.default_rng(1000 + n)
    n_cases = 300
    seen_mixed = 0
    for case in range(n_cases):
        fr, M, h, v, v_free, stuck = random_case(gen, n)
        v_next, p_dry, p_visc = friction_impulse(fr, v, v_free, M, h, stuck)
        mode = np.sign(v_next)
        slide = mode != 0.0
        seen_mixed += bool(slide.any() and (~slide).any())
        # Scales for round-off: impulses are differences of terms of size |M| |v|; 1e-12
        # relative to that is ~5e3 ulp, far above the Cholesky / 2x2 backward error.
        vscale = np.abs(v_next).max() + np.abs(v_free).max()
        pscale = np.abs(M).max() * vscale + h * fr.static.max()
        # momentum balance M (v_next - v_free) = p_dry + p_visc
        np.testing.assert_allclose(
            M @ (v_next - v_free), p_dry + p_visc, rtol=0.0, atol=1e-12 * pscale
        )
        # viscous impulse is -h B v_next
        np.testing.assert_allclose(p_visc, -h * fr.viscous * v_next, rtol=1e-12, atol=1e-300)
        # mode conditions
        lev = level(fr, v, stuck, mode)
        for i in range(n):
            if slide[i]:
                assert p_dry[i] == pytest.approx(
                    -h * lev[i] * mode[i], rel=0.0, abs=1e-12 * pscale
                ), f"case {case} joint {i}"
            else:
                assert v_next[i] == 0.0
                assert abs(p_dry[i]) <= h * fr.static[i] + 1e-12 * pscale
        # the solver's modes are among the consistent assignments found by enumeration
        consistent = brute_force_modes(fr, M, h, v, v_free, stuck, slack=1e-12)
        assert consistent, f"case {case}: enumeration found no consistent mode"
        assert tuple(mode) in consistent, f"case {case}: {tuple(mode)} not in {consistent}"
    assert seen_mixed >= n_cases // 10


@pytest.mark.parametrize("n", [2, 3, 5, 7])
def test_joints_without_dry_friction_have_no_mode(n):
    """A joint with F_c = F_s = 0 is never stuck and never searched over: its dry impulse is
    0 and its velocity is what the linear system gives, whatever the sign; the other joints
    keep their mode conditions.  Half the joints smooth, at random; 1e-12 of the impulse
    scale as in test_coupled_solve_is_exact."""
    gen = np.random.default_rng(2000 + n)
    for case in range(300):
        fr, M, h, v, v_free, stuck = random_case(gen, n, smooth=0.5)
        smooth = (fr.coulomb == 0.0) & (fr.static == 0.0)
        v_next, p_dry, _ = friction_impulse(fr, v, v_free, M, h, stuck)
        pscale = np.abs(M).max() * (np.abs(v_next).max() + np.abs(v_free).max()) + h
        np.testing.assert_allclose(p_dry[smooth], 0.0, rtol=0.0, atol=1e-12 * pscale)
        mode = np.sign(v_next)
        lev = level(fr, v, stuck, mode)
        for i in np.flatnonzero(~smooth):
            if mode[i] != 0.0:
                assert p_dry[i] == pytest.approx(-h * lev[i] * mode[i], abs=1e-12 * pscale)
            else:
                assert abs(p_dry[i]) <= h * fr.static[i] + 1e-12 * pscale, f"case {case}"


def test_an_arm_without_dry_friction_is_one_linear_solve():
    """No dry friction anywhere: v_next = (M + h B)^-1 M v_free, from any start, stuck flags
    included, on 40 joints (the exhaustive search would be 3^40 solves).  1e-12 relative:
    the Cholesky solve of a matrix of condition <= 1e3 against numpy's LU."""
    gen = np.random.default_rng(40)
    n = 40
    for _ in range(5):
        fr, M, h, v, v_free, _stuck = random_case(gen, n, smooth=1.0)
        stuck = np.ones(n, dtype=bool)
        v, v_free = np.zeros(n), v_free - v
        v_next, _, _ = friction_impulse(fr, v, v_free, M, h, stuck)
        expected = np.linalg.solve(M + np.diag(h * fr.viscous), M @ v_free)
        np.testing.assert_allclose(v_next, expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())


# A 3-joint step found by a wider random search (M eigenvalues 5.9e-3, 5.40, 5.53, condition
# ~940; h = 1.5e-4 s).  Exactly one mode assignment is consistent, (stuck, +, +), and it stays
# the only one with the acceptance slack anywhere from +1e-3 to -1e-3 of the scales, so it is
# not a round-off boundary case.  The module docstring promises the exact answer.
CYCLING_CASE_3 = dict(
    M=[
        [5.30653224699449, 0.5058112317728263, -0.8329456667930568],
        [0.5058112317728263, 4.312290177788423, 2.15652415169585],
        [-0.8329456667930568, 2.15652415169585, 1.310912481940704],
    ],
    h=0.00014962572456035233,
    B=[3.1198344503432263, 4.802234025621498, 9.114832234876769],
    Fc=[11.043751876098334, 6.769827727186646, 0.8263673731681753],
    Fs=[14.02308787855639, 6.769827727186646, 6.888361940826625],
    vs=[0.28040672192890015, 0.11361968238158493, 0.06843935106852576],
    stuck=[True, False, True],
    v=[0.0, 0.004449027147210172, 0.0],
    v_free=[0.007109889657282022, -0.015228174882543626, 0.03816205592413093],
)


def test_coupled_solve_finds_the_unique_consistent_mode_ill_conditioned():
    c = CYCLING_CASE_3
    fr = friction(c["B"], c["Fc"], c["Fs"], c["vs"])
    M, h = np.array(c["M"]), c["h"]
    v, v_free, stuck = np.array(c["v"]), np.array(c["v_free"]), np.array(c["stuck"])
    for slack in (1e-3, 0.0, -1e-3):  # the premise: a unique, robustly consistent mode
        assert brute_force_modes(fr, M, h, v, v_free, stuck, slack) == [(0.0, 1.0, 1.0)]
    v_next, _p_dry, _p_visc = friction_impulse(fr, v, v_free, M, h, stuck)
    assert tuple(np.sign(v_next)) == (0.0, 1.0, 1.0)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_the_fallback_is_the_convex_problems_minimizer(n):
    """Where no mode assignment with the hysteresis is consistent, the solver fixes each
    joint's bound (Stribeck for a joint that keeps sliding, F_s otherwise) whatever the mode.
    v_next must then be the one minimizer of the strictly convex
        f(v') = (v' - v_free)^T M (v' - v_free) / 2 + sum h B v'^2 / 2 + sum bound |v'|.
    Its optimality conditions (g = M (v' - v_free) + h B v' equals -bound sgn v' where
    v' != 0, |g| <= bound where v' = 0) are checked to 1e-12 of the impulse scale, and scipy's
    minimizer (Powell, from v_free and from 0) finds no lower f."""
    from scipy.optimize import minimize

    from tdetsm_cli.model.friction import FrictionSolver

    gen = np.random.default_rng(77 + n)
    for case in range(40):
        fr, M, h, v, v_free, stuck = random_case(gen, n)
        v_next, _, _ = FrictionSolver(fr, h).solve(
            v.tolist(), v_free.tolist(), M.tolist(), stuck.tolist(), fixed=True
        )
        v_next = np.array(v_next)
        keeps = ~stuck & (v != 0.0)
        bound = h * np.array(
            [
                stribeck(fr.coulomb[i], fr.static[i], fr.stribeck_velocity[i], v[i])
                if keeps[i]
                else fr.static[i]
                for i in range(n)
            ]
        )
        g = M @ (v_next - v_free) + h * fr.viscous * v_next
        pscale = np.abs(M).max() * (np.abs(v_next).max() + np.abs(v_free).max()) + bound.max()
        moving = v_next != 0.0
        np.testing.assert_allclose(
            g[moving], -bound[moving] * np.sign(v_next[moving]), rtol=0, atol=1e-12 * pscale
        )
        assert np.all(np.abs(g[~moving]) <= bound[~moving] + 1e-12 * pscale), f"case {case}"

        def f(x):
            d = x - v_free
            return (
                0.5 * d @ M @ d + 0.5 * h * float(fr.viscous @ (x * x)) + float(bound @ np.abs(x))
            )

        for x0 in (v_free, np.zeros(n)):
            res = minimize(f, x0, method="Powell", options={"xtol": 1e-12, "ftol": 1e-15})
            assert f(v_next) <= res.fun + 1e-12 * (1.0 + abs(res.fun)), f"case {case}"


# --------------------------------------------------------------------------------------------
# 6. Convergence as the step shrinks (stick-slip, gravity on)
# --------------------------------------------------------------------------------------------

CONV_PERIOD = 1e-3  # control period, s (the paper's 1 kHz)
CONV_T = 2.0  # s
# Plant steps per control period.  The brief's 4e-4 s does not divide the 1 ms period, so
# the halving sequence is 1e-3 / {2, 4, 8, 16} = 5e-4 .. 6.25e-5 s, reference 1e-3 / 80.
CONV_STEPS = (2, 4, 8, 16)
CONV_REF_STEPS = 80


def _stick_slip_run(steps_per_period: int):
    robot = load_robot("single_arm", gravity=G_PAPER)
    # F_s = 10 > F_c = 7 with a Stribeck drop, driven by 12 sin(4 pi t) N m: the joint sticks
    # near each torque reversal and slips when |tau - G(q)| passes F_s, ~7 times in 2 s.
    fr = friction(B=0.5, Fc=7.0, Fs=10.0, vs=0.05)
    h = CONV_PERIOD / steps_per_period
    plant = Plant(robot, fr, Disturbance(), h)
    plant.reset(np.zeros(1), np.zeros(1), 0.0)
    n = int(round(CONV_T / CONV_PERIOD))
    q = np.empty(n + 1)
    stuck = np.empty(n, dtype=bool)
    q[0] = 0.0
    for k in range(n):
        tau = 12.0 * math.sin(2.0 * math.pi * 2.0 * k * CONV_PERIOD)  # same ZOH sequence
        plant.advance(np.array([tau]), steps_per_period)
        q[k + 1] = plant.q[0]
        stuck[k] = plant.stuck[0]
    return q, stuck


def test_convergence_first_order_with_stick_slip():
    ref, stuck = _stick_slip_run(CONV_REF_STEPS)
    # the premise: it sticks and slips several times
    stick_episodes = int(np.sum(np.diff(stuck.astype(int)) == 1))
    assert stick_episodes >= 5
    assert np.ptp(ref) > 0.02
    errs = [np.max(np.abs(_stick_slip_run(L)[0] - ref)) for L in CONV_STEPS]
    # First order: each halving should halve the error (measured against a reference at
    # 1/5 of the finest step, the ratio comes out ~2.0-2.3).  Require >= 1.6 per halving:
    # clearly above half order (sqrt 2 = 1.41) and robust to the non-smooth stick events.
    for coarse, fine in itertools.pairwise(errs):
        assert coarse >= 1.6 * fine, f"errors {errs}: not first-order convergent"
    # and the coarsest error is small next to the motion (first order, C h with h = 0.5 ms)
    assert errs[0] < 0.02 * np.ptp(ref)


def _edge_cases(count: int, seed: int = 1):
    """Friction problems whose one solution has joint 0 exactly at the edge of sticking
    (stuck, its impulse exactly at its bound h F_s): built from the solution, so that
    round-off alone decides whether its stuck or its sliding mode looks consistent."""
    rng = np.random.default_rng(seed)
    h = 1e-3
    for _ in range(count):
        n = int(rng.integers(2, 5))
        A = rng.normal(size=(n, n))
        M = A @ A.T + 0.1 * np.eye(n)
        B, Fc = rng.uniform(0.0, 1.0, n), rng.uniform(0.5, 2.0, n)
        v_next = rng.normal(size=n)
        v_next[0] = 0.0
        p = -h * B * v_next - h * Fc * np.sign(v_next)
        p[0] = h * Fc[0] * rng.choice([-1.0, 1.0])
        yield (
            friction(B, Fc, Fc.copy(), np.full(n, 0.01)),  # F_s = F_c: no exp, no libm
            h,
            rng.normal(size=n),
            v_next - np.linalg.solve(M, p),
            M,
            [bool(x) for x in rng.random(n) < 0.5],
            v_next,
        )


def test_round_off_at_the_edge_of_sticking_never_fails_the_convex_solve(monkeypatch):
    """The convex problem (fixed bounds) has one solution.  At the edge of sticking, round-off
    can make every assignment of modes inconsistent by a few ulps; the least inconsistent is
    then the solution (friction.CONVEX_TOLERANCE, from core/friction.hpp).  Without it, some
    of these steps fail (measured: 19 of the 200), and which fail turns on how exp and
    the products round, so that a run stopped on one CPU and finished on another (issue 23,
    panda's tuning).  Python and the compiled core give the same bits."""
    from tdetsm_cli.model import friction as fr
    from tdetsm_cli.plant import compiled

    cases = list(_edge_cases(200))
    monkeypatch.setattr(fr, "CONVEX_TOLERANCE", 0.0)
    failed = 0
    for f, h, v, v_free, M, stuck, _ in cases:
        try:
            fr.FrictionSolver(f, h).solve(v.tolist(), v_free.tolist(), M.tolist(), stuck, True)
        except fr.FrictionSolveError:
            failed += 1
    assert failed > 0  # the cases are at the edge: without the tolerance some fail
    monkeypatch.undo()
    for f, h, v, v_free, M, stuck, want in cases:
        got = fr.FrictionSolver(f, h).solve(v.tolist(), v_free.tolist(), M.tolist(), stuck, True)
        core = compiled.friction_solve(f, h, v, v_free, M, np.array(stuck), True)
        assert core is not None
        for a, b in zip(got, core, strict=True):
            assert np.array_equal(np.array(a), np.asarray(b))
        # the constructed solution, to round-off of the solve (|v| ~ 1 rad/s)
        np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-9)
