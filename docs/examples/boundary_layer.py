"""TDE with a boundary-layer sliding mode: a controller plug-in for tdetsm, in one file.

    tau = tau_{t-L} - M_bar qdd_{t-L} + M_bar [u_0 + beta sat(s / phi)]
    u_0 = qdd_d + K_D e_dot + K_P e,   s as eq. (3) of Jin et al. (2011)

sat(s / phi) is sgn(s) outside a layer |s| < phi and linear inside it: the classical cure for
the chattering of the sliding-mode law (33), against which the paper's terminal sliding mode
(13) is the other cure.  phi -> 0 gives law (33); a wide layer gives Jin's law (32) with
beta / phi in place of beta.

Run it, compare it and sweep it without touching tdetsm (docs/plugins.md):

    tdetsm run sim-two --controller docs/examples/boundary_layer.py:BoundaryLayerTDE
    tdetsm compare sim-two --controllers smc,tsm,docs/examples/boundary_layer.py:BoundaryLayerTDE
    tdetsm sweep sim-two --beta 5,10,20,40 -c docs/examples/boundary_layer.py:BoundaryLayerTDE

m_bar, k_p, k_d and beta come from the scenario's [control] table; phi from
[control.options] (default 0.01).  Like every tdetsm controller it sees the measured
positions, the reference, its own applied torque and the period, nothing of the model.
"""

from typing import ClassVar

import numpy as np


class BoundaryLayerTDE:
    # What `tdetsm league -c` and `tdetsm tune -c` may tune, and within what: a [control]
    # gain with relative = true is the scenario's value times a factor in the bounds (its
    # per-joint ratios kept); any other name is a [control.options] value, one for every
    # joint.  scale: "log" (the bounds' ratio matters) or "linear".
    TUNABLE: ClassVar[dict] = {
        "m_bar": {"bounds": [0.2, 5.0], "scale": "log", "relative": True},
        "k_p": {"bounds": [0.25, 64.0], "scale": "log", "relative": True},
        "k_d": {"bounds": [0.5, 8.0], "scale": "log", "relative": True},
        "beta": {"bounds": [0.1, 10.0], "scale": "log", "relative": True},
        "phi": {"bounds": [1e-4, 0.1], "scale": "log", "default": 0.01},
    }

    def __init__(self, n, period, m_bar, k_p, k_d, beta, phi=0.01):
        if not np.all(np.asarray(phi) > 0):
            raise ValueError(f"phi must be > 0, got {phi}")
        self.L = period
        self.m_bar, self.k_p, self.k_d, self.beta = m_bar, k_p, k_d, beta
        self.phi = np.broadcast_to(np.asarray(phi, dtype=float), (n,))

    def reset(self, y0, tau0):
        self.y1 = self.y2 = np.array(y0, dtype=float)  # at rest before the first sample
        self.first = True

    def step(self, y, q_d, qd_d, qdd_d, tau_prev):
        L = self.L
        qdd_past = (y - 2.0 * self.y1 + self.y2) / (L * L)  # the delayed acceleration (14)
        e = q_d - y
        e_dot = qd_d - (y - self.y1) / L
        if self.first:
            self.e0, self.e_dot0, self.int_e, self.first = e, e_dot, np.zeros_like(e), False
        else:
            self.int_e = self.int_e + 0.5 * L * (e + self.e_prev)
        s = (e_dot - self.e_dot0) + self.k_d * (e - self.e0) + self.k_p * self.int_e  # (3)
        u0 = qdd_d + self.k_d * e_dot + self.k_p * e
        v = self.beta * np.clip(s / self.phi, -1.0, 1.0)
        self.n_hat = tau_prev - self.m_bar * qdd_past  # logged by tdetsm: the TDE estimate
        self.injection, self.correction, self.s = self.m_bar * u0, self.m_bar * v, s
        self.y2, self.y1, self.e_prev = self.y1, y, e
        return self.n_hat + self.m_bar * (u0 + v)
