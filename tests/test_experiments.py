"""The paper's experiments in simulation (Section 6): SCARA circle and chaotic, PUMA with and
without payload, and the gamma sweeps (Figs. 11, 15)."""

import json

import numpy as np
import pinocchio as pin
import pytest
from textedit import replaced

from tdetsm_cli import ScenarioError, UserInputError, load_scenario, simulate
from tdetsm_cli.loop.simulation import frame_positions
from tdetsm_cli.model.robots import load_robot, with_payload
from tdetsm_cli.studies import metrics
from tdetsm_cli.studies.studies import calibrate, parse_values, sweep


def central(f, t, dt):
    return (f(t + dt) - f(t - dt)) / (2 * dt)


@pytest.mark.parametrize("name", ["scara-circle", "scara-chaotic"])
def test_scara_references_are_exact(name):
    """Joint references from exact IK / the ODE: their velocity and acceleration equal central
    differences of the positions to O(dt^2) (dt = 1e-5 s: ~1e-8 here)."""
    sc = load_scenario(name)
    tr = sc.trajectory
    t = np.linspace(0.01, sc.duration - 0.01, 2001)
    _q, qd, qdd = tr.sample(t)
    np.testing.assert_allclose(qd, central(lambda x: tr.sample(x)[0], t, 1e-5), rtol=0, atol=1e-7)
    np.testing.assert_allclose(qdd, central(lambda x: tr.sample(x)[1], t, 1e-5), rtol=0, atol=1e-5)


def test_circle_is_drawn_by_the_urdf_arm():
    """Forward kinematics of the IK joints (Pinocchio, scara.urdf) is the circle, and the URDF's
    tool Jacobian maps qd to the circle's velocity."""
    sc = load_scenario("scara-circle")
    tr = sc.trajectory
    t = np.linspace(0.0, 4.0, 401)
    q, qd, _ = tr.sample(t)
    x, xd, _ = tr.cartesian(t)
    np.testing.assert_allclose(frame_positions(sc.output, q), x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(x[:, 0] - 0.45, x[:, 1]), 0.1, rtol=0, atol=1e-12)
    model = sc.robot.model
    data = model.createData()
    fid = model.getFrameId("tool")
    for k in range(0, 401, 50):
        J = pin.computeFrameJacobian(model, data, q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:2]
        np.testing.assert_allclose(J @ qd[k], xd[k], rtol=0, atol=1e-12)
    assert np.all(sc.trajectory.sample(np.array([0.0, 4.0]))[1] == 0.0)  # rest to rest


def test_lu_reference_follows_the_lu_system():
    sc = load_scenario("scara-chaotic")
    tr = sc.trajectory
    tau = np.linspace(0.0, 1.9, 500)
    x, f, _g = tr.states_at(tau / tr.time_scale)
    a = 35.0  # the Lu system's a (paper)
    np.testing.assert_allclose(x[0], [-10.0, -5.0, 5.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(f[:, 0], a * (x[:, 1] - x[:, 0]), rtol=1e-12, atol=1e-9)
    # the dense output's derivative agrees with f to the integration tolerance
    dx = central(lambda s: tr.states_at(s / tr.time_scale)[0], tau[1:-1], 1e-6)
    np.testing.assert_allclose(dx, f[1:-1], rtol=1e-5, atol=1e-4)
    # on the attractor: x2 within +-25, x3 within (0, 45) (Lu and Chen 2002)
    assert np.all(np.abs(x[:, 1]) < 25) and np.all((x[:, 2] > 0) & (x[:, 2] < 45))


def test_cartesian_error_is_forward_kinematics_of_true_positions():
    sc = load_scenario("scara-circle", {"run.duration": 1.0, "startup.hold": 0.1})
    r = simulate(sc, "jin")
    expected = frame_positions(sc.output, r.q_des) - frame_positions(sc.output, r.q)
    np.testing.assert_array_equal(r.error, expected)
    assert r.columns == ("X", "Y")


def test_puma_sensor_and_limits_are_the_papers():
    sc = load_scenario("puma")
    assert np.degrees(sc.encoder.resolution) == pytest.approx([3.66e-4] * 3, rel=2e-3)
    np.testing.assert_allclose(sc.torque_limit, [76.44, 76.44, 38.28], rtol=1e-12, atol=0)
    np.testing.assert_allclose(sc.robot.model.armature, 200e-6 * 120**2, rtol=1e-12, atol=0)
    scara = load_scenario("scara-circle")
    np.testing.assert_allclose(scara.torque_limit, [239.0, 73.6], rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        scara.encoder.resolution, 2 * np.pi / (4096 * np.array([100, 80])), rtol=1e-12, atol=0
    )


def test_payload_adds_its_weight_at_the_tool():
    """The payload's gravity torque is J_tool^T m g (a point mass at the tool frame)."""
    r = load_robot("puma3", gravity=9.81)
    rp = with_payload(r, 2.15)
    q = np.array([0.3, 0.4, -0.5])
    d, dp = r.model.createData(), rp.model.createData()
    g0 = pin.computeGeneralizedGravity(r.model, d, q).copy()
    g1 = pin.computeGeneralizedGravity(rp.model, dp, q)
    J = pin.computeFrameJacobian(
        r.model, d, q, r.model.getFrameId("tool"), pin.LOCAL_WORLD_ALIGNED
    )[:3]
    np.testing.assert_allclose(
        g1 - g0, J.T @ np.array([0.0, 0.0, 2.15 * 9.81]), rtol=1e-12, atol=1e-12
    )
    assert r.model.inertias[3].mass == pytest.approx(rp.model.inertias[3].mass - 2.15, abs=1e-12)


@pytest.mark.parametrize(
    "over, needle",
    [
        ({"robot.payload": 3.5}, "in [0, 3] kg"),
        ({"robot.payload": -1.0}, ">= 0"),
        (
            {"trajectory.positions_deg": [[0, 30, -30, 0], [0, 30, -60, 0], [0, 60, -30, 0]]},
            "leaves the joint limits",
        ),
    ],
)
def test_bad_experiment_inputs_are_refused_before_the_run(over, needle):
    with pytest.raises(ScenarioError, match=None) as info:
        load_scenario("puma", over)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    "text, values",
    [
        ("0:1:0.25", [0.0, 0.25, 0.5, 0.75, 1.0]),
        ("0,0.2,0.4", [0.0, 0.2, 0.4]),
        ("0.4", [0.4]),
        ("0:1:0.1", [round(0.1 * i, 12) for i in range(11)]),
    ],
)
def test_sweep_values_parse(text, values):
    assert parse_values(text, "--gamma") == values


@pytest.mark.parametrize("text", ["0:1", "1:0:0.1", "0:1:0", "a,b", "", "0:1:-0.1"])
def test_bad_sweep_values_are_refused(text):
    with pytest.raises(UserInputError) as info:
        parse_values(text, "--gamma")
    assert "--gamma" in str(info.value)


@pytest.fixture(scope="module")
def tables(default_runs):
    """The comparison reports of Tables 2-4 (shared runs), Table 5's payload row added."""
    out = {}
    for name in ("scara-circle", "scara-chaotic", "puma"):
        outcomes = dict(default_runs[name])
        if name == "puma":
            outcomes["tsm@2.15"] = simulate(load_scenario("puma", {"robot.payload": 2.15}), "tsm")
        out[name] = metrics.comparison(load_scenario(name), outcomes)
    return out


@pytest.mark.parametrize("name, table", [("scara-circle", 2), ("scara-chaotic", 3), ("puma", 4)])
def test_tables_2_to_4_order_of_merit(tables, name, table):
    """Tables 2, 3 and 4: Hsia > Jin > proposed on every column."""
    rows = {r["controller"]: r["rms"] for r in tables[name]["rows"] if r["payload"] == 0.0}
    for j in range(len(rows["tsm"])):
        assert rows["hsia"][j] > rows["jin"][j] > rows["tsm"][j], (table, j, rows)
    assert tables[name]["order_reproduced"] is True


def test_table_5_payload_barely_changes_the_proposed_control(tables):
    """Table 5: with a 2.15 kg payload and the same gains, the proposed control's RMS changes by
    less than 10 % on every joint (the paper: at most 7 %)."""
    rows = tables["puma"]["rows"]
    base = next(r for r in rows if r["controller"] == "tsm" and r["payload"] == 0.0)
    pay = next(r for r in rows if r["controller"] == "tsm" and r["payload"] == 2.15)
    change = np.abs(np.array(pay["rms"]) / np.array(base["rms"]) - 1.0)
    assert np.all(change < 0.10), change
    assert pay["paper_rms"] == [1.1, 1.2, 1.5]


# README.md's results are generated from docs/reproduce.json (tools/gen_results_docs.py;
# tests/test_docs.py holds the README to it).  Another machine computes the same runs with
# other round-off (glibc's FMA or plain exp), which stick-slip amplifies: measured between two
# machines, 3e-3 relative on puma's proposed row, 1e-2 on the SCARA's proposed columns.
SHIPPED_RTOL = 0.02


def _shipped_reproduction() -> dict:
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "docs" / "reproduce.json"
    return json.loads(path.read_text(encoding="utf-8"))


def test_the_shipped_reproduction_is_what_the_runs_give(tables, default_runs):
    """Every RMS docs/reproduce.json holds (the README's table) against the runs now, within
    SHIPPED_RTOL, and the paper's values it quotes equal to the scenarios'."""
    shipped = {t["scenario"]: t for t in _shipped_reproduction()["tables"]}
    now = dict(
        tables, **{"sim-two": metrics.comparison(load_scenario("sim-two"), default_runs["sim-two"])}
    )
    for name, table in shipped.items():
        rows = {(r["controller"], r["payload"]): r for r in now[name]["rows"]}
        for r in table["rows"]:
            got = rows[(r["controller"], r["payload"])]
            assert got["rms"] == pytest.approx(r["rms"], rel=SHIPPED_RTOL), (name, r["controller"])
            assert got["paper_rms"] == r["paper_rms"]


def test_the_readmes_claims_hold_in_the_shipped_reproduction():
    """The README's prose: the paper's order on every column; the Jin and proposed rows within
    a factor of about 1.3 (1.34) of the paper's, but the proposed law's X on the circle (about
    half); the gamma sweeps' minima inside (0, 1)."""
    rep = _shipped_reproduction()
    for t in rep["tables"]:
        rows = {r["controller"]: r["rms"] for r in t["rows"] if r["payload"] == 0.0}
        assert all(
            h > j > p for h, j, p in zip(rows["hsia"], rows["jin"], rows["tsm"], strict=True)
        )
        for r in t["rows"]:
            if r["controller"] == "hsia" or not r["paper_rms"] or r["payload"] != 0.0:
                continue
            for col, ours, paper in zip(t["columns"], r["rms"], r["paper_rms"], strict=True):
                ratio = ours / paper
                if (t["scenario"], r["controller"], col) == ("scara-circle", "tsm", "X"):
                    assert 0.4 < ratio < 0.6, ratio  # "half the paper's"
                else:
                    assert 1 / 1.34 < ratio < 1.34, (t["scenario"], r["controller"], col, ratio)
    assert all(0.0 < s["best_overall"] < 1.0 for s in rep["sweeps"])


@pytest.mark.parametrize("name", ["scara-circle", "scara-chaotic"])
def test_gamma_sweep_minimum_is_inside(name):
    """Figs. 11 and 15: the RMS against gamma has its minimum strictly inside (0, 1); both
    gamma = 0 (sliding mode) and gamma = 1 (Jin's) are worse."""
    rep = sweep(name, "gamma", [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert 0.0 < rep["best_overall"] < 1.0
    rms = np.array(rep["rms"])
    for j in range(rms.shape[1]):
        inner = rms[1:-1, j].min()
        assert inner < rms[0, j] and inner < rms[-1, j], (name, j, rms[:, j])


def test_calibration_recovers_known_friction(tmp_path):
    """The fit, run on a 'paper' Hsia row made by our own simulator with known Coulomb friction,
    finds that friction again from a start 2x off (to 3 %: the fit stops at 1e-4 in log F_c, the
    Hsia RMS is not strictly proportional to F_c, and quantization makes it slightly rough)."""
    src = load_scenario("sim-one")
    truth = 12.0
    target = (
        simulate(
            load_scenario(
                "sim-one",
                {"friction.coulomb": truth, "friction.static": truth, "run.duration": 3.0},
            ),
            "hsia",
        ).rms()[0]
        * 1e3
    )
    text = replaced(
        src.path.read_text(),
        ("coulomb = 20.0 ", "coulomb = 24.0 "),
        ("static = 20.0 ", "static = 24.0 "),
        ("duration = 10.0 ", "duration = 3.0 "),
        ('notes = "gamma', f'rms = {{ hsia = [{float(target)!r}] }}\nnotes = "gamma'),
    )
    path = tmp_path / "fit.toml"
    path.write_text(text)
    rep = calibrate(str(path), max_evals=20)
    assert rep["fit"]["coulomb"][0] == pytest.approx(truth, rel=0.03)
    assert abs(rep["fit"]["hsia_residual_percent"][0]) < 1.0
