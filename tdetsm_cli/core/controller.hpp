// The model-free controller family of Jin et al. (2011), compiled: the same arithmetic as
// controllers.py (TDEController.step), operation for operation.
//
//     tau = tau_{t-L} - M_bar qdd_{t-L} + M_bar [u_0 + beta sig(s)^gamma]          (13)
//     u_0 = qdd_d + K_D e_dot + K_P e                                              (8)
//     sig(s)^gamma = |s|^gamma sgn(s)                                               (9)
//     s = integral_0^t (e_ddot + K_D e_dot + K_P e) dt                              (3)
//     qdd_{t-L} = (y_t - 2 y_{t-L} + y_{t-2L}) / L^2                                (14)
//
// The boundary holds here too: this header includes no dynamics library and is given no
// model, only the gains, the joint count, the measurements, the desired trajectory and the
// torque applied in the last period (tests/test_compiled.py checks the includes).
#pragma once

#include <cmath>

namespace tdetsm {

constexpr int MAXJ = 12;  // most joints of an arm the compiled core takes

struct Gains {
  int n = 0;
  double m_bar[MAXJ], k_p[MAXJ], k_d[MAXJ], beta[MAXJ], gamma[MAXJ];
  double L = 0.0;            // the sampling period = the estimation delay, s
  double lpf_cutoff = -1.0;  // alpha of the low-pass form (35), rad/s; < 0: none
};

inline double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); }  // np.sign

struct TDEController {
  Gains g;
  double y1[MAXJ], y2[MAXJ];  // y_{t-L}, y_{t-2L}
  double tau0[MAXJ];          // the start-up torque, fed back at the first sample
  double e0[MAXJ], e_dot0[MAXJ], int_e[MAXJ], e_prev[MAXJ];
  bool started = false;
  // the terms of the last torque, for logging
  double n_hat[MAXJ], injection[MAXJ], correction[MAXJ], s[MAXJ];

  // Start from the first measurement y0, the arm assumed at rest before it, and the start-up
  // torque tau0 (nullptr: zero, a cold start).
  void reset(const double* y0, const double* tau0_ = nullptr) {
    for (int i = 0; i < g.n; ++i) {
      y1[i] = y2[i] = y0[i];
      tau0[i] = tau0_ ? tau0_[i] : 0.0;
    }
    started = false;
  }

  // The torque for this sample; tau_prev is the torque applied over the last period
  // (nullptr at the first sample: the start-up torque of reset).
  void step(const double* y, const double* q_d, const double* qd_d, const double* qdd_d,
            const double* tau_prev, double* tau) {
    const double L = g.L;
    const bool first = !started;
    for (int i = 0; i < g.n; ++i) {
      const double tp = tau_prev ? tau_prev[i] : tau0[i];
      const double qdd_past = (y[i] - 2.0 * y1[i] + y2[i]) / (L * L);  // (14)
      const double e = q_d[i] - y[i];
      const double e_dot = qd_d[i] - (y[i] - y1[i]) / L;
      if (first) {
        e0[i] = e;
        e_dot0[i] = e_dot;
        int_e[i] = 0.0;
      } else {
        int_e[i] = int_e[i] + 0.5 * L * (e + e_prev[i]);  // trapezoidal rule
      }
      e_prev[i] = e;
      const double si = (e_dot - e_dot0[i]) + g.k_d[i] * (e - e0[i]) + g.k_p[i] * int_e[i];  // (3)
      const double u0 = qdd_d[i] + g.k_d[i] * e_dot + g.k_p[i] * e;                          // (8)
      const double v = g.beta[i] * (std::pow(std::fabs(si), g.gamma[i]) * sgn(si));  // (7), (9)
      double ti = tp - g.m_bar[i] * qdd_past + g.m_bar[i] * (u0 + v);                // (13)
      if (g.lpf_cutoff >= 0.0) {
        const double a = g.lpf_cutoff * L;               // alpha' = alpha L
        ti = a / (1.0 + a) * ti + 1.0 / (1.0 + a) * tp;  // (35) with (34) as input
      }
      tau[i] = ti;
      y2[i] = y1[i];
      y1[i] = y[i];
      s[i] = si;
      n_hat[i] = tp - g.m_bar[i] * qdd_past;  // (11)-(12)
      injection[i] = g.m_bar[i] * u0;
      correction[i] = g.m_bar[i] * v;
    }
    started = true;
  }
};

}  // namespace tdetsm
