"""The model-free controller family of Jin et al. (2011): TDE + injection + correction.

    tau = tau_{t-L} - M_bar qdd_{t-L} + M_bar [u_0 + beta sig(s)^gamma]          (13)
    u_0 = qdd_d + K_D e_dot + K_P e                                              (8)
    sig(s)^gamma = |s|^gamma sgn(s), elementwise                                  (9)
    s = integral_0^t (e_ddot + K_D e_dot + K_P e) dt                              (3)
    qdd_{t-L} = (q_t - 2 q_{t-L} + q_{t-2L}) / L^2                                (14)

and its special cases: Hsia's (31) beta = 0; Jin's (32) gamma = 1; sliding mode (33)
gamma = 0; the low-pass form (35)-(36), a first-order filter of cut-off alpha on the torque.

The boundary: this module imports no dynamics library and is given no model.  A controller is
built from its gains and the joint count; each control period it is handed the measured joint
positions y, the desired trajectory and the torque actually applied in the last period
(after saturation), and nothing else.

Discrete choices the paper leaves open (all model-free):
- e = q_d - y uses the measured position; e_dot = qd_d - (y_t - y_{t-L}) / L uses the exact
  desired velocity and a backward difference of the measurement.
- s follows (3) exactly: the integral of e_ddot is e_dot(t) - e_dot(0), the integral of e is
  the trapezoidal rule, from the instant the controller starts.
- Before its first sample the controller assumes the arm at rest at y_0 (y_{t-L} = y_{t-2L} =
  y_0), and tau_{t-L} is the scenario's start-up torque (zero: a cold start).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

CONTROLLERS = {
    "hsia": "Hsia's time-delay control, eq. (31): beta = 0",
    "jin": "Jin's control, eq. (32): gamma = 1",
    "smc": "TDE + sliding mode, eq. (33): gamma = 0",
    "tsm": "proposed TDE + terminal sliding mode, eq. (13)",
    "tsm-lpf": "proposed control with a first-order low-pass filter on the torque, eqs. (35)-(36)",
}


@dataclass(frozen=True)
class Gains:
    """Diagonal gains, each an (n,) array, and the sampling period.

    m_bar : diagonal of M_bar, kg m^2.   k_p : K_P, 1/s^2.   k_d : K_D, 1/s.
    beta : beta, (rad/s^2) / (rad/s)^gamma.   gamma : gamma in [0, 1].
    period : L, the estimation delay = the sampling period, s.
    lpf_cutoff : alpha, rad/s, of the low-pass form (35); None for none.
    """

    m_bar: np.ndarray
    k_p: np.ndarray
    k_d: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    period: float
    lpf_cutoff: float | None = None


def gains_for(name: str, gains: Gains) -> Gains:
    """The gains of the named member of the family, from a scenario's gains."""
    if name == "hsia":
        return replace(gains, beta=np.zeros_like(gains.beta), lpf_cutoff=None)
    if name == "jin":
        return replace(gains, gamma=np.ones_like(gains.gamma), lpf_cutoff=None)
    if name == "smc":
        return replace(gains, gamma=np.zeros_like(gains.gamma), lpf_cutoff=None)
    if name == "tsm":
        return replace(gains, lpf_cutoff=None)
    if name == "tsm-lpf":
        if gains.lpf_cutoff is None:
            raise ValueError("tsm-lpf needs a low-pass cut-off (control.lpf_cutoff)")
        return gains
    raise ValueError(f"unknown controller {name!r}: one of {', '.join(CONTROLLERS)}")


def sig(s: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """sig(s)^gamma = |s|^gamma sgn(s), elementwise (9).  gamma = 0 gives sgn(s), 1 gives s."""
    return np.abs(s) ** gamma * np.sign(s)


class TDEController:
    """Eq. (13) and its special cases, for n joints (or a batch: arrays of shape (N, n)).

    After each ``step`` the terms of the last torque are available for logging:
    ``n_hat`` (the TDE estimate tau_{t-L} - M_bar qdd_{t-L}, eqs. (11)-(12)), ``injection``
    (M_bar u_0), ``correction`` (M_bar beta sig(s)^gamma, the TSM torque) and ``s``.
    """

    def __init__(self, gains: Gains):
        self.g = gains
        self._started = False

    def reset(self, y0: np.ndarray, tau0: np.ndarray | None = None) -> None:
        """Start from the first measurement y0, the arm assumed at rest before it."""
        self.y1 = np.array(y0, dtype=float)  # y_{t-L}
        self.y2 = np.array(y0, dtype=float)  # y_{t-2L}
        self.tau0 = np.zeros_like(self.y1) if tau0 is None else np.array(tau0, dtype=float)
        self._started = False

    def step(
        self,
        y: np.ndarray,
        q_d: np.ndarray,
        qd_d: np.ndarray,
        qdd_d: np.ndarray,
        tau_prev: np.ndarray | None,
    ) -> np.ndarray:
        """The torque for this sample.

        y : measured positions, rad.  q_d, qd_d, qdd_d : desired trajectory at this instant.
        tau_prev : the torque applied over the last period (None at the first sample, when the
        start-up torque is used).
        """
        g = self.g
        L = g.period
        if tau_prev is None:
            tau_prev = self.tau0
        qdd_past = (y - 2.0 * self.y1 + self.y2) / (L * L)  # (14)
        e = q_d - y
        e_dot = qd_d - (y - self.y1) / L
        if not self._started:
            self.e0, self.e_dot0 = e, e_dot
            self.int_e = np.zeros_like(e)
            self._started = True
        else:
            self.int_e = self.int_e + 0.5 * L * (e + self.e_prev)
        self.e_prev = e
        s = (e_dot - self.e_dot0) + g.k_d * (e - self.e0) + g.k_p * self.int_e  # (3)
        u0 = qdd_d + g.k_d * e_dot + g.k_p * e  # (8)
        v = g.beta * sig(s, g.gamma)  # (7), (9)
        tau = tau_prev - g.m_bar * qdd_past + g.m_bar * (u0 + v)  # (13)
        if g.lpf_cutoff is not None:
            a = g.lpf_cutoff * L  # alpha' = alpha L
            tau = a / (1.0 + a) * tau + 1.0 / (1.0 + a) * tau_prev  # (35) with (34) as input
        self.y2, self.y1 = self.y1, y
        self.s = s
        self.n_hat = tau_prev - g.m_bar * qdd_past  # (11)-(12)
        self.injection = g.m_bar * u0
        self.correction = g.m_bar * v
        return tau
