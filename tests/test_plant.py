"""The plant (tdetsm_cli/plant/plant.py): energy behaviour, the disturbance sign, PeriodTorques.

Tolerances are stated, with their justification, next to each comparison.  The energy scale
used for relative tolerances is the kinetic energy exchanged during the run (max KE), which
does not depend on the arbitrary zero of the potential energy.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pinocchio as pin
import pytest

from tdetsm_cli.model.disturbance import Constant, Disturbance, Spring
from tdetsm_cli.model.friction import JointFriction
from tdetsm_cli.model.robots import load_robot
from tdetsm_cli.plant.plant import Plant

G_PAPER = 9.8  # m/s^2
PERIOD = 1e-3  # control period, s
T_END = 2.0  # s

# Released at rest from a non-equilibrium configuration.
START = {"planar_2dof": [0.3, -0.5], "puma3": [0.4, 0.3, -0.8]}


def run_energy(robot_name: str, h: float, fr: JointFriction | None = None):
    """Zero torque for T_END; returns (E0, energies at each period end, max KE)."""
    robot = load_robot(robot_name, gravity=G_PAPER)
    n = robot.n
    plant = Plant(robot, JointFriction.none(n) if fr is None else fr, Disturbance(), h)
    plant.reset(np.array(START[robot_name]), np.zeros(n), 0.0)
    steps = int(round(PERIOD / h))
    E0 = plant.energy()
    E, ke = [], []
    for _ in range(int(round(T_END / PERIOD))):
        plant.advance(np.zeros(n), steps)
        E.append(plant.energy())
        ke.append(pin.computeKineticEnergy(plant.model, plant.data, plant.q, plant.v))
    return E0, np.array(E), max(ke)


@functools.cache
def frictionless_drift(robot_name: str, h: float) -> tuple[float, float]:
    """(max |E - E0|, max KE) of the frictionless, torque-free run: the integrator's
    energy fluctuation at this step (shared by tests 1 and 2)."""
    E0, E, ke_max = run_energy(robot_name, h)
    return float(np.max(np.abs(E - E0))), float(ke_max)


# --------------------------------------------------------------------------------------------
# 1. Energy conservation without friction or control
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_name", ["planar_2dof", "puma3"])
def test_energy_conserved_without_friction(robot_name):
    drift_fine, ke_max = frictionless_drift(robot_name, 1e-4)
    drift_coarse, _ = frictionless_drift(robot_name, 4e-4)
    assert ke_max > 1.0  # the arm really swings (J): the test is not vacuous
    # Symplectic Euler: the energy error is bounded and O(h), no secular drift.  Measured
    # max |E - E0| / max KE at h = 1e-4: 3.9e-4 (planar_2dof), 8.8e-4 (puma3); allow 2e-3.
    assert drift_fine / ke_max < 2e-3
    # First order: quartering h should quarter the fluctuation (measured ratio 4.0); require
    # at least 3x, which a scheme that is not convergent in energy (or O(h^0.5)) would miss.
    assert drift_coarse >= 3.0 * drift_fine


# --------------------------------------------------------------------------------------------
# 2. Friction on, no torque: energy never rises, and ends lower
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_name", ["planar_2dof", "puma3"])
def test_friction_only_dissipates(robot_name):
    h = 1e-4
    n = len(START[robot_name])
    fr = JointFriction(
        viscous=np.full(n, 0.5),
        coulomb=np.full(n, 1.0),
        static=np.full(n, 1.5),
        stribeck_velocity=np.full(n, 0.1),
    )
    E0, E, _ = run_energy(robot_name, h, fr)
    bound, _ke_max = frictionless_drift(robot_name, h)
    # Friction never adds energy; what the measured energy may still do is fluctuate by the
    # integrator's O(h) amount, bounded by the frictionless run's max |E - E0| at this h.
    assert np.max(E) <= E0 + bound
    # and it ends clearly lower: by much more than that fluctuation (at least 10x it).
    assert E[-1] < E0 - 10.0 * bound


# --------------------------------------------------------------------------------------------
# 3. Disturbance sign: M qdd + ... + tau_d = tau
# --------------------------------------------------------------------------------------------


def free_rotor_plant(disturbance: Disturbance, h: float) -> Plant:
    return Plant(load_robot("single_arm", gravity=0.0), JointFriction.none(1), disturbance, h)


def test_constant_disturbance_equal_to_tau_cancels_it():
    tau = np.array([2.5])
    plant = free_rotor_plant(Disturbance(terms=(Constant(value=np.array([2.5])),)), 1e-4)
    q0 = np.array([0.3])
    plant.reset(q0, np.zeros(1), 0.0)
    for _ in range(500):
        pt = plant.advance(tau, 10)
        # tau - tau_d is exactly 0.0, so the rotor stays exactly at rest (a flipped sign would
        # accelerate it at 2 tau / I = 5 rad/s^2).
        assert plant.v[0] == 0.0 and plant.q[0] == q0[0]
        assert pt.tau_d[0] == 2.5
    # the opposite disturbance doubles the drive instead: v = 2 tau t / I after 0.1 s
    plant = free_rotor_plant(Disturbance(terms=(Constant(value=np.array([-2.5])),)), 1e-4)
    plant.reset(q0, np.zeros(1), 0.0)
    for _ in range(100):
        plant.advance(tau, 10)
    # I = 1 up to one ulp, constant acceleration integrates exactly: rtol 1e-12
    assert plant.v[0] == pytest.approx(2 * 2.5 * 0.1, rel=1e-12, abs=0.0)


def test_spring_disturbance_is_restoring():
    K = 10.0  # N m/rad; free rotor, I = 1 kg m^2: omega = sqrt(K / I)
    h, L = 1e-4, 10
    plant = free_rotor_plant(
        Disturbance(terms=(Spring(stiffness=np.array([K]), rest=np.zeros(1)),)), h
    )
    plant.reset(np.array([0.1]), np.zeros(1), 0.0)
    n_periods = 6000  # 6 s, about three oscillation periods
    t = np.empty(n_periods + 1)
    q = np.empty(n_periods + 1)
    t[0], q[0] = 0.0, 0.1
    for k in range(n_periods):
        plant.advance(np.zeros(1), L)
        t[k + 1], q[k + 1] = plant.t, plant.q[0]
    # restoring: released at +0.1 it first moves toward 0 (an anti-spring would run away)
    assert q[1] < q[0]
    assert np.max(np.abs(q)) <= 0.1 * (1 + 1e-3)  # bounded by the release amplitude (+O(h))
    assert np.min(q) < -0.099  # swings through to the other side: oscillates about 0
    # period from downward zero crossings (linear interpolation between 1 ms samples; q is
    # nearly linear at a crossing, so the interpolation error is ~1e-9 s)
    down = np.flatnonzero((q[:-1] > 0.0) & (q[1:] <= 0.0))
    assert len(down) >= 2
    tc = t[down] - q[down] * (t[down + 1] - t[down]) / (q[down + 1] - q[down])
    period = np.diff(tc).mean()
    expected = 2.0 * math.pi / math.sqrt(K / 1.0)
    # symplectic Euler shifts the frequency by (omega h)^2 / 24 ~ 4e-8 relative; allow 1e-4.
    assert period == pytest.approx(expected, rel=1e-4, abs=0.0)


# --------------------------------------------------------------------------------------------
# 4. PeriodTorques over pure sliding
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("v0", [4.0, -3.0])
def test_period_torques_pure_sliding(v0):
    Fc, Fs, vs, B = 2.0, 3.0, 0.05, 0.5  # |v| >= 2 rad/s = 40 v_s: Stribeck term ~exp(-1600)
    h, L = 1e-4, 10
    robot = load_robot("single_arm", gravity=0.0)
    I = float(pin.crba(robot.model, robot.model.createData(), np.zeros(1))[0, 0])
    fr = JointFriction(np.array([B]), np.array([Fc]), np.array([Fs]), np.array([vs]))
    plant = Plant(robot, fr, Disturbance(), h)
    plant.reset(np.zeros(1), np.array([v0]), 0.0)
    tau = np.array([0.7])
    for _ in range(200):
        q_start, v_start = plant.q[0], plant.v[0]
        pt = plant.advance(tau, L)
        assert np.sign(plant.v[0]) == np.sign(v0)  # pure sliding throughout
        T = L * h
        v_mean = (plant.q[0] - q_start) / T  # mean of the end-of-step velocities exactly
        # eq. (1): dry friction opposes motion, so dry = +F_c when v > 0.  Round-off of the
        # impulse sum / T ~ 1e-12 N m: atol 1e-9.
        assert pt.dry[0] == pytest.approx(np.sign(v0) * Fc, rel=0.0, abs=1e-9)
        # viscous = B * mean velocity; q_end - q_start = h sum(v_next) up to round-off of q
        # (|q| <= 1, eps / T ~ 2e-13 rad/s): atol 1e-9 N m.
        assert pt.viscous[0] == pytest.approx(B * v_mean, rel=0.0, abs=1e-9)
        # the period's momentum balance with eq. (1) signs: I dv/T = tau - dry - viscous - tau_d
        np.testing.assert_allclose(
            I * (plant.v[0] - v_start) / T,
            tau[0] - pt.dry[0] - pt.viscous[0] - pt.tau_d[0],
            rtol=0.0,
            atol=1e-9,
        )
        assert pt.tau_d[0] == 0.0
