"""Scenario files: every shipped one loads; bad ones are refused with file, key and rule."""

import math
import re

import numpy as np
import pytest

from tdetsm_cli import ScenarioError, list_scenarios, load_scenario
from tdetsm_cli.scenario.scenarios import scenario_names

SIM_TWO = """
name = "t"
[robot]
urdf = "planar_2dof"
gravity = 9.8
[control]
period = 1e-3
m_bar = [0.4, 0.2]
k_p = 100.0
k_d = 20.0
beta = 10.0
gamma = 0.4
[trajectory]
kind = "quintic"
times = [0.0, 1.0]
positions_deg = [[0.0, 10.0], [0.0, -10.0]]
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_shipped_scenario_loads_and_has_a_description():
    names = scenario_names()
    assert {"sim-one", "sim-one-soft", "sim-two"} <= set(names)
    for name, desc in list_scenarios():
        sc = load_scenario(name)
        assert desc and not desc.startswith("(invalid")
        assert sc.n == sc.robot.n


def test_sim_two_has_the_papers_numbers():
    sc = load_scenario("sim-two")
    g = sc.gains
    np.testing.assert_array_equal(g.m_bar, [0.4, 0.2])
    np.testing.assert_array_equal(g.k_d, [20, 20])
    np.testing.assert_array_equal(g.k_p, [100, 100])
    np.testing.assert_array_equal(g.beta, [10, 10])
    np.testing.assert_array_equal(g.gamma, [0.4, 0.4])
    np.testing.assert_array_equal(sc.friction.viscous, [5, 5])
    np.testing.assert_array_equal(sc.friction.coulomb, [5, 5])
    assert sc.encoder.noise == "uniform" and np.all(sc.encoder.noise_amplitude == 1e-6)
    assert sc.duration == 30.0 and sc.robot.model.gravity.linear[2] == -9.8
    # Table 1 knots, degrees at the edge, radians inside
    q, qd, qdd = sc.trajectory.sample(np.array([0.0, 3.0, 9.0, 15.0, 21.0, 27.0, 30.0]))
    np.testing.assert_allclose(
        np.degrees(q[:, 0]), [0, 30, -30, 30, -30, 30, 0], rtol=0, atol=1e-12
    )
    assert np.all(qd == 0) and np.all(qdd == 0)


def test_minimal_file_loads_with_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, SIM_TWO))
    # the default plant: RK4 between friction events, one step per control period
    assert sc.integrator == "rk4-events" and sc.plant_step == 1e-3 and sc.substeps == 1
    assert sc.hold == 0.0 and sc.duration == 1.0
    assert np.all(np.isfinite(sc.torque_limit))  # "urdf" by default


@pytest.mark.parametrize(
    "edit, key, rule",
    [
        (("[control]", "[control]\nspeed = 3"), "control.speed", "unknown key"),
        (("gamma = 0.4", "gamma = 1.5"), "control.gamma", "in [0, 1]"),
        (("gamma = 0.4", "gamma = -0.1"), "control.gamma", "in [0, 1]"),
        (("k_p = 100.0", "k_p = -1.0"), "control.k_p", ">= 0"),
        (("m_bar = [0.4, 0.2]", "m_bar = [0.4, 0.0]"), "control.m_bar", "> 0"),
        (("m_bar = [0.4, 0.2]", "m_bar = [0.4, 0.2, 0.1]"), "control.m_bar", "list of 2 numbers"),
        (("k_d = 20.0", 'k_d = "20"'), "control.k_d", "must be a number or a list"),
        (("[control]", "[plant]\nstep = 3e-4\n[control]"), "plant.step", "must divide"),
        (("gravity = 9.8", 'gravity = "down"'), "robot.gravity", "must be a number"),
        (('urdf = "planar_2dof"', 'urdf = "nope"'), "robot.urdf", "unknown robot"),
        (('kind = "quintic"', 'kind = "spline"'), "trajectory.kind", "one of"),
        (("times = [0.0, 1.0]", "times = [0.0, 0.0]"), "trajectory.times", "increase"),
        (
            ("times = [0.0, 1.0]", "times = [0.0, 1e-300]"),
            "trajectory.times",
            "at least one control period",
        ),
        (('kind = "quintic"', 'kind = "quin\\u001btic"'), "trajectory.kind", "printable"),
        (
            ("[control]", "[friction]\ncoulomb = 5.0\nstatic = 4.0\n[control]"),
            "friction.static",
            ">= friction.coulomb",
        ),
        (
            ("[control]", '[control]\ncontrollers = ["hsia", "nope"]'),
            "control.controllers",
            "unknown controller",
        ),
        (
            ("[control]", "[run]\nduration = 0.0015\n[control]"),
            "run.duration",
            "whole number of control periods",
        ),
    ],
)
def test_bad_values_are_refused_with_file_key_and_rule(tmp_path, edit, key, rule):
    old, new = edit
    assert old in SIM_TWO
    p = write(tmp_path, SIM_TWO.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    msg = str(info.value)
    assert str(p) in msg and key in msg and rule in msg, msg
    assert "\n" not in msg


@pytest.mark.parametrize(
    "overrides, rule",
    [
        ({"trajectory.centre": -1.0}, "trajectory.centre: must be a list of 2 numbers"),
        ({"trajectory.radius": 0.2}, "reaches from 0.25 m to 0.65 m; the arm"),  # past 0.64
        ({"trajectory.centre": [0.1, 0.0]}, "reaches from 0 m to 0.2 m"),  # through the base
        ({"trajectory.radius": 1e308}, "trajectory.radius: the circle"),
    ],
)
def test_a_circle_the_arm_cannot_reach_everywhere_is_refused(overrides, rule):
    """The circle lies strictly inside the annulus |l1 - l2| < |x| < l1 + l2 (0.06 to 0.64 m
    for scara-circle's links), or the inverse kinematics meets a singular Jacobian (it used
    to clip arccos and divide by det J = 0)."""
    with pytest.raises(ScenarioError, match=re.escape(rule)):
        load_scenario("scara-circle", overrides)


def test_not_toml_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(write(tmp_path, "name = [unclosed"))


def test_unknown_name_lists_known_ones():
    with pytest.raises(ScenarioError) as info:
        load_scenario("no-such-scenario")
    assert "sim-two" in str(info.value) and "sim-one" in str(info.value)


def test_overrides_are_validated_and_name_their_origin():
    with pytest.raises(ScenarioError) as info:
        load_scenario("sim-two", {"control.gamma": 2.0}, {"control.gamma": "--gamma"})
    assert "--gamma" in str(info.value) and "in [0, 1]" in str(info.value)
    sc = load_scenario("sim-two", {"control.gamma": [0.2, 0.6]})
    np.testing.assert_array_equal(sc.gains.gamma, [0.2, 0.6])


def test_extends_merges_tables(tmp_path):
    base = write(tmp_path, SIM_TWO, "base.toml")
    child = write(tmp_path, f'extends = "{base}"\nname = "c"\n[control]\ngamma = 0.7\n', "c.toml")
    sc = load_scenario(child)
    assert sc.name == "c"
    np.testing.assert_array_equal(sc.gains.gamma, [0.7, 0.7])
    np.testing.assert_array_equal(sc.gains.m_bar, [0.4, 0.2])  # inherited
    soft = load_scenario("sim-one-soft")
    assert np.all(soft.friction.coulomb == 0) and soft.friction.viscous[0] == 15.0


def test_encoder_resolution_from_counts_and_gear(tmp_path):
    p = write(tmp_path, SIM_TWO + "[sensor]\ncounts_per_rev = 8192\ngear_ratio = 120\n")
    sc = load_scenario(p)
    # Section 6.2.1: 8192 counts/rev x 120:1 is 3.66e-4 deg at the joint
    assert math.degrees(sc.encoder.resolution[0]) == pytest.approx(3.66e-4, rel=2e-3)
