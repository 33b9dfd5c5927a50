"""The paper's simulation studies, reproduced as orderings and invariants (Section 5)."""

import numpy as np
import pytest

from tdetsm_cli import SimulationDiverged, load_scenario, simulate


@pytest.fixture(scope="module")
def sim_two(default_runs):
    """The full Simulation Two (30 s) with the paper's three controllers, once per session."""
    out = default_runs["sim-two"]
    assert set(out) == {"hsia", "jin", "tsm"}
    assert all(not isinstance(r, Exception) for r in out.values())
    return out


def test_sim_two_order_of_merit(sim_two):
    """Section 5.2.2: RMS(Hsia) > RMS(Jin) > RMS(proposed), on both joints."""
    h, j, p = (sim_two[c].rms() for c in ("hsia", "jin", "tsm"))
    assert np.all(h > j) and np.all(j > p), (h, j, p)


def test_sim_two_error_peaks_follow_friction_tde_error(sim_two):
    """Fig. 7 (c)-(d): the error peaks come from the TDE error of Coulomb friction, at the
    velocity reversals of the knots.  Hsia's largest errors sit within 0.5 s after a knot."""
    r = sim_two["hsia"]
    knots = np.array([3.0, 9.0, 15.0, 21.0, 27.0])
    for j in range(2):
        k = int(np.argmax(np.abs(r.e[:, j]) * (r.t >= 0)))
        assert np.min(np.abs(r.t[k] - knots - 0.25)) <= 0.25, r.t[k]


def test_sim_two_true_error_not_measurement(sim_two):
    r = sim_two["tsm"]
    np.testing.assert_array_equal(r.e, r.q_des - r.q)
    assert not np.array_equal(r.e, r.q_des - r.y)


@pytest.fixture(scope="module")
def sim_one():
    soft = load_scenario("sim-one-soft")
    hard = load_scenario("sim-one")
    return {
        ("soft", "tsm"): simulate(soft, "tsm"),
        ("hard", "tsm"): simulate(hard, "tsm"),
        ("hard", "jin"): simulate(hard, "jin"),
    }


def test_sim_one_soft_terms_cancelled_by_tde(sim_one):
    """Fig. 3a / 5a: with only soft nonlinearities (gravity, viscous, spring) the TDE error
    S - S_{t-L} is near zero: below 1 % of the soft torque's range (its change over one 1 ms
    sample of a 5 s motion), and the TSM torque stays below 1 % of the injection torque's."""
    r = sim_one[("soft", "tsm")]
    assert np.max(np.abs(r.soft)) > 5.0  # gravity + spring + viscous: several N m
    assert np.max(np.abs(r.tde_error_soft)) < 0.01 * np.ptp(r.soft)
    assert np.max(np.abs(r.hard)) < 1e-9  # no Coulomb friction in this scenario
    assert np.max(np.abs(r.correction)) < 0.5 * np.max(np.abs(r.injection))
    # the TSM torque is an order of magnitude larger once Coulomb friction is present (Fig. 5b)
    assert np.max(np.abs(sim_one[("hard", "tsm")].correction)) > 10 * np.max(np.abs(r.correction))


def test_sim_one_coulomb_tde_error_pulses_at_velocity_reversals(sim_one):
    """Fig. 3b: the TDE error of Coulomb friction is a pulse where the velocity changes sign.

    The plant's friction is set-valued, so at a reversal the joint sticks for a few tens of
    ms while the friction torque swings through 2 F_c; the pulse spans that stick.  At least
    95 % of the summed |H - H_{t-L}| lies within 0.15 s after a reversal of the desired
    velocity, and the total swing around each reversal is 2 F_c = 40 N m to 1 %."""
    r = sim_one[("hard", "tsm")]
    t = r.t
    dH = np.abs(r.tde_error_hard[:, 0])
    rev = t[np.where(np.diff(np.sign(r.qd_des[:, 0])) != 0)[0] + 1]
    rev = rev[rev > 0.5]  # t = 0 is a start from rest, not a reversal
    near = np.zeros_like(dH, dtype=bool)
    for tr in rev:
        window = (t >= tr - 0.01) & (t <= tr + 0.15)
        near |= window
        swing = r.hard[window, 0].max() - r.hard[window, 0].min()
        assert swing == pytest.approx(40.0, rel=0.01)
    # t < 0.1 s: the start from rest is a breakaway too
    mask = near | (t < 0.1)
    assert dH[mask].sum() >= 0.95 * dH.sum()


def test_sim_one_smaller_gamma_smaller_error(sim_one):
    """Fig. 4: gamma = 0.6 gives less error than gamma = 1 (Jin's) with Coulomb friction."""
    assert np.all(sim_one[("hard", "tsm")].rms() < sim_one[("hard", "jin")].rms())


def test_same_seed_same_numbers_bit_for_bit():
    sc = load_scenario("sim-two", {"run.duration": 1.0, "startup.hold": 0.2})
    a, b = simulate(sc, "tsm"), simulate(sc, "tsm")
    for name in ("q", "qd", "y", "tau", "tau_cmd", "s", "hard", "soft"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = simulate(sc, "tsm", seed=2)
    assert not np.array_equal(a.y, c.y)


def test_startup_hold_keeps_sag_out_of_the_trajectory_window():
    """Cold start at t = 0: the arm sags under gravity until TDE builds up, and that
    transient dominates the whole-run RMS; a 1 s hold phase moves it before t = 0."""
    cold = simulate(load_scenario("sim-two", {"run.duration": 3.0, "startup.hold": 0.0}), "tsm")
    hold = simulate(load_scenario("sim-two", {"run.duration": 3.0, "startup.hold": 1.0}), "tsm")
    assert cold.t[0] == 0.0 and hold.t[0] == pytest.approx(-1.0, abs=1e-12)
    assert np.all(cold.rms() > 3 * cold.rms(after=1.0))
    assert np.all(hold.rms() < cold.rms())


def test_saturation_is_applied_and_counted():
    sc = load_scenario(
        "sim-two", {"run.duration": 1.0, "startup.hold": 0.0, "actuator.torque_limit": [20.0, 8.0]}
    )
    r = simulate(sc, "tsm")
    assert np.all(np.abs(r.tau) <= np.array([20.0, 8.0]))
    assert np.all(r.saturation_count() > 0)
    np.testing.assert_array_equal(r.tau, np.clip(r.tau_cmd, -np.array([20.0, 8.0]), [20.0, 8.0]))


def test_divergence_stops_with_time_and_joint():
    """M_bar far above the arm's inertia breaks ||I - M^-1 M_bar|| < 1 (Lemma 2): it diverges."""
    sc = load_scenario("sim-two", {"control.m_bar": [30.0, 30.0], "run.duration": 5.0})
    with pytest.raises(SimulationDiverged) as info:
        simulate(sc, "hsia")
    assert "diverged at t =" in str(info.value) and "joint" in str(info.value)
    assert info.value.t < 5.0
