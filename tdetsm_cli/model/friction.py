"""Joint friction: viscous, Coulomb, and stiction with a Stribeck curve (stick-slip).

Friction enters the velocity step of the plant as an impulse, solved implicitly and
set-valued (Moreau-Jean time stepping).  Over one plant step h:

    M(q) (v_next - v_free) = p,        v_free = v + h * aba(q, v, tau - tau_d)

and for each joint i, with the dry-friction level F_i,

    sliding:  p_i = -h B_i v_next_i - h F_i sgn(v_next_i)          (v_next_i != 0)
    stuck:    v_next_i = 0,  |p_i| <= h F_i                         (p_i is whatever holds it)

The level is the static (breakaway) torque F_s for a joint that was at rest, or whose velocity
passes through zero in this step, and the Stribeck curve for a joint that keeps sliding in
the direction it had (evaluated at the step's initial speed):

    F(v) = F_c + (F_s - F_c) exp(-(v / v_s)^2)

The friction impulse never points along v_next, so it never adds kinetic energy
(KE_next - KE_free = p . v_next - p^T M^-1 p / 2 <= 0).  Joints couple through M; the problem
is solved exactly by an active-set iteration over the joint modes (stuck, sliding + or -),
warm-started from the previous step's modes: given the modes, the sliding velocities solve
one small linear system; a sliding joint whose velocity comes out with the wrong sign sticks,
a stuck joint whose holding impulse exceeds h F_s breaks away.  A joint without dry friction
(F_c = F_s = 0) has no mode: its velocity is what the linear system gives, whatever its sign.
Should those flips go round in a circle, every assignment of modes to the joints with dry
friction is tried in a fixed order (3^m small solves for m such joints, rare).  Should
none be consistent (the hysteresis F_s > F(v) can make coupled joints' conditions contradict
each other), each joint's level is fixed whatever its mode, which makes the conditions those of
a strictly convex problem with exactly one solution, and the search is run again.  Where
round-off leaves every assignment of that problem inconsistent by a hair (a joint at the very
edge of sticking), the least inconsistent one is its solution (``CONVEX_TOLERANCE``).  A stuck
joint's velocity is exactly zero, so its position does not move by a single bit.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .._core import CONVEX_TOLERANCE as _CONVEX_TOLERANCE


@dataclass(frozen=True)
class JointFriction:
    """Per-joint friction parameters, SI units, each an (n,) array.

    viscous : B, N m s/rad.
    coulomb : F_c, kinetic (sliding) level, N m.
    static : F_s >= F_c, breakaway level, N m.
    stribeck_velocity : v_s > 0, rad/s: how fast the level falls from F_s to F_c.
    """

    viscous: np.ndarray
    coulomb: np.ndarray
    static: np.ndarray
    stribeck_velocity: np.ndarray

    # whether any joint's breakaway level is above its sliding level (else F(v) = F_c)
    has_stribeck: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "has_stribeck", bool(np.any(self.static > self.coulomb)))

    @classmethod
    def none(cls, n: int) -> JointFriction:
        z = np.zeros(n)
        return cls(z, z.copy(), z.copy(), np.ones(n))

    def sliding_level(self, v: np.ndarray) -> np.ndarray:
        """Dry-friction level of a sliding joint at speed v (Stribeck curve), N m."""
        if not self.has_stribeck:
            return self.coulomb
        x = np.asarray(v) / self.stribeck_velocity
        return self.coulomb + (self.static - self.coulomb) * np.exp(-x * x)


ACTIVE_SET_MAX_ITER = 50
# The convex fallback's tolerance, relative to the step's impulse scale: defined once, in the
# compiled core (core/friction.hpp, which says why), for both implementations.
CONVEX_TOLERANCE = _CONVEX_TOLERANCE
# The most joints an arm with dry friction may have: the exact stick/slip solve's last resort
# (after the active set cycles) tries every assignment of modes to the joints, 3^n of them,
# each a solve of n equations.  At 12 joints that is 5.3e5 solves, seconds, once in a rare
# step; at 20 it would be 3.5e9.  12 is also the compiled core's MAXJ.
MAX_DRY_JOINTS = 12


def too_many_dry_joints(friction: JointFriction) -> str | None:
    """Why the exact friction solve cannot take this arm, or None: dry friction (F_c or
    F_s > 0) on more than MAX_DRY_JOINTS joints (the others do not count: they are never
    searched over)."""
    n = int(np.count_nonzero((friction.coulomb > 0.0) | (friction.static > 0.0)))
    if n <= MAX_DRY_JOINTS:
        return None
    return (
        f"{n} joints with dry friction; the exact stick/slip solve takes at most "
        f"{MAX_DRY_JOINTS} (its last resort tries all 3^n modes): set friction.coulomb and "
        "friction.static to 0, or lock joints (robot.lock)"
    )


class FrictionSolveError(RuntimeError):
    """The active-set iteration found no consistent set of joint modes."""


class FrictionSolver:
    """The set-valued friction impulse of one plant step, for fixed parameters.

    Works on plain Python floats: for the handful of joints of an arm this is several times
    faster than small numpy arrays.  ``solve`` is the whole algorithm of the module docstring.
    """

    def __init__(self, friction: JointFriction, h: float):
        self.friction = friction
        self.h = h
        self.n = friction.viscous.shape[0]
        self.hB = (h * friction.viscous).tolist()
        self.hFs = (h * friction.static).tolist()
        self.hFc = (h * friction.coulomb).tolist()
        self.hdF = (h * (friction.static - friction.coulomb)).tolist()
        self.inv_vs = (1.0 / friction.stribeck_velocity).tolist()
        # joints without dry friction: their level is 0 in every mode, so their velocity is
        # whatever the linear system gives; they are never stuck and never searched over
        self.smooth = ((friction.static == 0.0) & (friction.coulomb == 0.0)).tolist()

    def solve(
        self, v: list, v_free: list, M: list, stuck: list, fixed: bool = False
    ) -> tuple[list, list, list]:
        """One step's friction.

        Parameters (plain lists)
        ----------
        v : (n,) velocity at the start of the step, rad/s (sets the Stribeck level).
        v_free : (n,) velocity at the end of the step without friction, rad/s.
        M : (n, n) joint-space inertia M(q), kg m^2; only the upper triangle is read.
        stuck : (n,) bool, joints at rest after the previous step.
        fixed : skip the search with the hysteresis and solve the convex problem of the
            fallback (each joint's bound whatever its mode) directly.

        Returns
        -------
        v_next : (n,) end-of-step velocity, exactly 0.0 on stuck joints.
        p_dry, p_visc : (n,) dry-friction and viscous impulses on the joints, N m s.
        """
        n = self.n
        hB, hFs, smooth = self.hB, self.hFs, self.smooth
        rng = range(n)
        Ms = [[M[i][j] if i <= j else M[j][i] for j in rng] for i in rng]
        Mvf = [_dot(row, v_free) for row in Ms]
        h_slide = [0.0] * n
        for i in range(n):
            x = v[i] * self.inv_vs[i]
            h_slide[i] = (
                self.hFc[i] + self.hdF[i] * math.exp(-x * x) if self.hdF[i] else self.hFc[i]
            )
        # A joint that keeps sliding the way it went feels the Stribeck level; one that breaks
        # away or reverses (passes through zero velocity) feels the breakaway level.
        keeps = [(not stuck[i]) and v[i] != 0.0 for i in rng]
        sgn_v = [1.0 if v[i] > 0.0 else -1.0 for i in rng]

        def attempt(mode, fixed):
            """v_next and p for given modes, and the joints whose mode is inconsistent."""
            S = [i for i in rng if mode[i] != 0.0]
            v_next = [0.0] * n
            if S:
                rhs = [Mvf[i] - mode[i] * level(i, mode[i], fixed) for i in S]
                A = [[Ms[i][j] + (hB[i] if i == j else 0.0) for j in S] for i in S]
                for i, x in zip(S, _solve_spd(A, rhs), strict=True):
                    v_next[i] = x
            p = [_dot(Ms[i], v_next) - Mvf[i] for i in rng]
            bad = [
                i
                for i in rng
                if (
                    (v_next[i] * mode[i] <= 0.0 and not smooth[i])
                    if mode[i] != 0.0
                    else abs(p[i]) > level(i, 0.0, fixed)
                )
            ]
            return v_next, p, bad

        def violation(mode, v_next, p, fixed) -> float:
            """How far an assignment is from consistent, in impulse units (N m s): a slider
            going the wrong way by its M_ii |v|, a stuck joint by its excess over the bound."""
            worst = 0.0
            for i in rng:
                if mode[i] != 0.0:
                    x = 0.0 if smooth[i] else -v_next[i] * mode[i] * Ms[i][i]
                else:
                    x = abs(p[i]) - level(i, 0.0, fixed)
                worst = max(worst, x)
            return worst

        def level(i, m, fixed):
            """The dry-friction impulse bound of joint i in mode m (see the module docstring);
            ``fixed``: the same bound whatever the mode (the convex fallback)."""
            if keeps[i] and (fixed or m == sgn_v[i]):
                return h_slide[i]
            return hFs[i]

        def search(fixed):
            # Modes: 0 stuck, +1 / -1 sliding that way.  Warm start from the last step; then
            # flip every inconsistent joint (a slider that came out going the wrong way sticks,
            # a stuck joint that needs more than its bound slips the way it is pushed).
            mode = [
                1.0
                if smooth[i]
                else (0.0 if stuck[i] else (1.0 if v[i] > 0.0 else (-1.0 if v[i] < 0.0 else 0.0)))
                for i in rng
            ]
            seen = set()
            for _ in range(ACTIVE_SET_MAX_ITER):
                v_next, p, bad = attempt(mode, fixed)
                if not bad:
                    return v_next, p
                seen.add(tuple(mode))
                for i in bad:
                    mode[i] = 0.0 if mode[i] != 0.0 else (-1.0 if p[i] > 0.0 else 1.0)
                if tuple(mode) in seen:
                    break
            # The flips went round in a circle (seen with ill-conditioned M, n >= 3): try every
            # assignment of modes to the joints with dry friction (the others slide, +1), in a
            # fixed order, and take the first consistent one.
            dry = [i for i in rng if not smooth[i]]
            least, least_mode = math.inf, None
            for modes in itertools.product((0.0, 1.0, -1.0), repeat=len(dry)):
                for i, m in zip(dry, modes, strict=True):
                    mode[i] = m
                v_next, p, bad = attempt(mode, fixed)
                if not bad:
                    return v_next, p
                if fixed and (x := violation(mode, v_next, p, fixed)) < least:
                    least, least_mode = x, list(mode)
            # the convex problem has one solution: round-off alone can leave every assignment
            # inconsistent, and then by a hair (CONVEX_TOLERANCE)
            scale = max(max(abs(x) for x in Mvf), max(hFs))
            if least_mode is not None and least <= CONVEX_TOLERANCE * scale:
                v_next, p, _ = attempt(least_mode, fixed)
                return v_next, p
            return None

        found = None if fixed else search(False)
        if found is None:
            # No assignment is consistent: a joint that reverses feels F_s, one that keeps on
            # F(v) < F_s, and coupled joints' conditions can then contradict each other.  With
            # each joint's bound fixed whatever its mode, the conditions are those of a strictly
            # convex problem (minimize (v' - v_free)^T M (v' - v_free) / 2 + sum_i h B_i v'_i^2 / 2
            # + sum_i bound_i |v'_i|), whose one solution the same search finds.
            found = search(True)
        if found is None:
            raise FrictionSolveError("the friction impulse found no consistent stick/slip modes")
        return self._impulses(*found)

    def _impulses(self, v_next: list, p: list) -> tuple[list, list, list]:
        p_visc = [-hb * vi for hb, vi in zip(self.hB, v_next, strict=True)]
        p_dry = [pi - pv for pi, pv in zip(p, p_visc, strict=True)]
        return v_next, p_dry, p_visc


def _dot(a: list, b: list) -> float:
    acc = 0.0
    for x, y in zip(a, b, strict=True):
        acc += x * y
    return acc


def _solve_spd(A: list, b: list) -> list:
    """Solve A x = b for a small symmetric positive-definite A (Cholesky), plain floats."""
    m = len(b)
    if m == 1:
        return [b[0] / A[0][0]]
    if m == 2:
        (a, c), (_, d) = A
        det = a * d - c * c
        return [(d * b[0] - c * b[1]) / det, (a * b[1] - c * b[0]) / det]
    Lc = [[0.0] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            acc = A[i][j] - sum(Lc[i][k] * Lc[j][k] for k in range(j))
            Lc[i][j] = math.sqrt(acc) if i == j else acc / Lc[j][j]
    z = [0.0] * m
    for i in range(m):
        z[i] = (b[i] - sum(Lc[i][k] * z[k] for k in range(i))) / Lc[i][i]
    x = [0.0] * m
    for i in reversed(range(m)):
        x[i] = (z[i] - sum(Lc[k][i] * x[k] for k in range(i + 1, m))) / Lc[i][i]
    return x


def friction_impulse(
    friction: JointFriction,
    v: np.ndarray,
    v_free: np.ndarray,
    M: np.ndarray,
    h: float,
    stuck: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Array form of ``FrictionSolver(friction, h).solve`` (for tests and scripts)."""
    out = FrictionSolver(friction, h).solve(v.tolist(), v_free.tolist(), M.tolist(), stuck.tolist())
    v_next, p_dry, p_visc = (np.array(x) for x in out)
    return v_next, p_dry, p_visc
