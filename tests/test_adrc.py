"""adrc (tdetsm_cli/control/laws/adrc.py): the discrete ESO's poles, convergence on a double
integrator simulated exactly, the deadbeat limit in closed form [A9], and tracking on puma.

Tolerances are stated where a result is not exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_laws import run, sequence, shared_gains

from tdetsm_cli.control.controllers import Gains, TDEController
from tdetsm_cli.control.laws import adrc, spec
from tdetsm_cli.loop.engines import simulate
from tdetsm_cli.scenario.scenarios import load_scenario

L = 1e-3
K_P, K_D = 100.0, 20.0


def law(n=1, m_bar=0.5, omega_o=100.0, period=L):
    return adrc.Law(n, period, m_bar=m_bar, k_p=K_P, k_d=K_D, omega_o=omega_o)


def observer_matrix(ctrl, period):
    """The law's own observer error matrix (I - Lc C) Phi, read column by column: with y = 0,
    u = 0 and a zero reference, one step maps the state z to (I - Lc C) Phi z exactly
    ([A5]-[A6] are linear).  In the scaled state (z1, L z2, L^2 z3), whose entries are O(1)."""
    scale = np.array([1.0, period, period**2])
    cols = []
    zero = np.zeros(1)
    for i in range(3):
        x = np.zeros(3)
        x[i] = 1.0
        ctrl.z1, ctrl.z2, ctrl.z3 = ([v] for v in x / scale)
        ctrl.step(zero, zero, zero, zero, zero)
        cols.append(np.array([ctrl.z1[0], ctrl.z2[0], ctrl.z3[0]]) * scale)
    return np.array(cols).T


@pytest.mark.parametrize("period", [1e-3, 1e-2])
@pytest.mark.parametrize("omega_o", [1.0, 30.0, 100.0, 500.0, 3000.0])
def test_the_discrete_esos_three_poles_are_at_exp_minus_omega_o_L(omega_o, period):
    """Both error matrices, (I - Lc C) Phi (of z, read from the law) and Phi (I - Lc C) (of
    the prediction), have the triple eigenvalue beta = exp(-omega_o L), inside the unit circle
    at every omega_o (up to omega_o L = 30 here, where forward Euler's would be far outside).

    Two checks.  (A - beta I)^3 = 0, to 1e-12 (entries O(1) in the scaled state; a few dozen
    roundings of 1e-16): by Cayley-Hamilton every eigenvalue is then beta.  And numpy's
    eigenvalues within 1e-4 of beta: a triple defective eigenvalue moves by about eps^(1/3)
    under a perturbation eps of the matrix, (1e-15)^(1/3) = 1e-5.  A - beta I is not 0 (a
    Jordan block: three poles at one place, not a scaled identity)."""
    beta = math.exp(-omega_o * period)
    ctrl = law(omega_o=omega_o, period=period)
    post = observer_matrix(ctrl, period)
    s = np.array([1.0, period, period**2])
    phi = np.array([[1.0, 1.0, 0.5], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])  # scaled Phi
    lc = np.array(adrc.eso_gains(omega_o, period)) * s  # scaled Lc
    i_lc = np.eye(3) - np.outer(lc, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(post, i_lc @ phi, rtol=1e-12, atol=1e-13)  # the law uses [A8]
    for a in (post, phi @ i_lc):
        d = a - beta * np.eye(3)
        assert np.abs(np.linalg.matrix_power(d, 3)).max() < 1e-12
        assert np.abs(d).max() > 1e-3
        assert np.abs(np.linalg.eigvals(a) - beta).max() < 1e-4
    assert beta < 1.0


def test_deadbeat_gains_in_closed_form():
    """omega_o = inf: beta = 0, Lc = [1, 3/(2L), 1/L^2] ([A8]), and (I - Lc C) Phi is
    nilpotent, exactly: its cube is the zero matrix (the entries are small integers and
    halves, exact in binary)."""
    assert adrc.eso_gains(math.inf, L) == (1.0, 1.5 / L, 1.0 / L**2)
    a = observer_matrix(law(omega_o=math.inf), L)
    assert (np.linalg.matrix_power(a, 3) == 0.0).all() and (a != 0.0).any()


def double_integrator(b, d, m_bar=0.5, omega_o=100.0, T=5.0, amplitude=0.5, move=1.0):
    """qdd = b u + d under adrc, simulated exactly: with u held over each period (ZOH) and d
    constant, q and qd advance by q += L qd + L^2/2 a, qd += L a, a = b u + d.  The reference
    is a rest-to-rest quintic 0 -> amplitude over ``move`` s, then held.  The tracking errors
    q_d - q at the samples, z3, and the last torque."""
    ctrl = law(m_bar=m_bar, omega_o=omega_o)
    ctrl.reset(np.zeros(1), np.zeros(1))
    q = v = 0.0
    tau = None
    errors, z3 = [], []
    for k in range(round(T / L)):
        s = min(k * L / move, 1.0)
        ref = amplitude * np.array(
            [
                10 * s**3 - 15 * s**4 + 6 * s**5,
                (30 * s**2 - 60 * s**3 + 30 * s**4) / move,
                (60 * s - 180 * s**2 + 120 * s**3) / move**2,
            ]
        )
        tau = ctrl.step(np.array([q]), *(ref[i : i + 1] for i in range(3)), tau)
        errors.append(ref[0] - q)
        z3.append(ctrl.z3[0])
        a = b * tau[0] + d
        q, v = q + L * v + 0.5 * L * L * a, v + L * a
    return np.array(errors), np.array(z3), float(tau[0])


@pytest.mark.parametrize("ratio", [1.0, 0.5, 2.0])
def test_on_a_double_integrator_z3_finds_the_disturbance_and_the_error_vanishes(ratio):
    """b = ratio b0, d = 5 rad/s^2, the default omega_o = 10 sqrt(K_P).  At rest with e = 0 the
    torque must hold d: u = -d/b, so f = d + (b - b0) u = d b0 / b, which z3 must find (d
    itself when b = b0; with b != b0 the mismatch (b - b0) u is part of f, and the estimate
    -z3/b0 = u is right).  The loop is linear and time-invariant after the move (t >= 1 s);
    its slowest mode decays at 9.4 1/s (b = b0), 6.6 1/s (b0/2) and 8.0 1/s (2 b0) (the
    5-state loop's spectral radius is exp(-rate L)), so over the last 0.5 s, 3.5 s after the
    move, a transient of 1e-2 rad has decayed by exp(-6.6 x 3.5) = 1e-10 to 1e-12 rad:
    |e| < 1e-9 rad and |z3 - f| < 1e-8 f leave margin for that and the round-off.  While it
    moves, |e| stays below 2e-2 rad (measured 6e-3, 1.2e-2 and 4e-3)."""
    b0, d = 2.0, 5.0
    e, z3, tau = double_integrator(ratio * b0, d, m_bar=1.0 / b0)
    f = d / ratio
    tail = slice(-500, None)
    assert np.abs(e[tail]).max() < 1e-9
    assert np.abs(z3[tail] - f).max() < 1e-8 * f
    assert tau == pytest.approx(-d / (ratio * b0), rel=1e-8)
    assert np.abs(e).max() < 2e-2 and np.abs(e).max() > 1e-3  # it did have to work


def test_a_slow_observer_for_a_much_smaller_input_gain_is_unstable():
    """The limit the module docstring states: b = b0 / 16.5 (M = 16.5 M_bar, the paper
    scenarios' largest ratio) needs omega_o > 214 rad/s on the isolated joint at K_P = 100,
    K_D = 20, L = 1 ms; at 100 rad/s the loop's spectral radius is 1.0007 and the error grows
    (past 0.1 rad here), at 1000 rad/s it converges as above."""
    b0, d = 2.0, 5.0
    slow, _, _ = double_integrator(b0 / 16.5, d, m_bar=1.0 / b0, omega_o=100.0, T=5.0)
    fast, _, _ = double_integrator(b0 / 16.5, d, m_bar=1.0 / b0, omega_o=1000.0, T=5.0)
    assert np.abs(slow[-1000:]).max() > 0.1
    assert np.abs(fast[-500:]).max() < 1e-6


def loop_radius(ratio, omega_o, b0=2.0):
    """The spectral radius of adrc in closed loop with qdd = b u (b = ratio b0), zero
    reference: the map of (q_k, qd_k, z_{k-1}, u_{k-1}) one period on, read column by column
    from the law's step and the exact ZOH plant (both linear)."""
    ctrl = law(m_bar=1.0 / b0, omega_o=omega_o)
    b, zero = ratio * b0, np.zeros(1)
    cols = []
    for i in range(6):
        q, v, z1, z2, z3, u = np.eye(6)[i]
        ctrl.z1, ctrl.z2, ctrl.z3 = [z1], [z2], [z3]
        tau = ctrl.step(np.array([q]), zero, zero, zero, np.array([u]))[0]
        a = b * tau
        cols.append([q + L * v + 0.5 * L * L * a, v + L * a, *ctrl.z1, *ctrl.z2, *ctrl.z3, tau])
    return np.abs(np.linalg.eigvals(np.array(cols).T)).max()


@pytest.mark.parametrize(
    ("omega_o", "stable", "unstable"),
    [(30.0, (0.23, 4.3), (0.21, 4.5)), (100.0, (0.12, 6.0), (0.10, 6.2))],
)
def test_the_isolated_joints_stability_range_is_the_docstrings(omega_o, stable, unstable):
    """The module docstring's ranges of b/b0 = M_bar/M: [0.22, 4.4] at 30 rad/s and
    [0.11, 6.1] at 100 rad/s, checked just inside and just outside each end (the radius is
    within 1e-3 of 1 there, far above round-off).  At b = b0 the separation principle holds:
    the loop's eigenvalues are the observer's beta and those of the sampled PD on the double
    integrator, [[1 - K_P L^2/2, L - K_D L^2/2], [-K_P L, 1 - K_D L]], whose nearly double
    pole (0.99068, a decay of 9.4 1/s) sets the radius; to 1e-7 (a near-double eigenvalue
    moves by about sqrt(eps) = 1e-8)."""
    for r in stable:
        assert loop_radius(r, omega_o) < 1.0, r
    for r in unstable:
        assert loop_radius(r, omega_o) > 1.0, r
    pd = np.array([[1 - K_P * L * L / 2, L - K_D * L * L / 2], [-K_P * L, 1 - K_D * L]])
    radius = np.abs(np.linalg.eigvals(pd)).max()
    assert loop_radius(1.0, omega_o) == pytest.approx(radius, abs=1e-7)
    assert radius == pytest.approx(math.exp(-9.36 * L), abs=1e-5)


def test_deadbeat_adrc_is_hsias_law_plus_the_stated_terms():
    """[A9]: with omega_o = inf, tau = tau_Hsia - (1 + K_D L/2)(u_{k-1} - u_{k-2})/2 -
    M_bar K_D (L/2) qdd_{t-L}, tau_Hsia = TDEController with beta = 0 (Hsia's (31)) on the
    same open-loop sequence, u the applied torques (tau0 = 0 before the start), and
    n_hat = -M_bar z3 = (u_{k-1} + u_{k-2})/2 - M_bar qdd_{t-L}, from the first sample on (the
    start-up state is the observer's fixed point for the padded history).  Round-off: z3 is
    built from innovations times 1/L^2 = 1e6, as qdd_{t-L} is, so both carry errors of a few
    ulp of M_bar max|y| / L^2 (8e4 N m on joint 1; measured 1.7e-11 N m, 1 ulp of it; the
    torques themselves reach 160 N m); held to 1e-14 of it, 50 ulp.  The error does not
    accumulate: the deadbeat observer forgets its state in three samples."""
    seq = sequence(K=2000, seed=11)
    m = shared_gains()["m_bar"]
    ctrl = adrc.Law(2, L, m_bar=m, k_p=K_P, k_d=K_D, omega_o=math.inf)
    got, logs = run(ctrl, seq, ["n_hat", "correction"])
    hsia = TDEController(Gains(m, np.full(2, K_P), np.full(2, K_D), np.zeros(2), np.ones(2), L))
    want, tde = run(hsia, seq, ["n_hat"])
    y, tau = seq[0], seq[4]
    u1 = np.vstack([np.zeros((1, 2)), tau[:-1]])  # u_{k-1}: tau0 = 0 at k = 0
    u2 = np.vstack([np.zeros((2, 2)), tau[:-2]])  # u_{k-2}
    yp = np.vstack([y[:1], y[:1], y])  # y_{-2} = y_{-1} = y_0
    qdd = (yp[2:] - 2.0 * yp[1:-1] + yp[:-2]) / L**2  # (14)
    assert np.array_equal(tde["n_hat"], u1 - m * qdd)  # Hsia's estimate, the same qdd
    closed_form = want - (1.0 + K_D * L / 2.0) * (u1 - u2) / 2.0 - m * K_D * (L / 2.0) * qdd
    tol = 1e-14 * m * np.abs(y).max(axis=0) / L**2
    assert (np.abs(got - closed_form) < tol).all()
    assert (np.abs(logs["n_hat"] - ((u1 + u2) / 2.0 - m * qdd)) < tol).all()
    assert (logs["correction"] == 0.0).all()
    assert np.abs(got - want).max() > 1.0  # the terms of [A9] are not negligible: 13 N m here


@pytest.mark.parametrize("omega_o", [100.0, math.inf])
def test_the_first_torque_is_tau0_plus_the_pd_as_the_tde_laws_give(omega_o):
    """At the first sample (y = y0, the arm at rest before it, held by tau0 != 0): adrc's
    torque is tau0 + M_bar u_0 (the observer starts at its fixed point, so no kick), which is
    Hsia's first torque.  Equal to 1e-12 relative: the same terms, another order."""
    y, q_d, qd_d, qdd_d, _ = sequence(K=1)
    m = shared_gains()["m_bar"]
    tau0 = np.array([3.0, -7.0])
    a = adrc.Law(2, L, m_bar=m, k_p=K_P, k_d=K_D, omega_o=omega_o)
    h = TDEController(Gains(m, np.full(2, K_P), np.full(2, K_D), np.zeros(2), np.ones(2), L))
    for c in (a, h):
        c.reset(y[0], tau0)
    got = a.step(y[0], q_d[0], qd_d[0], qdd_d[0], None)
    want = h.step(y[0], q_d[0], qd_d[0], qdd_d[0], None)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(a.n_hat, tau0, rtol=1e-15)


def test_default_omega_o_is_ten_omega_c_and_infinity_is_accepted():
    shared = {k: v for k, v in shared_gains().items() if k in adrc.SHARED}
    kw = adrc.resolve(2, shared, {})
    np.testing.assert_array_equal(kw["omega_o"], [100.0, 100.0])
    assert set(kw) == {"m_bar", "k_p", "k_d", "omega_o"}
    own = spec.check(adrc.GAINS, 2, {"omega_o": math.inf})
    assert (adrc.resolve(2, shared, own)["omega_o"] == math.inf).all()


def rms(result):
    """RMS of q_d - q over the trajectory (t >= 0), rad, per joint: compare's figure."""
    err = (result.q_des - result.q)[result.t >= 0.0]
    return np.sqrt(np.mean(err**2, axis=0))


def test_adrc_tracks_puma():
    """puma at the paper's gains (M_bar, K_P = 100, K_D = 20), 20 s.  Measured (1e-3 deg):
    adrc at the default omega_o = 100 rad/s 169, 602, 1280; at 1000 rad/s 14.4, 41.2, 68.2; at
    omega_o = inf (deadbeat, [A9]) 6.71, 19.5, 32.0; Hsia's (31) 4.50, 13.2, 21.6; tsm 1.18,
    1.19, 1.21.  Held: the default below 2x its measured figure (a law without the
    disturbance estimate, a PD on M_bar, leaves 0.5 rad); a faster observer 5x better (the
    mechanism of the docstring: a lag 3 M / (M_bar omega_o)); deadbeat adrc within 2x of
    Hsia's law and not better (the O(L) terms of [A9] cost 1.5x here)."""
    sc = load_scenario("puma")
    deg = math.degrees(1.0) * 1e3  # 1e-3 deg per rad
    at = {
        w: deg * rms(simulate(load_scenario("puma", {"control.adrc.omega_o": w}), "adrc"))
        for w in (1000.0, math.inf)
    }
    default = deg * rms(simulate(sc, "adrc"))
    hsia = deg * rms(simulate(sc, "hsia"))
    assert (default < 2.0 * np.array([169.0, 602.0, 1280.0])).all(), default
    assert (at[1000.0] < default / 5.0).all(), (at, default)
    assert (at[math.inf] < 2.0 * hsia).all() and (at[math.inf] > hsia).all(), (at, hsia)
