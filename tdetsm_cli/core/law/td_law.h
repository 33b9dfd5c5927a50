/* The model-free controller family of Jin et al. (2011) in C99: the code the simulator runs
   for hsia, jin, smc, tsm and tsm-lpf (compiled into its core), and the code `tdetsm export`
   writes out, the same two files.  The same arithmetic as controllers.py
   (TDEController.step), operation for operation:

       tau = tau_{t-L} - M_bar qdd_{t-L} + M_bar [u_0 + beta sig(s)^gamma]        (13)
       u_0 = qdd_d + K_D e_dot + K_P e                                            (8)
       sig(s)^gamma = |s|^gamma sgn(s)                                             (9)
       s = integral_0^t (e_ddot + K_D e_dot + K_P e) dt                            (3)
       qdd_{t-L} = (y_t - 2 y_{t-L} + y_{t-2L}) / L^2                              (14)

   The boundary holds here too: no dynamics library, no model; only the gains, the joint
   count, the measurements, the desired trajectory and the torque applied in the last period
   (tests/test_compiled.py checks the includes).  No allocation, no globals, no I/O: the
   caller owns the state (a td_law), and a step's time is bounded (one pass over the joints,
   one pow per joint for the law and up to two for an estimator). */
#ifndef TD_LAW_H
#define TD_LAW_H

#include "td_config.h"

#ifdef __cplusplus
extern "C" {
#endif

#if TD_FLOAT
typedef float td_real;
#else
typedef double td_real;
#endif

/* The estimators of y's velocity and of qdd_{t-L} (control/estimators/: each module's
   equations and sources).  Their codes; the core's ESTIMATOR_KINDS names them in order. */
enum { TD_DIFFERENCE = 0, TD_LEVANT = 1, TD_KALMAN = 2, TD_N_ESTIMATORS = 3 };

typedef struct td_gains {
  int n; /* joints, 1 to TD_MAXJ */
  td_real m_bar[TD_MAXJ], k_p[TD_MAXJ], k_d[TD_MAXJ], beta[TD_MAXJ], gamma[TD_MAXJ];
  td_real L;          /* the sampling period = the estimation delay, s */
  td_real lpf_cutoff; /* alpha of the low-pass form (35), rad/s; < 0: none */
} td_gains;

typedef struct td_estimator {
  int kind;              /* TD_DIFFERENCE, TD_LEVANT or TD_KALMAN */
  td_real k[3][TD_MAXJ]; /* per joint: levant's lambda2 C^(1/3), lambda1 C^(1/2), lambda0 C;
                            kalman's gains alpha, beta / T, gamma / (2 T^2) */
  td_real b[TD_MAXJ];    /* kalman with the torque as input: 1 / M_bar per joint */
  int input;             /* whether b is used */
  td_real y1[TD_MAXJ];   /* difference: y_{t-L} */
  td_real y2[TD_MAXJ];   /* difference: y_{t-2L} */
  td_real z[3][TD_MAXJ]; /* levant's z0, z1, z2; kalman's q, qd, h */
} td_estimator;

typedef struct td_law {
  td_gains g;
  td_estimator est;      /* y's velocity and qdd_{t-L}: (14) by default */
  td_real tau0[TD_MAXJ]; /* the start-up torque, fed back at the first sample */
  td_real e0[TD_MAXJ], e_dot0[TD_MAXJ], int_e[TD_MAXJ], e_prev[TD_MAXJ];
  int started;
  /* the terms of the last torque, for logging */
  td_real n_hat[TD_MAXJ], injection[TD_MAXJ], correction[TD_MAXJ], s[TD_MAXJ];
} td_law;

/* Start from the first measurement y0, the arm assumed at rest before it, and the start-up
   torque tau0 (NULL: zero, a cold start).  The gains (c->g, c->est.kind, .k, .b, .input)
   are set before. */
void td_law_reset(td_law* c, const td_real* y0, const td_real* tau0);

/* The torque for this sample into tau (n numbers); tau_prev is the torque applied over the
   last period (NULL at the first sample: the start-up torque of reset). */
void td_law_step(td_law* c, const td_real* y, const td_real* q_d, const td_real* qd_d,
                 const td_real* qdd_d, const td_real* tau_prev, td_real* tau);

#ifdef __cplusplus
}
#endif

#endif
