"""Timing: the actuator delay (`[actuator] delay`) and the sensor latency (`[sensor] latency`)
against the discrete linear closed loop of Hsia's TDE controller on a frictionless rotor.

The linear model is written here from the stated semantics, not from the simulator:

- control instants t_k = k L; sensor y_k = q(t_k - latency) = q_{k-p} (latency = p L), the
  start pose q_0 before t = 0;
- controller (``hsia``, eq. (13) with beta = 0), per joint,
  tau_k = tau_{k-1} - M_bar (y_k - 2 y_{k-1} + y_{k-2}) / L^2
          + M_bar (qdd_d + K_D (qd_d - (y_k - y_{k-1}) / L) + K_P (q_d - y_k)),
  with y_{-1} = y_{-2} = y_0 and tau_{-1} = 0 (tau_{k-1} its own last output);
- actuator delay d = m L + f (0 <= f < L): the plant feels tau_{k-m-1} over [t_k, t_k + f)
  and tau_{k-m} over [t_k + f, t_{k+1}), tau_j = 0 for j < 0;
- plant I qdd = tau_felt, integrated exactly (piecewise-constant acceleration).

The ``test_linear_*`` tests check that model alone (closed forms, the transfer-function
characteristic polynomial, the shape of the stable set); the ``test_sim_*`` tests run the
simulator against it: bounded at 0.95 M*, growing at 1.05 M* (M* the largest stable M_bar),
and q(t_k) equal to the model's recursion to 1e-9 rad at 0.5 M*.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

L = 1e-3  # control.period, s
K_P, K_D = 100.0, 20.0  # control.k_p (1/s^2), control.k_d (1/s)
PLANT_STEP = 1e-4  # divides L, and puts the switch of a delay of L/2 on a step boundary
DURATION = 5.0  # s: long enough that 1.05 M* grows past report.divergence_error (below)
AMPLITUDE, REF_PERIOD = 0.01, 1.0  # the decaying sine, rad and s

# (delay / L, latency / L): the four delays of the issue, and a latency case.  latency = L with
# delay 0 has the characteristic polynomial of delay = L (the loop's delays commute,
# test_linear_latency_and_delay_commute), so its M* is that of delay L: it is in the
# linear-exactness test, where its forced response differs; latency L with delay L/2
# (M* distinct from all four) is in the stability test.
STABILITY_CASES = [(0.0, 0), (0.5, 0), (1.0, 0), (2.0, 0), (0.5, 1)]
EXACT_CASES = [(0.0, 0), (0.5, 0), (1.0, 0), (2.0, 0), (0.0, 1), (0.5, 1)]


def case_id(case) -> str:
    return f"delay{case[0]:g}L-latency{case[1]:g}L"


# ---------------------------------------------------------------------------------------
# The linear model


def timing(period: float, delay: float, latency: float) -> tuple[int, float, int]:
    """(m, f, p): delay = m L + f with 0 <= f < L, latency = p L."""
    assert 0.0 <= delay <= 2 * period * (1 + 1e-12), delay
    m = int(math.floor(delay / period + 1e-9))
    f = max(delay - m * period, 0.0)
    if f < 1e-9 * period:
        f = 0.0
    p = int(round(latency / period))
    assert abs(latency - p * period) <= 1e-9 * period, "latency: whole periods"
    return m, f, p


def closed_loop(I, k_p, k_d, period, delay, latency, m_bar):
    """The closed loop x_{k+1} = A x_k + B r_k, r_k = (q_d, qd_d, qdd_d)(t_k).

    x_k = (q_k, v_k, q_{k-1} .. q_{k-p-2}, tau_{k-1} .. tau_{k-m-1}): the plant at t_k, the
    past positions the sensor and the controller's differences reach back to, and the past
    torques the actuator and the controller's tau_{k-1} need.  Returns (A, B, c, d) with
    tau_k = c x_k + d r_k.
    """
    m, f, p = timing(period, delay, latency)
    g = period - f
    n_past_q, n_past_tau = p + 2, m + 1
    n = 2 + n_past_q + n_past_tau
    Q, V = 0, 1
    past_q = [2 + i for i in range(n_past_q)]  # q_{k-1-i}
    past_tau = [2 + n_past_q + j for j in range(n_past_tau)]  # tau_{k-1-j}

    def q_lag(lag):  # the state index of q_{k-lag}
        return Q if lag == 0 else past_q[lag - 1]

    # tau_k = c x_k + d r_k
    y0, y1, y2 = q_lag(p), q_lag(p + 1), q_lag(p + 2)  # y_k, y_{k-1}, y_{k-2}
    c = np.zeros(n)
    c[past_tau[0]] += 1.0
    c[y0] -= m_bar * (1.0 / period**2 + k_d / period + k_p)
    c[y1] -= m_bar * (-2.0 / period**2 - k_d / period)
    c[y2] -= m_bar / period**2
    d = m_bar * np.array([k_p, k_d, 1.0])

    def tau_lag(lag):  # (row, input row) of tau_{k-lag}
        if lag == 0:
            return c, d
        row = np.zeros(n)
        row[past_tau[lag - 1]] = 1.0
        return row, np.zeros(3)

    (ta, ta_r), (tb, tb_r) = tau_lag(m + 1), tau_lag(m)  # felt before / after t_k + f
    A, B = np.zeros((n, n)), np.zeros((n, 3))
    # q_{k+1} = q + L v + (f^2/2 + f g) a + g^2/2 b,  v_{k+1} = v + f a + g b,  a, b = tau / I
    wq_a, wq_b = (f * f / 2 + f * g) / I, g * g / (2 * I)
    A[Q, Q], A[Q, V] = 1.0, period
    A[Q] += wq_a * ta + wq_b * tb
    B[Q] += wq_a * ta_r + wq_b * tb_r
    A[V, V] = 1.0
    A[V] += (f / I) * ta + (g / I) * tb
    B[V] += (f / I) * ta_r + (g / I) * tb_r
    A[past_q[0], Q] = 1.0
    for i in range(1, n_past_q):
        A[past_q[i], past_q[i - 1]] = 1.0
    A[past_tau[0]], B[past_tau[0]] = c, d
    for j in range(1, n_past_tau):
        A[past_tau[j], past_tau[j - 1]] = 1.0
    return A, B, c, d


def initial_state(period, delay, latency, q0: float) -> np.ndarray:
    """x_0: at rest at q0 since forever, no torque (every past q is q0, every past tau 0)."""
    m, _, p = timing(period, delay, latency)
    return np.r_[q0, 0.0, np.full(p + 2, q0), np.zeros(m + 1)]


def characteristic_polynomial(I, k_p, k_d, period, delay, latency, m_bar) -> np.ndarray:
    """The closed loop's characteristic polynomial from the transfer functions, monic.

    Plant (from t_k to t_{k+1}, torques tau_{k-m-1} for f, tau_{k-m} for g = L - f):
        I (z - 1)^2 z^{m+1} q = N(z) tau,  N = L (f + g z) + (f^2/2 + f g + g^2/2 z) (z - 1).
    Controller, y = z^{-p} q, times z^{p+2}:
        (z - 1) z^{p+1} tau = -M_bar C(z) q + (reference),
        C = (z - 1)^2 / L^2 + K_D (z - 1) z / L + K_P z^2.
    Closed loop: (z - 1)^3 z^{m+p+2} + (M_bar / I) N(z) C(z) = 0.
    """
    m, f, p = timing(period, delay, latency)
    g = period - f
    N = np.array(
        [g * g / 2, period * g + f * f / 2 + f * g - g * g / 2, period * f - f * f / 2 - f * g]
    )
    C = (
        np.polymul([1.0, -1.0], [1.0, -1.0]) / period**2
        + k_d * np.array([1.0, -1.0, 0.0]) / period
        + k_p * np.array([1.0, 0.0, 0.0])
    )
    lead = np.polymul(np.poly([1.0, 1.0, 1.0]), np.r_[1.0, np.zeros(m + p + 2)])
    return np.polyadd(lead, (m_bar / I) * np.polymul(N, C))


def spectral_radius(A) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def radius_without_free_mode(A) -> float:
    """With K_P = K_D = 0 the TDE loop only zeroes the acceleration: position and velocity are
    free, a double eigenvalue at 1 (a ramp q = q0 + v t).  The radius of the other ones."""
    quotient, remainder = np.polydiv(np.poly(A), np.poly([1.0, 1.0]))
    assert np.max(np.abs(remainder)) < 1e-8, remainder
    return float(np.max(np.abs(np.roots(quotient))))


def _bisect(stable, lo, hi) -> float:
    """The edge between stable(lo) and not stable(hi) (either order)."""
    s_lo = stable(lo)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if stable(mid) == s_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def stable_interval(I, k_p, k_d, period, delay, latency, radius=spectral_radius):
    """(M_lo, M*): the set of M_bar > 0 with radius < 1, checked by a scan over
    [1e-4 I, 4 I] to be one interval (assertion); M_lo = 0 when the bottom of the scan is
    stable.  The edges are refined by bisection."""

    def stable(mb):
        return radius(closed_loop(I, k_p, k_d, period, delay, latency, mb)[0]) < 1.0

    grid = I * np.geomspace(1e-4, 4.0, 600)
    flags = np.array([stable(mb) for mb in grid])
    inside = np.flatnonzero(flags)
    assert inside.size > 0, "no stable M_bar"
    first, last = inside[0], inside[-1]
    assert flags[first : last + 1].all(), "the stable M_bar are not one interval"
    assert last < grid.size - 1, "stable up to 4 I: no upper edge in the scan"
    m_star = _bisect(stable, grid[last], grid[last + 1])
    m_lo = 0.0 if first == 0 else _bisect(stable, grid[first - 1], grid[first])
    return m_lo, m_star


def largest_stable_m_bar(I, k_p, k_d, period, delay, latency, radius=spectral_radius) -> float:
    """M*: the supremum of the M_bar > 0 that make the closed loop stable (radius < 1)."""
    return stable_interval(I, k_p, k_d, period, delay, latency, radius)[1]


def spec_loop(I, k_p, k_d, period, delay, latency, m_bar, q0, q_d, qd_d, qdd_d):
    """The stated semantics stepped directly (no matrices): (q_k, y_k, tau_k), k = 0 .. K-1."""
    m, f, p = timing(period, delay, latency)
    g = period - f
    K = len(q_d)
    qs, ys, taus = np.empty(K), np.empty(K), np.empty(K)
    q, v = q0, 0.0

    def y(j):  # y_j = q_{j-p}; before t = 0 (and y_{-1}, y_{-2}) the start pose
        return qs[j - p] if j - p >= 0 else q0

    def tau_(j):
        return taus[j] if j >= 0 else 0.0

    for k in range(K):
        qs[k] = q
        ys[k] = y(k)
        e = q_d[k] - y(k)
        e_dot = qd_d[k] - (y(k) - y(k - 1)) / period
        taus[k] = (
            tau_(k - 1)
            - m_bar * (y(k) - 2 * y(k - 1) + y(k - 2)) / period**2
            + m_bar * (qdd_d[k] + k_d * e_dot + k_p * e)
        )
        for torque, span in ((tau_(k - m - 1), f), (tau_(k - m), g)):
            a = torque / I
            q, v = q + v * span + a * span * span / 2, v + a * span
    return qs, ys, taus


def decaying_sine(t):
    """The reference of `kind = "decaying_sine"`: A (1 - exp(-w t)) sin(w t) and derivatives."""
    w = 2 * np.pi / REF_PERIOD
    e, s, c = np.exp(-w * t), np.sin(w * t), np.cos(w * t)
    q = AMPLITUDE * (1 - e) * s
    qd = AMPLITUDE * w * (e * s + (1 - e) * c)
    qdd = AMPLITUDE * w * w * (2 * e * c - s)
    return q, qd, qdd


# ---------------------------------------------------------------------------------------
# The linear model alone


@pytest.mark.parametrize("case", [*EXACT_CASES, (0.25, 2), (1.7, 0)], ids=case_id)
@pytest.mark.parametrize("m_bar", [0.3, 1.4])
def test_linear_state_matrix_has_the_transfer_function_polynomial(case, m_bar):
    """The state matrix's characteristic polynomial is the one the transfer functions give
    (an independent derivation), so its spectrum is the closed loop's."""
    I = 1.3
    delay, latency = case[0] * L, case[1] * L
    A = closed_loop(I, K_P, K_D, L, delay, latency, m_bar)[0]
    expected = characteristic_polynomial(I, K_P, K_D, L, delay, latency, m_bar)
    got = np.poly(A)
    assert got.shape == expected.shape
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


@pytest.mark.parametrize("case", EXACT_CASES, ids=case_id)
def test_linear_recursion_is_the_stated_loop(case):
    """x_{k+1} = A x_k + B r_k reproduces the semantics stepped directly (spec_loop)."""
    I, q0 = 1.3, 0.02
    delay, latency = case[0] * L, case[1] * L
    m_bar = 0.5 * largest_stable_m_bar(I, K_P, K_D, L, delay, latency)
    t = L * np.arange(2001)
    r = np.stack(decaying_sine(t), axis=1)
    q, y, tau = spec_loop(I, K_P, K_D, L, delay, latency, m_bar, q0, *r.T)
    A, B, c, d = closed_loop(I, K_P, K_D, L, delay, latency, m_bar)
    x = initial_state(L, delay, latency, q0)
    q_lin, tau_lin = np.empty(len(t)), np.empty(len(t))
    for k in range(len(t)):
        q_lin[k], tau_lin[k] = x[0], c @ x + d @ r[k]
        x = A @ x + B @ r[k]
    assert np.max(np.abs(q_lin - q)) < 1e-13
    assert np.max(np.abs(tau_lin - tau)) < 1e-9
    p = case[1]
    assert np.array_equal(y[p:], q[: len(q) - p]) and np.all(y[:p] == q0)


@pytest.mark.parametrize(
    "delay_periods, bound",
    [
        (0.0, 2.0),  # Lemma 2: |1 - M_bar / I| < 1
        (0.5, 8.0 / 7.0),
        (1.0, 2.0 * math.tan(math.pi / 8)),  # 2 (sqrt 2 - 1)
        (2.0, 2.0 * math.tan(math.pi / 12)),  # 2 (2 - sqrt 3)
    ],
)
def test_linear_tde_alone_closed_forms(delay_periods, bound):
    """K_P = K_D = 0: the loop is (z - 1)^2 (free position and velocity) times the TDE loop.

    Delay 0: A's polynomial is z (z - 1)^2 (z^2 + (a - 1) z + a), a = M_bar / 2I; by Jury,
    |a| < 1 and 1 +- (a - 1) + a > 0, stable iff 0 < M_bar < 2 I, exactly the paper's Lemma 2.
    Delay m L: z^{m+1} (z - 1) + a (z + 1) = 0 on |z| = 1 first at z = exp(i pi / 2(m+1)),
    a = tan(pi / 4(m+1)): M* = 2 I tan(pi / 4(m+1)).  Delay L/2: N = L^2/8 (z^2 + 6 z + 1),
    z^3 + (b - 1) z^2 + 6 b z + b with b = M_bar / 8I, Jury: stable iff b < 1/7, M* = 8 I / 7.
    """
    I = 1.7
    delay = delay_periods * L
    lo, m_star = stable_interval(I, 0.0, 0.0, L, delay, 0.0, radius_without_free_mode)
    assert lo == 0.0  # stable from the bottom of the scan: the stable set is (0, M*)
    assert m_star == pytest.approx(bound * I, rel=1e-7)
    if delay_periods == 0.0:
        for mb in (0.3 * I, 1.1 * I, 1.9 * I, 2.5 * I):
            a = mb / (2 * I)
            closed = np.polymul(np.poly([0.0, 1.0, 1.0]), [1.0, a - 1.0, a])
            assert np.allclose(np.poly(closed_loop(I, 0.0, 0.0, L, 0.0, 0.0, mb)[0]), closed)
            assert (radius_without_free_mode(closed_loop(I, 0, 0, L, 0, 0, mb)[0]) < 1) == (
                abs(1 - mb / I) < 1
            )


def test_linear_latency_and_delay_commute():
    """A latency of p L and a delay of p L put the same z^{-p} in the loop: one polynomial."""
    for mb in (0.2, 0.7, 1.5):
        a = characteristic_polynomial(1.0, K_P, K_D, L, L, 0.0, mb)
        b = characteristic_polynomial(1.0, K_P, K_D, L, 0.0, L, mb)
        assert np.array_equal(a, b)
        assert np.allclose(
            np.sort_complex(np.linalg.eigvals(closed_loop(1.0, K_P, K_D, L, L, 0.0, mb)[0])),
            np.sort_complex(np.linalg.eigvals(closed_loop(1.0, K_P, K_D, L, 0.0, L, mb)[0])),
            atol=1e-6,
        )
    m_delay = largest_stable_m_bar(1.0, K_P, K_D, L, L, 0.0)
    m_latency = largest_stable_m_bar(1.0, K_P, K_D, L, 0.0, L)
    assert m_latency == pytest.approx(m_delay, rel=1e-9)


def test_linear_stable_set_and_its_dependence_on_delay():
    """For K_P = 100, K_D = 20, L = 1 ms the stable M_bar are one interval (M_lo, M*), not
    (0, M*): below M_lo ~ I L K_P / K_D (the Routh bound of the continuous approximation
    I L s^3 + M_bar (s^2 + K_D s + K_P)) the TDE acts too slowly for the PD.  M* lies a few %
    below the K_P = K_D = 0 closed form and falls as the delay grows from 0 to 2 L."""
    I = 1.0
    tde_alone = {0.0: 2.0, 0.5: 8.0 / 7.0, 1.0: 2 * math.tan(math.pi / 8)}
    tde_alone[2.0] = 2 * math.tan(math.pi / 12)
    stars = {}
    for delay_periods, bound in tde_alone.items():
        lo, m_star = stable_interval(I, K_P, K_D, L, delay_periods * L, 0.0)
        assert lo == pytest.approx(I * L * K_P / K_D, rel=0.1)
        assert 0.95 * bound * I < m_star < bound * I
        stars[delay_periods] = m_star
    assert stars[0.0] > stars[0.5] > stars[1.0] > stars[2.0]
    fine = [largest_stable_m_bar(I, K_P, K_D, L, x * L, 0.0) for x in np.linspace(0, 2, 21)]
    assert np.all(np.diff(fine) < 0)
    # the latency case of the stability test is distinct from the four delays
    m_mixed = largest_stable_m_bar(I, K_P, K_D, L, 0.5 * L, L)
    assert stars[1.0] > m_mixed > stars[2.0]
    assert min(abs(m_mixed / s - 1) for s in stars.values()) > 0.1
    # M* scales with I
    assert largest_stable_m_bar(2.5, K_P, K_D, L, L, 0.0) == pytest.approx(
        2.5 * stars[1.0], rel=0.01
    )


def test_linear_duration_makes_growth_large():
    """At 1.05 M* the model grows by more than 10^6 from the first to the last second of the
    run (at 0.95 M* it decays): the error then passes report.divergence_error = 1e6 rad from
    ~1e-5 rad, so the simulation's growth is unmistakable (or it stops as diverged)."""
    for delay_periods, latency_periods in STABILITY_CASES:
        delay, latency = delay_periods * L, latency_periods * L
        m_star = largest_stable_m_bar(1.0, K_P, K_D, L, delay, latency)
        above = spectral_radius(closed_loop(1.0, K_P, K_D, L, delay, latency, 1.05 * m_star)[0])
        below = spectral_radius(closed_loop(1.0, K_P, K_D, L, delay, latency, 0.95 * m_star)[0])
        assert above ** ((DURATION - 1.0) / L) > 1e6
        assert below < 1.0


# ---------------------------------------------------------------------------------------
# The simulator against the model (needs `[actuator] delay` and `[sensor] latency`)


def write_scenario(folder, delay_periods, latency_periods, m_bar):
    """A scenario file for one case, extending nothing; loaded."""
    from tdetsm_cli.scenario.scenarios import load_scenario

    def num(x) -> str:  # a TOML float (a NumPy scalar's repr is not one)
        return repr(float(x))

    latency = f"latency = {num(latency_periods * L)}\n" if latency_periods else ""
    name = f"timing-{delay_periods:g}-{latency_periods:g}-{m_bar:.6g}".replace(".", "_")
    path = folder / f"{name}.toml"
    path.write_text(
        f"""\
[robot]
urdf = "single_arm"
gravity = 0.0

[friction]
viscous = 0.0
coulomb = 0.0
static = 0.0

[sensor]
noise = "none"
{latency}
[actuator]
torque_limit = "none"
delay = {num(delay_periods * L)}

[control]
period = {num(L)}
k_p = {num(K_P)}
k_d = {num(K_D)}
m_bar = {num(m_bar)}
controllers = ["hsia"]

[plant]
step = {num(PLANT_STEP)}

[startup]
hold = 0.0

[trajectory]
kind = "decaying_sine"
amplitude = {num(AMPLITUDE)}
period = {num(REF_PERIOD)}

[run]
duration = {num(DURATION)}

[report]
divergence_error = 1e6
"""
    )
    return load_scenario(path)


def arm_inertia(sc) -> float:
    """The joint inertia the plant uses, from its Pinocchio model (constant for one joint)."""
    import pinocchio as pin

    model = sc.robot.model
    q0 = np.array(sc.trajectory.start, dtype=float)
    return float(pin.crba(model, model.createData(), q0)[0, 0])


def case_m_star(folder, case) -> float:
    probe = write_scenario(folder, case[0], case[1], 1.0)
    I = arm_inertia(probe)
    return largest_stable_m_bar(I, K_P, K_D, L, case[0] * L, case[1] * L)


def error_growth(res) -> float:
    """max |q_d - q| over the last second over that of the first second."""
    e = np.abs(res.q_des[:, 0] - res.q[:, 0])
    first = e[(res.t >= 0.0) & (res.t < 1.0 - 1e-9)].max()
    last = e[res.t >= res.t[-1] - 1.0 - 1e-9].max()
    return float(last / first)


@pytest.mark.parametrize("case", STABILITY_CASES, ids=case_id)
def test_sim_bounded_below_and_growing_above_m_star(tmp_path, case):
    """The simulator's largest stable M_bar is the linear model's M* within 5 %.

    Bounded at 0.95 M*: the run ends normally, the error of the last second is at most twice
    that of the first second (it is ~3e-5 rad, 1e-4 with a latency, both) and below 1e-3 rad.
    Growing at 1.05 M*: the run stops with SimulationDiverged (the error passes 1e6 rad; the
    model predicts > 10^6 growth per 4 s, test_linear_duration_makes_growth_large), or the
    error of the last second is more than 1000 times that of the first.
    """
    from tdetsm_cli.errors import SimulationDiverged
    from tdetsm_cli.loop.engines import simulate

    m_star = case_m_star(tmp_path, case)

    res = simulate(write_scenario(tmp_path, case[0], case[1], 0.95 * m_star), "hsia")
    assert np.all(np.isfinite(res.q))
    assert error_growth(res) <= 2.0
    assert np.max(np.abs(res.q_des - res.q)) < 1e-3

    try:
        res = simulate(write_scenario(tmp_path, case[0], case[1], 1.05 * m_star), "hsia")
    except SimulationDiverged:
        return  # grew past report.divergence_error
    assert error_growth(res) > 1e3


@pytest.mark.parametrize("case", EXACT_CASES, ids=case_id)
def test_sim_matches_the_model_step_by_step(tmp_path, case):
    """At 0.5 M* the simulated q(t_k), y_k and tau_k are the stated loop's, driven by the
    simulator's own sampled reference: RK4 is exact for the piecewise-constant torque (the
    switch at t_k + L/2 falls on a plant step), so this pins the delay and latency semantics
    (which torque is felt when, which sample is seen) to 1e-9 rad."""
    from tdetsm_cli.loop.engines import simulate

    m_star = case_m_star(tmp_path, case)
    sc = write_scenario(tmp_path, case[0], case[1], 0.5 * m_star)
    I = arm_inertia(sc)
    res = simulate(sc, "hsia")
    n_samples = res.t.shape[0]
    assert n_samples == int(round(DURATION / L)) + 1
    assert np.allclose(res.t, L * np.arange(n_samples), rtol=0, atol=1e-12)  # t_0 = 0, no hold
    q0 = float(sc.trajectory.start[0])
    q, y, tau = spec_loop(
        I,
        K_P,
        K_D,
        L,
        case[0] * L,
        case[1] * L,
        0.5 * m_star,
        q0,
        res.q_des[:, 0],
        res.qd_des[:, 0],
        res.qdd_des[:, 0],
    )
    assert np.max(np.abs(res.q[:, 0] - q)) < 1e-9
    assert np.max(np.abs(res.y[:, 0] - y)) < 1e-9
    assert np.max(np.abs(res.tau_cmd[:, 0] - tau)) < 1e-6 * max(1.0, np.max(np.abs(tau)))
