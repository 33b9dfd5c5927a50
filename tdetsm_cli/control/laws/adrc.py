"""Linear active disturbance rejection control (ADRC), per joint: a baseline outside the TDE
family.

Han's ADRC (IEEE TIE 56(3), 2009) in Gao's linear, bandwidth-parameterized form ("Scaling and
bandwidth-parameterization based controller tuning", ACC 2003).  Each joint is taken as

    qdd = b0 u + f,   b0 = 1 / M_bar                                              [A1]

where f, the "total disturbance", is everything else: gravity, coupling, friction, the
disturbance torques, and (b - b0) u when the true input gain b = 1/M differs from b0.  An
extended state observer (ESO) estimates z1 ~ q, z2 ~ qd and z3 ~ f from the measured position
and the applied torque; the control cancels z3 and puts a PD on what is left:

    u0 = qdd_d + K_P (q_d - z1) + K_D (qd_d - z2)                                 [A2]
    tau = (u0 - z3) / b0 = M_bar u0 - M_bar z3                                    [A3]

The reference feedforward is the trajectory's own qd_d and qdd_d (the scenario's reference
generator gives them exactly; Han's tracking differentiator is not used), so [A2] is the
paper's u_0 (8) with the observer's z1, z2 in place of y and the backward difference.  With
z3 = f exactly, [A1] and [A3] give e_ddot + K_D e_dot + K_P e = 0: Gao's controller bandwidth
omega_c with K_P = omega_c^2, K_D = 2 omega_c is a critically damped K_P, K_D pair, so the
scenario's K_P, K_D are used as they are (K_P = 100, K_D = 20 is omega_c = 10 rad/s).
-M_bar z3 (N m) takes the place the TDE estimate tau_{t-L} - M_bar qdd_{t-L} holds in (13).

The ESO, discrete.  Over one period L, with u held (ZOH) and f taken constant, [A1] is exactly

    x_{k+1} = Phi x_k + Gamma u_k,   y_k = C x_k,   x = (q, qd, f)               [A4]
    Phi = [[1, L, L^2/2], [0, 1, L], [0, 0, 1]],   Gamma = b0 [L^2/2, L, 0],   C = [1, 0, 0]

Forward Euler on the continuous ESO is not used: its poles leave the unit circle as omega_o L
grows.  This module implements the *current* discrete ESO (the current-estimator form, as
opposed to the predictor form) of Miklosovic, Radke and Gao, "Discrete implementation and
generalization of the extended state observer", ACC 2006: at sample k, with u_{k-1} the torque
applied over the last period,

    zbar_k = Phi z_{k-1} + Gamma u_{k-1}                (predict)                 [A5]
    z_k = zbar_k + Lc (y_k - zbar_1,k)                  (correct with y_k)         [A6]

and [A2]-[A3] use z_k: the measurement of this sample enters this sample's torque, with no
extra period of delay (the predictor form would use z_k = Phi z_{k-1} + Gamma u_{k-1} +
Lp (y_{k-1} - z_1,k-1), one sample older).  The estimation error of zbar obeys
e_{k+1} = Phi (I - Lc C) e_k, and that of z obeys e_{k+1} = (I - Lc C) Phi e_k (the same
eigenvalues).  Putting all three poles at beta = exp(-omega_o L), the image of the
continuous ESO's triple pole at -omega_o, det(z I - Phi (I - Lc C)) = (z - beta)^3 gives, with
g = 1 - beta (derived here, below; the cited paper's text is not in the repository):

    Lp = Phi Lc = [3 g, g^2 (5 + beta) / (2 L), g^3 / L^2]                        [A7]
    Lc = [1 - beta^3, 3 g^2 (1 + beta) / (2 L), g^3 / L^2]                         [A8]

(the characteristic polynomial of Phi - Lp C is w^3 + Lp_1 w^2 + (L Lp_2 + L^2 Lp_3 / 2) w +
L^2 Lp_3 with w = z - 1, matched to (w + g)^3; then Lc = Phi^-1 Lp).  g is computed as
-expm1(-omega_o L), exact for small omega_o L.  |beta| < 1 for every omega_o in (0, inf], so
the observer is stable at any period; omega_o = inf is allowed and gives beta = 0, the
deadbeat observer.

Start-up.  Before the first sample the arm is at rest at y0 (the TDE laws' convention) and
the torque tau0 held it there: z = (y0, 0, -b0 tau0), the observer's fixed point for y = y0,
u = tau0 (z3 = 0 at the driver's cold start, tau0 = 0).  At the first sample,
with y = y0, the innovation is 0 and the torque is tau0 + M_bar u_0, what the TDE laws give
there (their qdd_{t-L} is 0 and tau_{t-L} = tau0): no start-up kick beyond the PD's.

The deadbeat limit (omega_o = inf) in closed form.  With beta = 0, (I - Lc C) Phi is
nilpotent and z_k is the state of [A4] consistent with y_k, y_{k-1}, y_{k-2} and u_{k-1},
u_{k-2} (before the start, y = y0 and u = tau0, as above).  Writing a_j = f + b0 u_j for the
acceleration over period j, [A4] gives y_k - 2 y_{k-1} + y_{k-2} = L^2 (a_{k-1} + a_{k-2}) / 2,
so with qdd_{t-L} of (14) and e_dot = qd_d - (y_k - y_{k-1}) / L, u_j short for tau_j:

    z1 = y_k,   z3 = qdd_{t-L} - b0 (u_{k-1} + u_{k-2}) / 2,
    z2 = (y_k - y_{k-1}) / L + (L/2) a_{k-1},  a_{k-1} = qdd_{t-L} + b0 (u_{k-1} - u_{k-2}) / 2,

and [A3] is exactly

    tau = tau_Hsia - (1 + K_D L / 2) (u_{k-1} - u_{k-2}) / 2 - M_bar K_D (L/2) qdd_{t-L}  [A9]

with tau_Hsia = u_{k-1} - M_bar qdd_{t-L} + M_bar (qdd_d + K_D e_dot + K_P e), Hsia's (31).
So deadbeat ADRC is a TDE law: its estimate of the torque-equivalent of f averages the last
two torques (the ZOH model reads the second difference as the mean acceleration of two
periods) and its velocity is advanced by half a period of acceleration; both differences are
O(L) for a smooth torque.  ``tests/test_adrc.py`` holds [A9] to round-off.

Gains (SI units): b0 = 1 / M_bar (kg m^2, the TDE laws' nominal inertia), K_P (1/s^2) and
K_D (1/s), the scenario's shared gains; own:
  omega_o, rad/s: the observer bandwidth, in (0, inf]; default 10 sqrt(K_P).
Why 10 sqrt(K_P): Gao's rule of thumb is omega_o = 3 to 10 omega_c, and the top of it is
taken because the bottom does not hold here.  The rule presumes b0 close to b; the TDE laws'
M_bar, which b0 is, is deliberately 2 to 16.5 times below the arm's inertia M (their Lemma 2
only needs 0 < M_bar/M < 2, and a low M_bar attenuates the noise of (14)).  With r = b/b0 =
M_bar/M < 1 the observer's loop through the plant is slower: in continuous time it leaves
u_0 lagged by 3 / (r omega_o) (the inner loop's characteristic polynomial is
s^3 + 3 omega_o s^2 + 3 omega_o^2 s + r omega_o^3, with a slow root near -r omega_o / 3).
On one joint, qdd = b u + d in closed loop with K_P = 100, K_D = 20, L = 1 ms (the eigenvalues
of the loop; ``tests/test_adrc.py`` checks the ends at 30 and 100 rad/s), the loop is stable
for r in [0.22, 4.4] at omega_o = 30 rad/s (3 omega_c), [0.11, 6.1] at 100 (10 omega_c),
[0.016, 5.5] at 1000 and [0.0075, 2.9] at inf.  At 3 omega_c sim-two, scara-circle and
scara-chaotic diverge.  At 10 omega_c every paper scenario runs (though scara-circle's joint 1
starts at M/M_bar = 16.5, beyond the isolated joint's 9), but the RMS error is 30 to 120
times Hsia's (31).  The RMS error falls monotonically with omega_o up to the deadbeat limit
(1.5 to 1.7 times Hsia's there: the O(L) terms of [A9]), while the noise reaching z3 grows:
the gain from y to z3 at the Nyquist frequency is 500 1/s^2 at 100 rad/s, 4e5 at 1000 and
4 / L^2 = 4e6 (that of (14)) at inf, and puma's quantized encoder then makes the RMS torque
increment 12 to 74 times larger at 1000 rad/s than at 100.  So the default is Gao's, within
his rule, and the tuner's box ("scale", 0.5, 50: 50 to 5000 rad/s at K_P = 100) reaches well
above it.
"""

from __future__ import annotations

import math

import numpy as np

from .spec import INF, Gain, defaults

NAME = "adrc"
LABEL = "ADRC (model-free)"  # how tables name its row
COLOUR = "#882255"  # wine: a baseline, in every figure (style.py)
RANK = 50  # its place among the laws in tables, the league and `tdetsm list`
SUMMARY = "linear ADRC: discrete extended state observer + PD, per joint (Han 2009; Gao 2003)"
FAMILY = "baseline"
SHARED = ("m_bar", "k_p", "k_d")
BANDWIDTH_RATIO = 10.0  # the default omega_o / omega_c (module docstring)
GAINS = (
    Gain(
        "omega_o",
        "rad/s",
        "Observer bandwidth, the three discrete ESO poles at exp(-omega_o L), in (0, inf]; "
        "default 10 sqrt(K_P). `inf` is the deadbeat observer.",
        None,
        (0.0, True, INF, False),
        search=("scale", 0.5, 50.0),  # 50 to 5000 rad/s at K_P = 100 (module docstring)
    ),
)


def eso_gains(omega_o: float, period: float) -> tuple[float, float, float]:
    """The current discrete ESO's gains Lc [A8] for one joint: all three poles of the
    observer error at beta = exp(-omega_o L) (omega_o = inf: beta = 0, deadbeat)."""
    L = float(period)
    g = 1.0 if math.isinf(omega_o) else -math.expm1(-float(omega_o) * L)  # 1 - beta
    beta = 1.0 - g
    return 1.0 - beta**3, 1.5 * g * g * (1.0 + beta) / L, g**3 / (L * L)


def resolve(n: int, shared: dict[str, np.ndarray], own: dict[str, np.ndarray]) -> dict:
    """Law's keyword arguments: M_bar, K_P, K_D shared; default omega_o = 10 sqrt(K_P)."""
    g = defaults(GAINS, n, own)
    m_bar, k_p, k_d = (np.asarray(shared[key], dtype=float) for key in SHARED)
    g.setdefault("omega_o", BANDWIDTH_RATIO * np.sqrt(k_p))
    return {"m_bar": m_bar, "k_p": k_p, "k_d": k_d, **g}


class Law:
    """[A2]-[A8] for n joints: a controller of the plug-in protocol.

    After each ``step``: ``n_hat`` (-M_bar z3, N m, the torque-equivalent of the estimated
    total disturbance, in the place of the TDE estimate of (13)), ``injection`` (M_bar u0 of
    [A2]), ``correction`` (0: there is no switching term, as in Hsia's (31)); it has no sliding
    variable ``s``.  The observer's state is ``z1`` (rad), ``z2`` (rad/s), ``z3`` (rad/s^2),
    n floats each.  The arithmetic runs joint by joint on Python floats.
    """

    def __init__(self, n, period, m_bar, k_p, k_d, omega_o):
        L = float(period)
        self.n, self._L, self._hLL = int(n), L, 0.5 * L * L
        m_bar, k_p, k_d, omega_o = (
            np.broadcast_to(np.asarray(x, dtype=float), (self.n,)).tolist()
            for x in (m_bar, k_p, k_d, omega_o)
        )
        self._joints = [
            (mb, 1.0 / mb, kp, kd, *eso_gains(wo, L))
            for mb, kp, kd, wo in zip(m_bar, k_p, k_d, omega_o, strict=True)
        ]  # M_bar, b0, K_P, K_D, l1, l2, l3
        self.reset(np.zeros(self.n))

    def reset(self, y0, tau0=None) -> None:
        """Start from the first measurement y0, the arm at rest before it, held by tau0:
        z = (y0, 0, -b0 tau0), and u_{-1} = tau0 (module docstring)."""
        self.tau0 = [0.0] * self.n if tau0 is None else np.array(tau0, dtype=float).tolist()
        self.z1: tuple[float, ...] = tuple(np.array(y0, dtype=float).tolist())
        self.z2: tuple[float, ...] = (0.0,) * self.n
        self.z3 = tuple(-j[1] * t for j, t in zip(self._joints, self.tau0, strict=True))

    def step(self, y, q_d, qd_d, qdd_d, tau_prev) -> np.ndarray:
        """The torque for this sample, (n,) N m (tau_prev None: the start-up torque)."""
        L, hLL = self._L, self._hLL
        y, q_d, qd_d, qdd_d = y.tolist(), q_d.tolist(), qd_d.tolist(), qdd_d.tolist()
        tp = self.tau0 if tau_prev is None else tau_prev.tolist()
        rows = []
        for yi, qi, qdi, qddi, ui, z1, z2, z3, (mb, b0, kp, kd, l1, l2, l3) in zip(
            y, q_d, qd_d, qdd_d, tp, self.z1, self.z2, self.z3, self._joints, strict=True
        ):
            a = z3 + b0 * ui  # the acceleration over the last period, [A1]
            p1 = z1 + L * z2 + hLL * a  # [A5]
            r = yi - p1  # the innovation
            z1 = p1 + l1 * r  # [A6]
            z2 = z2 + L * a + l2 * r
            z3 = z3 + l3 * r
            u0 = qddi + kp * (qi - z1) + kd * (qdi - z2)  # [A2]
            rows.append((mb * (u0 - z3), -mb * z3, mb * u0, z1, z2, z3))  # [A3]
        tau, self.n_hat, self.injection, self.z1, self.z2, self.z3 = zip(*rows, strict=True)
        self.correction = (0.0,) * self.n
        return np.array(tau)
