"""The event-located RK4 plant (tdetsm_cli/plant/eventplant.py): the friction invariants hold,
events land where closed forms put them, and it is the limit the first-order Moreau scheme
tends to."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from tdetsm_cli.model.disturbance import Disturbance
from tdetsm_cli.model.friction import JointFriction
from tdetsm_cli.model.robots import load_robot
from tdetsm_cli.plant.eventplant import EventPlant
from tdetsm_cli.plant.plant import Plant

L = 1e-3


def fr(B, Fc, Fs, vs=0.01):
    n = np.atleast_1d(Fc).shape[0]

    def a(x):
        return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()

    return JointFriction(a(B), a(Fc), a(Fs), a(vs))


def test_stiction_holds_bit_for_bit():
    """Below breakaway a joint never moves by a bit, on a free rotor and on the coupled 2-DOF
    arm held against gravity (G(0) = [29.4, 9.8] N m < F_s = [40, 15])."""
    p = EventPlant(load_robot("single_arm", gravity=0.0), fr(0.5, 7.0, 10.0), Disturbance(), L)
    p.reset(np.array([0.3]), np.zeros(1), 0.0)
    for _ in range(2000):
        p.advance(np.array([9.0]), 1)
        assert p.q[0] == 0.3 and p.v[0] == 0.0 and p.stuck[0]
    arm = load_robot("planar_2dof", gravity=9.8)
    p = EventPlant(arm, fr([0, 0], [30.0, 12.0], [40.0, 15.0]), Disturbance(), L)
    p.reset(np.zeros(2), np.zeros(2), 0.0)
    for _ in range(1000):
        p.advance(np.zeros(2), 1)
        assert np.all(p.q == 0.0) and np.all(p.v == 0.0)


def test_breakaway_at_the_static_level():
    """A torque ramp held per period: the rotor starts in the first period whose torque exceeds
    F_s, and not before."""
    p = EventPlant(load_robot("single_arm", gravity=0.0), fr(0.0, 7.0, 10.0), Disturbance(), L)
    p.reset(np.zeros(1), np.zeros(1), 0.0)
    for k in range(2000):
        tau = 0.01 * k  # N m
        p.advance(np.array([tau]), 1)
        if p.v[0] != 0.0:
            break
    assert 10.0 < tau <= 10.0 + 0.01 + 1e-9


@pytest.mark.parametrize("v0", [2.0, -1.3])
def test_coulomb_stop_located_in_time(v0):
    """Pure Coulomb friction on a free rotor (I = 1): v = v0 - F_c t sgn(v0) exactly (RK4 is
    exact for constant acceleration), and the stop at |v0| / F_c is located to 1e-9 s: the
    position at rest equals v0^2 / (2 F_c) to 1e-9 m."""
    robot = load_robot("single_arm", gravity=0.0)
    inertia = float(pin.crba(robot.model, robot.model.createData(), np.zeros(1))[0, 0])
    p = EventPlant(robot, fr(0.0, 5.0, 5.0), Disturbance(), L)
    p.reset(np.zeros(1), np.array([v0]), 0.0)
    for k in range(1, 600):
        p.advance(np.zeros(1), 1)
        t = k * L
        expect = v0 - math.copysign(5.0 / inertia * t, v0)
        if expect * v0 > 0:
            assert p.v[0] == pytest.approx(expect, rel=0, abs=1e-12)
    assert p.v[0] == 0.0 and p.stuck[0]
    assert p.q[0] == pytest.approx(v0 * abs(v0) * inertia / (2 * 5.0), rel=0, abs=1e-9)


@pytest.mark.parametrize("robot_name", ["planar_2dof", "puma3"])
def test_energy_fourth_order_without_friction(robot_name):
    """Frictionless, unactuated: the energy error over 1 s is below 1e-6 of the kinetic
    energy's range at h = 1 ms, and halving h cuts it by at least 8x (RK4: 16x)."""
    robot = load_robot(robot_name, gravity=9.81)
    n = robot.n
    drift = []
    for steps in (1, 2):
        p = EventPlant(robot, JointFriction.none(n), Disturbance(), L / steps)
        p.reset(np.full(n, 0.4), np.zeros(n), 0.0)
        data = robot.model.createData()

        def energy():
            return pin.computeKineticEnergy(
                robot.model, data, p.q, p.v
            ) + pin.computePotentialEnergy(robot.model, data, p.q)

        e0 = energy()
        errs, kes = [], []
        for _ in range(1000):
            p.advance(np.zeros(n), steps)
            errs.append(abs(energy() - e0))
            kes.append(pin.computeKineticEnergy(robot.model, data, p.q, p.v))
        drift.append(max(errs) / max(kes))
    assert drift[0] < 1e-6 and drift[0] > 8 * drift[1], drift


def test_friction_only_dissipates():
    robot = load_robot("planar_2dof", gravity=9.8)
    p = EventPlant(robot, fr([0.5, 0.5], [3.0, 2.0], [4.0, 2.5]), Disturbance(), L)
    p.reset(np.array([0.5, -0.5]), np.zeros(2), 0.0)
    data = robot.model.createData()

    def energy():
        return pin.computeKineticEnergy(robot.model, data, p.q, p.v) + pin.computePotentialEnergy(
            robot.model, data, p.q
        )

    e = [energy()]
    for _ in range(3000):
        p.advance(np.zeros(2), 1)
        e.append(energy())
    # RK4's own energy error at this step is < 1e-6 J (test above): friction only removes energy
    assert np.all(np.diff(e) < 1e-6) and e[-1] < e[0] - 1.0


def _stick_slip(plant_cls, steps):
    """The stick-slip pendulum of the Moreau convergence test (tests/test_friction.py)."""
    robot = load_robot("single_arm", gravity=9.8)
    p = plant_cls(robot, fr(0.5, 7.0, 10.0, 0.05), Disturbance(), L / steps)
    p.reset(np.zeros(1), np.zeros(1), 0.0)
    q = []
    for k in range(2000):
        p.advance(np.array([12.0 * math.sin(2.0 * math.pi * 2.0 * k * L)]), steps)
        q.append(p.q[0])
    return np.array(q)


def test_event_rk4_is_the_limit_of_the_moreau_scheme():
    """With stick and slip (sticking ~7 times in 2 s) the event RK4 at one step per period
    agrees with itself at 4 steps per period to 1e-7 of the motion's range (RK4's O(h^4)
    error at 1 ms through the Stribeck drop, v_s = 0.05 rad/s), and the first-order Moreau
    scheme approaches it as its step shrinks: its error falls by >= 1.6x per halving."""
    ref = _stick_slip(EventPlant, 1)
    fine = _stick_slip(EventPlant, 4)
    assert np.max(np.abs(ref - fine)) < 1e-7 * np.ptp(ref)
    errs = [np.max(np.abs(_stick_slip(Plant, s) - ref)) for s in (4, 8, 16)]
    assert errs[0] > 1.6 * errs[1] > 1.6 * 1.6 * errs[2], errs


def test_fallback_to_moreau_keeps_the_physics(monkeypatch):
    """With the event budget at zero every event hands the rest of its period to the Moreau
    scheme: the Coulomb stop still ends exactly at rest, near v0^2 / (2 F_c) (within the
    fallback's first-order error, 1e-5 m at 10 us steps), and then holds bit for bit."""
    import tdetsm_cli.plant.eventplant as ev

    monkeypatch.setattr(ev, "MAX_EVENTS", 0)
    p = EventPlant(load_robot("single_arm", gravity=0.0), fr(0.0, 5.0, 5.0), Disturbance(), L)
    v0 = 2.0025  # stops at t = v0 / F_c = 0.4005 s, inside a period
    p.reset(np.zeros(1), np.array([v0]), 0.0)
    for _ in range(500):
        p.advance(np.zeros(1), 1)
    assert p.fallbacks >= 1 and p.v[0] == 0.0
    assert p.q[0] == pytest.approx(v0 * v0 / (2 * 5.0), rel=0, abs=1e-5)
    q = p.q[0]
    for _ in range(100):
        p.advance(np.array([4.0]), 1)
        assert p.q[0] == q
