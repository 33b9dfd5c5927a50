"""Robots from anywhere: urdf/'s, example-robot-data's arms, user URDFs; locking joints; the
URDF's limits and <dynamics> in the plant; clear errors for what cannot be simulated."""

import math
import shutil
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
import pytest
from test_cli import tdetsm
from textedit import replaced

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.errors import RobotError, ScenarioError
from tdetsm_cli.model.robots import (
    CONTINUOUS_RANGE,
    INERTIA_KEYS,
    erd_arms,
    known_robots,
    load_robot,
    nonphysical_links,
)

ARMS = sorted(erd_arms())


def test_example_robot_data_arms_are_found():
    assert {"ur3", "ur5", "ur10", "panda", "kinova", "z1", "xarm7"} <= set(ARMS)
    assert set(ARMS) <= set(known_robots())


@pytest.mark.parametrize("name", sorted(known_robots()))
def test_every_known_robot_loads_with_a_positive_definite_inertia(name):
    r = load_robot(name)
    assert r.n == len(r.joint_names) == r.effort_limit.shape[0]
    assert np.all(r.lower < r.upper)
    q = np.clip(np.zeros(r.n), r.lower, r.upper)
    M = pin.crba(r.model, r.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.linalg.eigvalsh(M).min() > 0


def test_limits_come_from_the_urdf():
    ur5 = load_robot("ur5")
    np.testing.assert_array_equal(ur5.effort_limit, [150, 150, 150, 28, 28, 28])
    assert ur5.velocity_limit[0] == pytest.approx(3.15)


def test_continuous_joints_become_revolute_over_four_turns():
    kinova = load_robot("kinova")  # three continuous joints in the URDF
    assert kinova.model.nq == kinova.model.nv == 6
    assert np.isclose(kinova.upper, CONTINUOUS_RANGE).sum() == 3
    # the same dynamics as Pinocchio's own unbounded joints, at the same angles
    ref = pin.buildModelFromUrdf(str(kinova.urdf))
    q = np.linspace(-1.0, 1.2, 6)
    v = np.linspace(0.3, -0.4, 6)
    q_ref = np.concatenate(
        [[math.cos(x), math.sin(x)] if ref.joints[i + 1].nq == 2 else [x] for i, x in enumerate(q)]
    )
    a = pin.aba(kinova.model, kinova.model.createData(), q, v, np.ones(6))
    ref.gravity.linear = kinova.model.gravity.linear
    a_ref = pin.aba(ref, ref.createData(), q_ref, v, np.ones(6))
    np.testing.assert_allclose(a, a_ref, rtol=1e-10, atol=1e-10)


def test_locking_the_panda_fingers():
    panda = load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"])
    assert panda.n == 7 and panda.locked == ("panda_finger_joint1", "panda_finger_joint2")
    assert all(j.startswith("panda_joint") for j in panda.joint_names)
    with pytest.raises(RobotError, match="lock: no movable joint 'thumb'"):
        load_robot("panda", lock=["thumb"])


def _urdf(body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="t">\n<link name="base"/>\n{body}\n</robot>\n'


LINK = (
    '<link name="l1"><inertial><mass value="{m}"/><origin xyz="0.1 0 0"/>'
    '<inertia ixx="{i}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
    '<visual><geometry><mesh filename="package://nowhere/meshes/l1.stl"/></geometry></visual></link>'
)
JOINT = (
    '<joint name="j1" type="{t}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="10" velocity="2"/>'
    '<dynamics damping="0.4" friction="0.7"/></joint>'
)


def test_a_user_urdf_with_missing_meshes_loads_and_its_dynamics_tag_is_the_default_friction(
    tmp_path,
):
    path = tmp_path / "arm.urdf"
    path.write_text(_urdf(LINK.format(m=1.0, i=0.01) + JOINT.format(t="revolute")))
    r = load_robot(path)
    assert r.n == 1 and r.damping[0] == 0.4 and r.friction[0] == 0.7
    sc_path = tmp_path / "arm.toml"
    sc_path.write_text(SCENARIO.format(urdf="arm.urdf", friction="", q="0.0, 5.0, 0.0"))
    sc = load_scenario(sc_path)
    assert sc.friction.viscous[0] == 0.4 and sc.friction.coulomb[0] == 0.7
    over = load_scenario(sc_path, {"friction.coulomb": 0.1})  # the scenario overrides it
    assert over.friction.coulomb[0] == 0.1 and over.friction.static[0] == 0.1


@pytest.mark.parametrize(
    "body,needle",
    [
        (LINK.format(m=1.0, i=-0.01) + JOINT.format(t="revolute"), "not positive semi-definite"),
        (LINK.format(m=1.0, i=0.01) + JOINT.format(t="floating"), "is floating"),
        (LINK.format(m=1.0, i=0.01) + JOINT.format(t="fixed"), "no movable joint"),
        ("<link name='l1'/>" + JOINT.format(t="revolute"), "not positive definite"),
        ("<a>" * 100_000 + "</a>" * 100_000, "nested deeper than 64"),  # was a RecursionError
        (
            LINK.format(m=1.0, i=0.01)
            + JOINT.format(t="revolute").replace('lower="-1" upper="1"', 'lower="1" upper="-1"'),
            "limits are reversed",
        ),
        *(
            (LINK.format(m=m, i=i) + JOINT.format(t="revolute"), f"link 'l1': <{tag}")
            for m, i, tag in [
                (bad, 0.01, "mass value=") if k % 2 == 0 else (1.0, bad, "inertia ixx=")
                for k, bad in enumerate(["inf", "-inf", "nan", "1e999", "NaN", "infinity"])
            ]
        ),
    ],
)
def test_urdfs_that_cannot_be_simulated_are_named_with_the_cause(tmp_path, body, needle):
    path = tmp_path / "bad.urdf"
    path.write_text(_urdf(body))
    with pytest.raises(RobotError, match=needle) as info:
        load_robot(path)
    assert str(path) in str(info.value)


SCENARIO = """
name = "user-arm"
[robot]
urdf = "{urdf}"
[control]
period = 1e-3
m_bar = 0.01
k_p = 100.0
k_d = 20.0
beta = 10.0
gamma = 0.5
{friction}
[trajectory]
kind = "quintic"
times = [0.0, 1.0, 2.0]
positions_deg = [[{q}]]
[run]
duration = 2.0
"""


def test_effort_scaled_friction_and_a_scenario_on_example_robot_data_arms(tmp_path):
    """{ effort = F } is F x the effort limit where the URDF gives no friction (UR5), and the
    URDF's value where it does (Z1); the UR5 then tracks a small move.  (The Z1's wrist
    inertias are far below M_bar = 0.05, where time delay estimation is unstable: choosing
    M_bar per robot is the tuning guideline's job.)"""
    for name in ("ur5", "z1"):
        r = load_robot(name)
        mid = np.degrees(0.5 * (np.clip(r.lower, -3, 3) + np.clip(r.upper, -3, 3)))
        rows = ", ".join(f"[{m:.3f}, {m + 3:.3f}, {m:.3f}]" for m in mid)
        text = SCENARIO.format(urdf=name, q="0", friction="[friction]\ncoulomb = { effort = 0.01 }")
        text = replaced(
            text,
            ("positions_deg = [[0]]", f"positions_deg = [{rows}]"),
            ("m_bar = 0.01", "m_bar = 0.05"),
        )
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        sc = load_scenario(path, {"run.duration": 1.0})
        expected = np.where(r.friction > 0, r.friction, 0.01 * r.effort_limit)
        np.testing.assert_array_equal(sc.friction.coulomb, expected)
        if name != "ur5":
            continue
        res = simulate(sc, "tsm")
        # untuned gains (M_bar = 0.05 on every joint, a cold start under gravity): that it
        # tracks is the point here, not how well (tuning is the paper's Section 4.4)
        assert np.all(np.isfinite(res.q)) and res.rms().max() < 0.05  # rad


def test_a_bad_lock_in_a_scenario_names_the_key(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(
        SCENARIO.format(urdf="panda", friction="", q="0").replace(
            'urdf = "panda"', 'urdf = "panda"\nlock = ["no_such_joint"]'
        )
    )
    with pytest.raises(ScenarioError, match=r"robot.lock: .*no movable joint 'no_such_joint'"):
        load_scenario(path)


def test_user_urdf_copied_elsewhere_loads_by_path(tmp_path):
    src = erd_arms()["ur5"]
    dst = tmp_path / "copy" / "my_ur5.urdf"
    dst.parent.mkdir()
    shutil.copy(src, dst)  # no meshes beside it
    assert load_robot(dst).n == 6


TUNED = {"m_bar": 0.01, "k_p": 100.0, "k_d": 20.0, "beta": 0.0, "gamma": 0.5}  # track's "tuned"


def _chain(n: int) -> str:
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        for i in range(1, n + 1)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
        f'<child link="l{i}"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="10" velocity="2"/></joint>'
        for i in range(1, n + 1)
    )
    return _urdf(links + joints)


@pytest.mark.parametrize("n", [13, 40, 64])
def test_an_arm_too_long_for_the_exact_friction_solve_is_refused_at_load(tmp_path, n):
    """The exact stick/slip solve's last resort is 3^m for m joints with dry friction: past
    12 the scenario is refused when it loads, naming the key and what to do (a 200-joint
    chain once ran for ever); without dry friction it loads."""
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(n))
    gains = {f"control.{k}": v for k, v in TUNED.items()}
    with pytest.raises(ScenarioError, match=rf"friction.coulomb.*{n} joints with dry friction"):
        load_scenario("track", {"robot.urdf": str(path), **gains}, {"robot.urdf": "--robot"})
    if n == 13:
        frictionless = {"friction.coulomb": 0.0, "friction.static": 0.0}
        sc = load_scenario(
            "track", {"robot.urdf": str(path), **gains, **frictionless}, {"robot.urdf": "--robot"}
        )
        assert sc.n == 13


def test_a_frictionless_chain_runs_in_time_and_past_the_joint_cap_is_refused(tmp_path):
    """Joints without dry friction have no stick/slip mode: a 64-joint frictionless chain
    (the cap) runs 50 periods on the Python plant in about 0.05 s, where it used to search
    3^64 modes at the first step.  One joint more is refused when the URDF loads, naming the
    file and robot.lock."""
    path = tmp_path / "chain.urdf"
    path.write_text(_chain(64))
    gains = {f"control.{k}": v for k, v in TUNED.items()}
    frictionless = {"friction.coulomb": 0.0, "friction.static": 0.0}
    short = {"run.duration": 0.05, "startup.hold": 0.0}
    sc = load_scenario("track", {"robot.urdf": str(path), **gains, **frictionless, **short})
    result = simulate(sc, controller="hsia")
    assert np.all(np.isfinite(result.q))
    path.write_text(_chain(65))
    with pytest.raises(RobotError, match=r"chain.urdf: 65 movable joints.*at most 64.*robot.lock"):
        load_robot(path)


@pytest.mark.parametrize(
    "edit, rule",
    [
        (
            ('<mass value="1"/>', '<mass value="1e300"/>'),
            "'l1': <mass value='1e300'> is beyond 1e+06 kg",
        ),
        (('ixx="0.01"', 'ixx="-2e6"'), "<inertia ixx='-2e6'> is beyond 1e+06 kg m^2"),
        (('<parent link="l1"/>', '<parent link="l2"/>'), "joint 'j2' joins link 'l2' to itself"),
        (('<parent link="base"/>', '<parent link="l3"/>'), "the joints form a cycle through link"),
        (
            ('<parent link="l2"/><child link="l3"/>', '<parent link="l1"/><child link="l2"/>'),
            "link 'l2' is the child of two joints ('j2' and 'j3')",
        ),
        (('<parent link="l1"/>', '<parent link="l9"/>'), "joint 'j2': its parent link 'l9' is not"),
        (('name="j2"', 'name="j&#133;2"'), "joint name 'j\\x852' holds control characters"),
    ],
)  # fmt: skip
def test_a_urdf_that_is_not_a_physical_tree_is_refused_with_what_is_wrong(tmp_path, edit, rule):
    """Each said in one line naming the file: urdfdom drops a joint that is its own parent's
    child without a word (the arm lost a joint and ran), and a link of 1e300 kg once said
    'moves no mass'."""
    old, new = edit
    text = _chain(3)
    assert old in text
    path = tmp_path / "bad.urdf"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(RobotError) as info:
        load_robot(path)
    assert str(path) in str(info.value) and rule in str(info.value), str(info.value)


def _one_link(ixx: float, iyy: float, izz: float) -> str:
    return _urdf(
        f'<link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>'
        f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>'
        "</inertial></link>"
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>'
    )


def test_inertias_no_rigid_body_has_are_refused_unless_allowed(tmp_path):
    """Principal moments A <= B <= C with A + B < C (puma3's link 3 had 0.0127, 0.1963,
    0.2164) are refused with the file, the link and the moments; allowed, the arm loads and
    lists them; a flat plate (A + B = C exactly) is a rigid body and loads."""
    path = tmp_path / "arm.urdf"
    path.write_text(_one_link(0.0127, 0.1963, 0.2164))
    with pytest.raises(RobotError) as info:
        load_robot(path)
    msg = str(info.value)
    assert str(path) in msg and "link 'l1': principal moments 0.0127, 0.1963, 0.2164" in msg
    assert "short by 0.0074" in msg and "robot.allow_nonphysical_inertia = true" in msg
    robot = load_robot(path, allow_nonphysical_inertia=True)
    assert robot.nonphysical == ("l1: 0.0127, 0.1963, 0.2164 kg m^2",)
    path.write_text(_one_link(0.0625, 0.1875, 0.25))  # A + B = C in binary, exactly
    assert load_robot(path).nonphysical == ()


def test_the_shipped_puma3_link3_is_physical_and_only_its_smallest_moment_moved():
    """tools/puma3_from_dh.py raised link 3's smallest principal moment by the missing
    amount and a margin of 1e-6 kg m^2 (A' = C - B + 1e-6, to the 12 digits the URDF holds:
    MuJoCo's check has no tolerance); B and C are the lumped source's 0.1963 and 0.2164."""
    root = ElementTree.parse(Path(__file__).parents[1] / "urdf" / "puma3.urdf").getroot()
    assert nonphysical_links(root) == []
    node = next(link for link in root.findall("link") if link.get("name") == "link3")
    v = {k: float(node.find("inertial/inertia").get(k)) for k in INERTIA_KEYS}
    inertia = np.array(
        [
            [v["ixx"], v["ixy"], v["ixz"]],
            [v["ixy"], v["iyy"], v["iyz"]],
            [v["ixz"], v["iyz"], v["izz"]],
        ]
    )
    a, b, c = np.linalg.eigvalsh(inertia)
    assert a + b - c == pytest.approx(1e-6, rel=1e-4)
    assert (b, c) == (pytest.approx(0.19630386, rel=1e-6), pytest.approx(0.21635257, rel=1e-6))


def test_a_scenario_may_allow_them_with_one_warning(tmp_path):
    (tmp_path / "arm.urdf").write_text(_one_link(0.0127, 0.1963, 0.2164))
    gains = "\n".join(f"{k} = {v}" for k, v in TUNED.items())
    (tmp_path / "s.toml").write_text(
        f'extends = "track"\n[robot]\nurdf = "arm.urdf"\nallow_nonphysical_inertia = true\n'
        f"[control]\n{gains}\n[run]\nduration = 0.1\n[startup]\nhold = 0.0\n"
    )
    out = tdetsm("run", "s.toml", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    (line,) = out.stderr.splitlines()
    assert line.startswith("tdetsm: warning: s.toml: robot.allow_nonphysical_inertia: arm.urdf")
    (tmp_path / "s.toml").write_text((tmp_path / "s.toml").read_text().replace("= true", '= "yes"'))
    bad = tdetsm("run", "s.toml", cwd=tmp_path)
    assert bad.returncode == 2 and "must be true or false" in bad.stderr
