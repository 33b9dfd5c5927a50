"""The actuator's timing and torque loop, and the sensor's latency (actuator.py, sensors.py).

The torque loop's step response is held to its closed form; both engines are held to each
other on every new effect; the keys are checked like every other.  The stability of delayed
loops against the spectral radius of the discrete closed loop is tests/test_timing.py."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tdetsm_cli.errors import ScenarioError
from tdetsm_cli.loop.engines import simulate
from tdetsm_cli.model.actuator import Actuator
from tdetsm_cli.scenario.scenarios import load_scenario

PERIOD = 1e-3
TAU_C = 2.0  # N m, the step


def _free_joint(tmp_path, actuator: str, sensor: str = "") -> object:
    """single_arm without gravity or friction: I qdd = tau, I from the URDF."""
    path = tmp_path / "free.toml"
    path.write_text(
        f"""
[robot]
urdf = "single_arm"
gravity = 0.0
[friction]
viscous = 0.0
coulomb = 0.0
static = 0.0
[sensor]
noise = "none"
{sensor}
[actuator]
torque_limit = "none"
{actuator}
[control]
period = {PERIOD}
k_p = 100.0
k_d = 20.0
m_bar = 0.5
controllers = ["hsia"]
[plant]
step = 1e-4
[startup]
hold = 0.0
[trajectory]
kind = "decaying_sine"
amplitude = 0.0
period = 1.0
[run]
duration = 0.1
[report]
divergence_error = 1e6
"""
    )
    return load_scenario(path)


class Step:
    """A constant torque from the first instant on: the step of the torque loop."""

    def reset(self, y, tau0):
        pass

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        return np.full(len(y), TAU_C)


def _inertia(sc) -> float:
    import pinocchio as pin

    data = sc.robot.model.createData()
    return float(pin.crba(sc.robot.model, data, np.zeros(1))[0, 0])


@pytest.mark.parametrize("engine", ["auto", "python"])
@pytest.mark.parametrize("delay", [0.0, 0.5 * PERIOD])
def test_torque_loop_step_response_has_time_constant_one_over_bandwidth(tmp_path, engine, delay):
    """tau_dot = w_a (tau_c - tau) from rest: I v(t) / tau_c = s - (1 - exp(-w_a s)) / w_a,
    s = t - delay.  The time constant solved from each logged velocity is 1 / w_a to 1e-6
    (measured: 4e-9 at worst; what remains is RK4's quadrature of the exponential,
    (w_a h)^4 / 2880 ~ 2e-10 per step at w_a h = 0.05, and the solve's round-off)."""
    w_a = 500.0
    sc = _free_joint(tmp_path, f"bandwidth = {w_a}\ndelay = {delay}")
    res = simulate(sc, Step(), engine=engine)
    inertia = _inertia(sc)
    for k in (3, 5, 10, 40, 90):  # from 0.6 to 45 time constants
        s, v = res.t[k] - delay, res.qd[k, 0] * inertia / TAU_C
        tc = brentq(lambda x: s - x * (1.0 - math.exp(-s / x)) - v, 1e-5, 1.0, xtol=1e-15)
        assert abs(tc * w_a - 1.0) < 1e-6, (k, tc * w_a - 1.0)


@pytest.mark.parametrize(
    "keys",
    [
        {"actuator.delay": 0.35e-3},
        {"actuator.delay": 1.6e-3, "actuator.bandwidth": 3000.0},
        {"actuator.bandwidth": 2000.0},
        {"sensor.latency": 2e-3},
        {"actuator.delay": 2e-3, "sensor.latency": 1e-3},
    ],
)
def test_the_two_engines_agree_on_the_new_effects(keys):
    """sim-two (two joints, Coulomb friction, noise) with each effect on: the compiled and the
    Python engines step the same pieces and agree as they do without (measured: 2.5e-11 rad
    at most, where quantization and stick-slip amplify round-off; 4e-14 with the effects
    off).  M_bar is 0.3 of the paper's [0.4, 0.2]: the paper's diverges behind a delay of
    0.4 L or more (tests/test_timing.py: the bound on M_bar halves from no delay to 2 L)."""
    sc = load_scenario("sim-two", {"run.duration": 1.0, "control.m_bar": [0.12, 0.06], **keys})
    a = simulate(sc, "tsm", engine="auto")
    b = simulate(sc, "tsm", engine="python")
    assert a.engine != b.engine
    assert np.max(np.abs(a.q - b.q)) < 1e-9
    assert np.allclose(a.rms(), b.rms(), rtol=1e-6)


def test_with_the_effects_off_a_run_is_the_ideal_one_to_the_bit():
    """delay = 0 and latency = 0 written out are the defaults: the same numbers, bit for bit."""
    a = simulate(load_scenario("sim-two", {"run.duration": 0.5}), "tsm")
    b = simulate(
        load_scenario(
            "sim-two", {"run.duration": 0.5, "actuator.delay": 0.0, "sensor.latency": 0.0}
        ),
        "tsm",
    )
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_tau_prev_is_the_controllers_own_output_not_the_felt_torque():
    """With a delay the arm feels older torques; the controller is handed its own last
    (saturated) output, which is what ``tau`` logs."""
    seen = []

    class Spy(Step):
        def step(self, y, q_d, qd_d, qdd_d, tau_prev):
            seen.append(np.array(tau_prev))
            return np.full(len(y), float(len(seen)))

    sc = load_scenario(
        "sim-two", {"run.duration": 0.01, "actuator.delay": 1.5e-3, "startup.hold": 0.0}
    )
    res = simulate(sc, Spy())
    assert np.array_equal(np.array(seen[1:]), res.tau[:-1])


def test_a_delayed_period_splits_where_the_delay_says():
    act = Actuator(np.full(1, np.inf), delay=1.25e-3)
    plan = act.schedule(1e-3, 1e-4)
    assert plan.lag == 1
    assert plan.early is not None
    (n1, h1), (n2, h2) = plan.early, plan.late
    assert n1 * h1 == pytest.approx(0.25e-3) and n2 * h2 == pytest.approx(0.75e-3)
    assert h1 <= 1e-4 and h2 <= 1e-4 and (n1, n2) == (3, 8)
    whole = Actuator(np.full(1, np.inf), delay=2e-3).schedule(1e-3, 1e-4)
    assert (whole.lag, whole.early, whole.late) == (2, None, (10, 1e-4))


@pytest.mark.parametrize(
    "key, value, says",
    [
        ("actuator.delay", -1e-4, "actuator.delay: must be in [0, 0.002]"),
        ("actuator.delay", 2.1e-3, "actuator.delay: must be in [0, 0.002]"),
        ("actuator.delay", "long", "actuator.delay: must be a number"),
        ("sensor.latency", 1.5e-3, "sensor.latency: must be a whole number of control periods"),
        ("sensor.latency", -1e-3, "sensor.latency: must be in [0, 1]"),
        ("actuator.bandwidth", 5.0, "actuator.bandwidth: must be >= 10"),
        ("actuator.bandwidth", math.inf, "actuator.bandwidth: must be finite"),
        ("actuator.bandwidth", math.nan, "actuator.bandwidth: must be finite"),
    ],
)
def test_bad_timing_is_one_line_naming_the_key(key, value, says):
    with pytest.raises(ScenarioError) as err:
        load_scenario("sim-two", {key: value})
    message = str(err.value)
    assert says in message, message
    assert "\n" not in message


def test_a_latency_longer_than_the_run_reads_the_start_pose_throughout():
    """0.5 s of latency on a 0.01 s run: every sample reads the start pose, on both engines
    alike (the compiled loop once refused it with a traceback)."""
    sc = load_scenario("sim-one", {"run.duration": 0.01, "sensor.latency": 0.5})
    a, b = simulate(sc, "tsm"), simulate(sc, "tsm", engine="python")
    assert np.all(a.y == a.y[0]) and np.array_equal(a.y, b.y)
    assert np.max(np.abs(a.q - b.q)) < 1e-12
