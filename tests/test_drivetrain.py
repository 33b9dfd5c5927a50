"""The drive train (drivetrain.py): a motor, a gear, a compliant and backlashed transmission.

Closed forms and limits: the link inside the gap feels exactly no drive torque; a link on a
locked motor oscillates at sqrt(K / I); as the spring stiffens without a gap, a run
approaches the rigid joint with the motor's inertia as its armature; the encoder reads the
motor or the link as told.  And the keys are checked like every other."""

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

from tdetsm_cli.errors import ScenarioError
from tdetsm_cli.loop.engines import simulate
from tdetsm_cli.model.disturbance import Disturbance
from tdetsm_cli.model.drive import Drive
from tdetsm_cli.model.friction import JointFriction
from tdetsm_cli.model.robots import load_robot
from tdetsm_cli.plant.drivetrain import DrivePlant
from tdetsm_cli.scenario.scenarios import load_scenario

LOCKED = JointFriction(np.zeros(1), np.full(1, 1e9), np.full(1, 1e9), np.ones(1))  # stiction


def _arm():
    robot = load_robot("single_arm", gravity=0.0)
    inertia = float(pin.crba(robot.model, robot.model.createData(), np.zeros(1))[0, 0])
    return robot, inertia


def _drive(stiffness, backlash=0.0, motor_inertia=1.0):
    one = np.ones(1)
    return Drive(one * stiffness, one * backlash, one * motor_inertia, one)


def test_inside_the_gap_the_link_feels_exactly_no_drive_torque():
    """A link thrown at 1 rad/s across a gap of 0.1 rad, the motor held by its stiction, no
    gravity: while in the gap its velocity stays what it was, to the bit, and the spring
    torque is exactly 0; it bounces off the far side and crosses again."""
    robot, _ = _arm()
    plant = DrivePlant(robot, LOCKED, Disturbance(()), _drive(1e4, backlash=0.1), 1e-4)
    plant.reset(np.zeros(1), np.ones(1), 0.0, theta=np.zeros(1), omega=np.zeros(1))
    passes: dict[int, set] = {}
    crossing, inside = 0, True
    for _ in range(400):
        plant.advance(np.zeros(1), 10)
        now = plant._modes.contact[0] == 0.0
        if now:
            if not inside:
                crossing += 1
            passes.setdefault(crossing, set()).add(float(plant.v[0]))
            assert plant.spring_torque()[0] == 0.0
        inside = now
    assert len(passes) >= 3  # it crossed the gap three times or more
    assert all(len(speeds) == 1 for speeds in passes.values()), passes
    assert passes[0] == {1.0}
    assert plant.theta[0] == 0.0 and plant.omega[0] == 0.0  # the motor never moved


def test_a_link_on_a_locked_motor_oscillates_at_sqrt_k_over_i():
    """I qdd = -K (q - theta), theta held: the period from the zero crossings is
    2 pi sqrt(I / K) within 1 % (measured: 1.5e-9, RK4 at h w = 1e-3)."""
    robot, inertia = _arm()
    stiffness = 1e4
    plant = DrivePlant(robot, LOCKED, Disturbance(()), _drive(stiffness), 1e-5)
    plant.reset(np.full(1, 0.01), np.zeros(1), 0.0, theta=np.zeros(1), omega=np.zeros(1))
    t, q = [], []
    for _ in range(2000):
        plant.advance(np.zeros(1), 10)
        t.append(plant.t)
        q.append(plant.q[0])
    zeros = [
        t[i] - q[i] * (t[i + 1] - t[i]) / (q[i + 1] - q[i])
        for i in range(len(q) - 1)
        if q[i] * q[i + 1] < 0.0
    ]
    period = 2.0 * float(np.mean(np.diff(zeros)))
    expected = 2.0 * math.pi * math.sqrt(inertia / stiffness)
    assert len(zeros) >= 5  # three periods
    assert abs(period / expected - 1.0) < 0.01, period / expected - 1.0


def _flex(
    tmp_path, drive: str, extra: str = "", plant: str = 'step = "auto"', duration: float = 2.0
) -> object:
    """sim-one's arm and friction, 2 s, the plant step chosen for the drive train's
    oscillation; with [drive] (or, without it, a rigid joint)."""
    path = tmp_path / "flex.toml"
    path.write_text(
        f'extends = "sim-one"\n[run]\nduration = {duration}\n[plant]\n{plant}\n{extra}\n'
        + (f"[drive]\n{drive}\n" if drive else "")
    )
    return load_scenario(path)


def test_with_the_spring_stiff_and_no_gap_a_run_approaches_the_rigid_joint(tmp_path):
    """K from 1e4 to 1e6 N m/rad, J = 1 kg m^2 on the motor, the transmission damped at
    zeta = 0.1 (D = 0.2 sqrt(K J_r), J_r = J I / (J + I)): the largest distance from the rigid
    joint with armature J (the same friction, at the joint) falls tenfold a decade, like the
    twist tau / K (measured: 5.6e-4, 4.8e-5, 4.8e-6 rad; 4.7e-7 at 1e7).  Undamped, it stops
    falling past 1e6 (4.4e-6, then 7.5e-6 at 1e7): the transmission's resonance, near the
    control rate, is rung by every period's torque step and never dies out, which no rigid
    joint has."""
    rigid = simulate(_flex(tmp_path, "", "[robot]\narmature = 1.0", "step = 1e-4"), "tsm")
    gaps = []
    for stiffness in (1e4, 1e5, 1e6):
        damping = 0.2 * math.sqrt(0.5 * stiffness)
        sc = _flex(tmp_path, f"stiffness = {stiffness}\nmotor_inertia = 1.0\ndamping = {damping}")
        gaps.append(float(np.max(np.abs(simulate(sc, "tsm").q - rigid.q))))
    assert all(b < 0.2 * a for a, b in itertools.pairwise(gaps)), gaps
    assert gaps[-1] < 1e-5, gaps


@pytest.mark.parametrize("at", ["motor", "link"])
def test_the_encoder_reads_the_motor_unless_told_the_link(tmp_path, at):
    """Without noise or quantization, y is the link's q (at = "link") or differs from it by
    the transmission's twist (the motor, the default).  The spring is stiff: read at the
    link, the loop is non-collocated, and with K = 1e5 (a 50 Hz resonance) TDE diverges."""
    drive = "stiffness = 1e6\nmotor_inertia = 1.0\ndamping = 141.0"
    res = simulate(_flex(tmp_path, drive, f'[sensor]\nat = "{at}"'), "hsia")
    twist = np.max(np.abs(res.y - res.q))
    if at == "link":
        assert twist == 0.0
    else:
        assert twist > 2e-6  # tau_s / K: the spring carries the arm's ~20 N m friction


@pytest.mark.parametrize(
    "extra", ["", "[actuator]\ndelay = 5e-4\nbandwidth = 2000.0", '[sensor]\nat = "link"']
)
def test_the_two_engines_agree_on_the_drive_train(tmp_path, extra):
    """A damped, backlashed drive (K = 1e6, a gap of 1e-3 rad) under sim-one's stick-slip
    friction, with a delay and a torque loop or the encoder on the link: the compiled plant
    and the Python one step the same events (measured: equal to the bit on this arm)."""
    drive = "stiffness = 1e6\nmotor_inertia = 1.0\ndamping = 141.0\nbacklash = 1e-3"
    sc = _flex(tmp_path, drive, extra, duration=0.6)  # the breakaway, the gap closing
    a = simulate(sc, "tsm")
    b = simulate(sc, "tsm", engine="python")
    assert (a.engine, b.engine) == ("compiled", "python")
    assert np.max(np.abs(a.q - b.q)) < 1e-9
    assert np.max(np.abs(a.y - b.y)) < 1e-9


@pytest.mark.parametrize(
    "drive, extra, says",
    [
        ("stiffness = -1.0\nmotor_inertia = 0.1", "", "drive.stiffness: must be > 0"),
        ("stiffness = 0.0\nmotor_inertia = 0.1", "", "drive.stiffness: must be > 0"),
        ("stiffness = 1e4\nmotor_inertia = 0.1\nbacklash = -1e-3", "", "drive.backlash"),
        ("stiffness = [1e4, 2e4]\nmotor_inertia = 0.1", "", "drive.stiffness: must be a number"),
        ("stiffness = 1e4\nmotor_inertia = 0.0", "", "drive.motor_inertia: must be > 0"),
        ("stiffness = 1e4\nmotor_inertia = 0.1\ngear_ratio = 0", "", "drive.gear_ratio"),
        ("stiffness = 1e4\nmotor_inertia = 0.1\ndamping = -1", "", "drive.damping: must be >= 0"),
        ("stiffness = 1e4\nmotor_inertia = 0.1\nspring = 1", "", "drive.spring: unknown key"),
        ("stiffness = 1e4\nmotor_inertia = 0.1", "[robot]\narmature = 0.2", "set robot.armature"),
        ("stiffness = 1e4\nmotor_inertia = 0.1", "moreau", "rk4-events"),
        ("stiffness = 1e4\nmotor_inertia = 0.1", '[sensor]\nat = "shaft"', "sensor.at"),
        ("stiffness = 1e7\nmotor_inertia = 0.1", "", "plant.step: 0.001 s is past RK4's"),
    ],
)
def test_bad_drive_keys_are_one_line_naming_the_key(tmp_path, drive, extra, says):
    plant = 'integrator = "moreau"\nstep = 1e-4' if extra == "moreau" else "step = 1e-3"
    with pytest.raises(ScenarioError) as err:
        _flex(tmp_path, drive, "" if extra == "moreau" else extra, plant)
    message = str(err.value)
    assert says in message, message
    assert "\n" not in message


def test_scara_flex_keeps_hsia_last_and_takes_the_proposed_laws_margin():
    """The finding of docs/experiments.md: on the SCARA with its harmonic drives and a
    one-period delay, Hsia's law is still the worst on both axes by a factor of 4 or more,
    but the proposed law's margin over Jin's shrinks on both axes and is gone on Y (measured:
    Jin / proposed 4.3 and 3.6 on scara-circle, 1.20 and 0.88 on scara-flex)."""
    from tdetsm_cli.loop.engines import run_controllers

    margins = {}
    for name in ("scara-circle", "scara-flex"):
        rms = {c: r.rms() for c, r in run_controllers(load_scenario(name)).items()}
        assert np.all(rms["hsia"] > 4.0 * rms["jin"]) and np.all(rms["hsia"] > rms["tsm"])
        margins[name] = rms["jin"] / rms["tsm"]
    assert np.all(margins["scara-flex"] < 0.5 * margins["scara-circle"]), margins
    assert margins["scara-flex"][1] < 1.0 < margins["scara-flex"][0], margins


def test_the_teeth_push_and_never_pull():
    """A link thrown at 1 rad/s onto a locked motor through a damped contact (zeta = 0.2):
    the contact torque keeps the sign of its side at every sample, c tau_s >= 0, and the
    contact opens while the twist is still past b/2 (the damper would have pulled)."""
    robot, inertia = _arm()
    stiffness = 1e4
    damping = 0.4 * math.sqrt(stiffness * inertia)
    drive = Drive(
        np.full(1, stiffness), np.full(1, 0.1), np.ones(1), np.ones(1), np.full(1, damping)
    )
    plant = DrivePlant(robot, LOCKED, Disturbance(()), drive, 1e-5)
    plant.reset(np.zeros(1), np.ones(1), 0.0, theta=np.zeros(1), omega=np.zeros(1))
    opened_past_the_edge = False
    contact = 0.0
    for _ in range(3000):
        plant.advance(np.zeros(1), 10)
        c = plant._modes.contact[0]
        assert c * plant.spring_torque()[0] >= 0.0
        if contact != 0.0 and c == 0.0 and abs(plant.theta[0] - plant.q[0]) > 0.05:
            opened_past_the_edge = True
        contact = c
    assert opened_past_the_edge


def test_the_step_check_sees_the_coupled_and_the_damped_modes(tmp_path):
    """Refused where RK4 amplifies a mode of the whole link-motor system: sim-two's two
    coupled joints (K = 2e6, J = 10: the coupled mode is 3443 rad/s, a joint's own estimate
    sqrt(K (1/J + 1/M_ii)) 1483, so 1 ms would pass a per-joint check and blow up), and a
    damped single joint inside both the undamped and the decay limits (h w = 2.7, zeta =
    0.5: |R| = 1.1).  "auto" runs both."""
    two = tmp_path / "two.toml"
    body = "[drive]\nstiffness = [2e6, 2e6]\nmotor_inertia = [10.0, 10.0]\n[startup]\nhold = 0.2\n"
    two.write_text(f'extends = "sim-two"\n{body}[run]\nduration = 0.5\n[plant]\nstep = 1e-3\n')
    with pytest.raises(ScenarioError, match=r"plant.step: 0.001 s is past RK4's stability"):
        load_scenario(two)
    two.write_text(f'extends = "sim-two"\n{body}[run]\nduration = 0.5\n[plant]\nstep = "auto"\n')
    assert np.all(np.isfinite(simulate(load_scenario(two), "hsia").q))
    drive = f"stiffness = {2700.0**2 / 2}\nmotor_inertia = 1.0\ndamping = 1350.0"
    smooth = "[friction]\ncoulomb = 0.0\nstatic = 0.0"
    with pytest.raises(ScenarioError, match=r"grows 1.1x a step"):
        _flex(tmp_path, drive, smooth, "step = 1e-3")


def test_lemma2_with_a_drive_train_counts_the_motor_alone():
    """Above the transmission's modes the TDE accelerates the motor's J alone: with
    J = 0.2 < M_bar / 2 = 0.5 the condition fails (|1 - 1.0 / 0.2| = 4), as the run does,
    though M + J alone would pass it (0.17)."""
    from tdetsm_cli.model.condition import tde_condition

    sc = load_scenario(
        "sim-one",
        {
            "drive.stiffness": 1e6,
            "drive.motor_inertia": 0.2,
            "control.m_bar": 1.0,
            "plant.step": "auto",
        },
    )
    assert tde_condition(sc)["max"] == pytest.approx(4.0)
