"""Slotine and Li's adaptive baseline (baselines/slotine_li.py): the regressor by polarization
against Pinocchio's dynamics, the limiting case without adaptation, the discrete update, and
on puma that adaptation helps and the error converges."""

import inspect

import numpy as np
import pinocchio as pin
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.control import registry
from tdetsm_cli.control.baselines import BASELINES, slotine_li
from tdetsm_cli.control.baselines.slotine_li import SlotineLi
from tdetsm_cli.errors import ScenarioError
from tdetsm_cli.model.robots import load_robot, mass_matrix

# puma without friction or sensor error (noise off, an unquantized encoder); the actuator's
# torque limit and the paper's gains (M_bar, K_P = 100, K_D = 20) stay
# frictionless and noiseless, the friction columns off (puma.toml turns them on for the league)
CLEAN = {
    "friction.scale": 0.0,
    "sensor.noise": "none",
    "sensor.counts_per_rev": 0,
    "control.slotine-li.friction": 0,
}
RTOL = 1e-9  # relative to the largest entry of the reference torque; measured 1e-16 to 7e-16
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _law(sc, **own) -> SlotineLi:
    g = sc.gains
    return SlotineLi(
        sc.n, g.period, g.m_bar, g.k_p, g.k_d, sc.robot.urdf,
        np.array(sc.robot.model.armature), -float(sc.robot.model.gravity.linear[2]),
        lock=sc.robot.locked, **own,
    )  # fmt: skip


@pytest.fixture(scope="module")
def clean():
    return load_scenario("puma", overrides=CLEAN)


def test_registered_as_the_second_model_based_baseline():
    assert BASELINES["slotine-li"] is slotine_li and registry.family("slotine-li") == "model-based"
    assert registry.LABELS["slotine-li"] == "Slotine-Li adaptive (model-based)"
    assert slotine_li.SHARED == ("m_bar", "k_p", "k_d")
    assert [g.name for g in slotine_li.GAINS] == [
        "adapt",
        "model_error",
        "friction",
        "friction_width",
    ]
    assert [g.name for g in registry.free_gains("slotine-li")] == ["adapt", "friction_width"]
    assert slotine_li.GAINS[0].search == ("log", 0.1, 1e4)


def _reference(model, data, q, v, qdot_r, qddot_r):
    """M qddot_r + C(q, v) qdot_r + g from crba, computeCoriolisMatrix and gravity, armature
    included in M (crba adds it)."""
    M = mass_matrix(model, data, q)
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    return M @ qddot_r + C @ qdot_r + g


@pytest.mark.parametrize(
    "robot, lock", [("puma3", ()), ("ur5", ()), ("panda", PANDA_FINGERS), ("panda", ())]
)
def test_the_regressor_by_polarization_is_the_passivity_based_dynamics(robot, lock):
    """On random q, v, qdot_r, qddot_r (velocities of order 1 to 3 rad/s: the identities are
    exact, not small-signal): the law's two-evaluation (P) and the five-evaluation form,
    times the URDF's parameters, plus armature qddot_r, equal M qddot_r + C(q, v) qdot_r + g
    computed from Pinocchio's crba, Coriolis matrix and gravity, to 1e-9 of the torque's
    largest entry (measured below 1e-15); and the rnea regressor leaves the armature out."""
    arm = load_robot(robot, validate=False, lock=lock)
    armature = np.linspace(0.1, 2.0, arm.model.nv)
    law = SlotineLi(
        arm.model.nv, 1e-3, 1.0, 100.0, 20.0, arm.urdf, armature, 9.81, lock=lock, adapt=0.0
    )
    model = arm.model.copy()
    model.armature = armature
    data = model.createData()
    pi = slotine_li.link_parameters(model)
    assert np.array_equal(pi, law.parameters_urdf) and pi.size == 10 * model.nv
    R = pin.computeJointTorqueRegressor
    rng = np.random.default_rng(7)
    z = np.zeros(model.nv)
    for _ in range(5):
        lo, hi = (
            np.maximum(model.lowerPositionLimit, -3.0),
            np.minimum(model.upperPositionLimit, 3.0),
        )
        q = rng.uniform(lo, hi)
        v, qdot_r, qddot_r = (rng.normal(0.0, s, model.nv) for s in (1.0, 3.0, 5.0))
        ref = _reference(model, data, q, v, qdot_r, qddot_r)
        scale = np.abs(ref).max()
        Y = law.regressor(q, v, qdot_r, qddot_r)
        assert Y.shape == (model.nv, 10 * model.nv)
        np.testing.assert_allclose(Y @ pi + armature * qddot_r, ref, rtol=0, atol=RTOL * scale)
        five = R(model, data, q, z, qddot_r).copy() + 0.5 * (
            R(model, data, q, v + qdot_r, z).copy()
            - R(model, data, q, v, z).copy()
            - R(model, data, q, qdot_r, z).copy()
            + R(model, data, q, z, z).copy()
        )
        np.testing.assert_allclose(five @ pi + armature * qddot_r, ref, rtol=0, atol=RTOL * scale)
        rnea = pin.rnea(model, data, q, v, qddot_r)
        np.testing.assert_allclose(
            R(model, data, q, v, qddot_r) @ pi, rnea - armature * qddot_r, rtol=0, atol=RTOL * scale
        )


def test_one_joint_arm_gives_an_n_by_10n_regressor():
    """single_arm (sim-one): Pinocchio returns a vector for one joint; the law keeps (1, 10)."""
    sc = load_scenario("sim-one")
    law = registry.build("slotine-li", sc)
    Y = law.regressor(np.array([0.3]), np.array([0.2]), np.array([0.5]), np.array([1.0]))
    assert Y.shape == (1, 10)
    ref = _reference(
        sc.robot.model, sc.robot.model.createData(), np.array([0.3]), np.array([0.2]),
        np.array([0.5]), np.array([1.0]),
    )  # fmt: skip
    np.testing.assert_allclose(Y @ law.parameters_urdf, ref, rtol=1e-12)


def test_without_adaptation_and_with_the_exact_model_it_is_passivity_based_computed_torque(clean):
    """adapt = 0 (Gamma = 0), model_error = 1: over a few samples with the arm moving, every
    torque is M qddot_r + C(q, v_hat) qdot_r + g + armature qddot_r + K s with qdot_r, qddot_r,
    s of [SL1] and v_hat the backward difference, the dynamics from the plant's own model
    (crba with its armature, the Coriolis matrix, gravity), to 1e-9 of the torque; a_hat
    never moves."""
    law = _law(clean, adapt=0.0)
    plant, data = clean.robot.model, clean.robot.model.createData()
    g = clean.gains
    lam, K, L = g.k_p / g.k_d, g.m_bar * g.k_d, g.period
    rng = np.random.default_rng(11)
    y1 = np.array([0.1, -0.3, 0.6])
    law.reset(y1)
    for _ in range(6):
        y = y1 + rng.normal(0.0, 2e-3, 3)
        q_d, qd_d, qdd_d = y + rng.normal(0.0, 1e-2, 3), rng.normal(0, 0.5, 3), rng.normal(0, 2, 3)
        tau = law.step(y, q_d, qd_d, qdd_d, None)
        v_hat = (y - y1) / L
        e, e_dot = q_d - y, qd_d - v_hat
        qdot_r, qddot_r, s = qd_d + lam * e, qdd_d + lam * e_dot, e_dot + lam * e
        expected = _reference(plant, data, y, v_hat, qdot_r, qddot_r) + K * s
        np.testing.assert_allclose(tau, expected, rtol=0, atol=RTOL * np.abs(expected).max())
        np.testing.assert_allclose(law.s, s, rtol=1e-12)
        y1 = y
    assert np.array_equal(law.a_hat, law.a_hat0)


def test_the_update_is_L_gamma_Y_transpose_s_and_a_hat_starts_at_model_error_times_urdf(clean):
    """a_hat(0) = model_error x the URDF's parameters; one sample moves it by L Gamma Y^T s
    with Gamma = adapt scale^2, before that sample's torque (which then uses it)."""
    law = _law(clean, adapt=3.0, model_error=0.7)
    np.testing.assert_allclose(law.a_hat0, 0.7 * law.parameters_urdf, rtol=1e-15)
    assert np.all(law.scales > 0)
    np.testing.assert_allclose(law.gamma, 3.0 * law.scales**2, rtol=1e-15)
    y0 = np.array([0.1, -0.3, 0.6])
    law.reset(y0)
    y = y0 + 1e-3
    q_d, qd_d, qdd_d = y + 0.01, np.full(3, 0.2), np.full(3, -0.5)
    tau = law.step(y, q_d, qd_d, qdd_d, None)
    L = clean.gains.period
    lam = clean.gains.k_p / clean.gains.k_d
    v_hat = (y - y0) / L
    e, e_dot = q_d - y, qd_d - v_hat
    s = e_dot + lam * e
    Y = law.regressor(y, v_hat, qd_d + lam * e, qdd_d + lam * e_dot)
    a1 = law.a_hat0 + L * law.gamma * (Y.T @ s)
    np.testing.assert_allclose(law.a_hat, a1, rtol=1e-12)
    torque = Y @ a1 + law.armature * (qdd_d + lam * e_dot) + law.K * s
    np.testing.assert_allclose(tau, torque, rtol=1e-12)


def test_the_friction_columns_add_viscous_and_smoothed_coulomb_on_qdot_r(clean):
    """friction = 1 at adapt = 0: the torque is the one without the columns plus
    F_v qdot_r + F_c tanh(qdot_r / w), F_v and F_c model_error x the given levels."""
    F_v, F_c = np.array([5.8, 9.5, 4.0]), np.array([5.0, 12.4, 7.9])
    kw = dict(adapt=0.0, model_error=0.9, viscous=F_v, coulomb=F_c, friction_width=2e-3)
    plain, cols = _law(clean, **kw), _law(clean, friction=1, **kw)
    assert cols.a_hat.size == 30 + 6 and plain.a_hat.size == 30
    np.testing.assert_allclose(cols.a_hat[30:], 0.9 * np.concatenate([F_v, F_c]), rtol=1e-15)
    y0 = np.array([0.1, -0.3, 0.6])
    g = clean.gains
    lam = g.k_p / g.k_d
    for c in (plain, cols):
        c.reset(y0)
    y, q_d, qd_d, qdd_d = y0 + 1e-4, y0 + 2e-4, np.array([1e-3, -0.2, 0.0]), np.zeros(3)
    diff = cols.step(y, q_d, qd_d, qdd_d) - plain.step(y, q_d, qd_d, qdd_d)
    qdot_r = qd_d + lam * (q_d - y)
    closed = 0.9 * (F_v * qdot_r + F_c * np.tanh(qdot_r / 2e-3))
    np.testing.assert_allclose(diff, closed, rtol=1e-9, atol=1e-12)


@pytest.fixture(scope="module")
def half_model(clean):
    """model_error = 0.5 on the frictionless, noiseless puma: adapt -> the run."""
    return {
        adapt: simulate(
            load_scenario(
                "puma", {**CLEAN, "control.slotine-li.model_error": 0.5,
                         "control.slotine-li.adapt": adapt},
            ),
            "slotine-li",
        )
        for adapt in (0.0, 20.0)
    }  # fmt: skip


def _window_rms(run, lo, hi):
    m = (run.t >= lo) & (run.t <= hi)
    return np.sqrt(np.mean((run.q_des - run.q)[m] ** 2, axis=0))


def test_on_puma_with_half_the_link_parameters_adaptation_helps(half_model):
    """Measured RMS over the run: adapt = 0: 1.6, 317, 130 mrad (half the gravity, held by
    K s alone with the paper's small M_bar K_D); adapt = 20: 0.75, 0.37, 0.20 mrad."""
    off, on = half_model[0.0].rms(), half_model[20.0].rms()
    assert np.all(on < off), (on, off)
    assert np.all(on[1:] < off[1:] / 100), on / off  # the gravity-loaded joints: 850x, 650x


def test_on_puma_with_adaptation_the_error_converges(half_model):
    """adapt = 20: RMS over t in [0, 5] s (0 -> 30 deg) against [15, 20] s (-30 -> 0 deg, the
    same speed profile): measured 0.94, 0.72, 0.36 mrad against 0.94, 0.009, 0.10 mrad.  Joint 2
    and 3 (gravity) converge 80 and 3.5 times; joint 1, vertical, holds no gravity and its
    inertia parameters' columns are small, so it adapts too slowly to improve within 20 s
    (module docstring): the criterion is the whole arm's RMS, 0.72 against 0.55 mrad, and
    each gravity-loaded joint."""
    run = half_model[20.0]
    first, last = _window_rms(run, 0.0, 5.0), _window_rms(run, 15.0, 20.0)
    assert np.sqrt(np.mean(last**2)) < np.sqrt(np.mean(first**2)), (first, last)
    assert np.all(last[1:] < first[1:] / 2), (first, last)
    assert np.all(np.isfinite(run.q)) and last[0] < 2 * first[0]


def test_built_from_plain_values_and_the_plant_is_unchanged():
    params = list(inspect.signature(SlotineLi).parameters)
    assert params[:8] == ["n", "period", "m_bar", "k_p", "k_d", "urdf", "armature", "gravity"]
    sc = load_scenario("puma", {"run.duration": 0.5, "startup.hold": 0.0})
    model = sc.robot.model
    before = model.copy()
    law = registry.build("slotine-li", sc)
    assert law.model is not model and law._model0 is not model
    simulate(sc, controller=law)
    assert model == before
    np.testing.assert_array_equal(model.armature, before.armature)


@pytest.mark.parametrize(
    "own, says",
    [
        ({"adapt": -1.0}, r"control\.slotine-li\.adapt: must be a finite number >= 0"),
        ({"model_error": 0.0}, r"control\.slotine-li\.model_error: must be a finite number > 0"),
        ({"friction": 2}, r"control\.slotine-li\.friction: must be 0 or 1"),
        ({"friction_width": -1.0}, r"control\.slotine-li\.friction_width: must be > 0"),
    ],
)
def test_bad_values_are_refused_by_the_constructor(clean, own, says):
    with pytest.raises(ValueError, match=says):
        _law(clean, **own)


def test_k_d_zero_is_refused_when_built_not_when_the_scenario_loads(tmp_path):
    """Lambda = K_P / K_D: K_D = 0 is one line naming control.k_d when slotine-li is built;
    the scenario itself loads (the other laws take K_D = 0)."""
    sc = load_scenario("sim-two", {"control.k_d": 0.0})
    with pytest.raises(ScenarioError, match=r"control\.k_d: slotine-li needs K_D > 0"):
        registry.build("slotine-li", sc)
    with pytest.raises(ValueError, match=r"k_d: slotine-li needs K_D > 0"):  # a GainError
        _law(sc)
    (tmp_path / "s.toml").write_text('extends = "sim-two"\n[control]\nk_d = 0.0\n')
    out = tdetsm("run", "s.toml", "-c", "slotine-li", "--duration", "0.01", cwd=tmp_path)
    assert out.returncode == 2 and len(out.stderr.splitlines()) == 1, out.stderr
    assert "control.k_d: slotine-li needs K_D > 0" in out.stderr


def test_a_vanishing_model_error_is_no_traceback():
    """model_error = 5e-324 (the smallest subnormal): every scale underflows to 0, so Gamma is
    0 and the law is K s on a zero model; it is built and runs (a hostile-input case)."""
    sc = load_scenario("puma", {"run.duration": 0.02, "startup.hold": 0.05})
    law = _law(sc, model_error=5e-324)
    assert np.all(np.isfinite(law.gamma))
    simulate(sc, controller=law)
