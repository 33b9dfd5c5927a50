"""The plant: Pinocchio rigid-body dynamics with the friction and disturbance layers.

One plant step of length h (the step divides the control period; the torque is held over
the period, a zero-order hold):

    v_free = v + h * aba(q, v, tau - tau_d(t, q, v))       rigid body, armature included
    M(q) (v_next - v_free) = p                              friction impulse, set-valued
    q_next = q + h * v_next                                 (friction.py)

a semi-implicit (symplectic) Euler step with implicit friction: first order in h, stuck
joints exactly at rest, friction never adding energy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..model.disturbance import Disturbance
from ..model.friction import FrictionSolver, JointFriction
from ..model.robots import Robot


@dataclass
class PeriodTorques:
    """Friction and disturbance torques averaged over one control period, N m, eq. (1) signs.

    dry : Coulomb/stiction torque F_dry (opposes motion), viscous : B qdot, tau_d : disturbance.
    """

    dry: np.ndarray
    viscous: np.ndarray
    tau_d: np.ndarray


@dataclass
class Plant:
    """State (t, q, v) of one arm, advanced by ``advance(tau, steps)``."""

    robot: Robot
    friction: JointFriction
    disturbance: Disturbance
    h: float
    t: float = 0.0
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))  # initial state: empty = zeros
    v: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self):
        self.model = self.robot.model
        self.data = self.model.createData()
        n = self.robot.n
        self.q = np.zeros(n) if len(self.q) == 0 else np.array(self.q, dtype=float)
        self.v = np.zeros(n) if len(self.v) == 0 else np.array(self.v, dtype=float)
        self.stuck = self.v == 0.0
        self.solver = FrictionSolver(self.friction, self.h)
        self._solvers: dict[float, FrictionSolver] = {}
        self.profile = False  # when True, advance() adds its wall time to self.timings
        self.timings = {"dynamics": 0.0, "friction": 0.0}

    def reset(self, q: np.ndarray, v: np.ndarray, t: float) -> None:
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)
        self.t = float(t)
        self.stuck = self.v == 0.0

    def advance(self, tau, steps: int, h: float | None = None) -> PeriodTorques:
        """Hold ``tau`` (N m, or an actuator.Torque, taken at each step's start) for ``steps``
        plant steps of h (the plant step unless given); return the mean torques over them."""
        model, data, n = self.model, self.data, self.robot.n
        h = self.h if h is None else h
        felt = (lambda t: tau) if type(tau) is np.ndarray else tau.at
        if h != self.h and h not in self._solvers:  # a piece of a delayed period
            self._solvers[h] = FrictionSolver(self.friction, h)
        solve = (self.solver if h == self.h else self._solvers[h]).solve
        disturbance = self.disturbance.torque
        q, v, t0 = self.q, self.v, self.t
        vl, ql = v.tolist(), q.tolist()
        stuck = self.stuck.tolist()
        dry = [0.0] * n
        visc = [0.0] * n
        dist = np.zeros(n)
        prof = self.profile
        clock = time.perf_counter
        for k in range(steps):
            c0 = clock() if prof else 0.0
            tau_d = disturbance(t0 + k * h, q, v)
            a = pin.aba(model, data, q, v, felt(t0 + k * h) - tau_d).tolist()
            M = pin.crba(model, data, q).tolist()  # upper triangle
            v_free = [vl[i] + h * a[i] for i in range(n)]
            c1 = clock() if prof else 0.0
            vl, p_dry, p_visc = solve(vl, v_free, M, stuck)
            if prof:
                c2 = clock()
                self.timings["dynamics"] += c1 - c0
                self.timings["friction"] += c2 - c1
            stuck = [x == 0.0 for x in vl]
            ql = [ql[i] + h * vl[i] for i in range(n)]
            for i in range(n):
                dry[i] -= p_dry[i]
                visc[i] -= p_visc[i]
            dist += tau_d
            q, v = np.array(ql), np.array(vl)
        self.q, self.v, self.t = q, v, t0 + steps * h
        self.stuck = np.array(stuck)
        T = steps * h
        return PeriodTorques(dry=np.array(dry) / T, viscous=np.array(visc) / T, tau_d=dist / steps)

    def energy(self) -> float:
        """Kinetic plus gravitational potential energy, J."""
        ke = pin.computeKineticEnergy(self.model, self.data, self.q, self.v)
        pe = pin.computePotentialEnergy(self.model, self.data, self.q)
        return ke + pe
