/* The family's arithmetic (td_law.h has the equations).  C99; float where td_config.h asks
   for it, every constant and function then in float, so that no step promotes to double. */
#include "td_law.h"

#include <math.h>

#if TD_FLOAT
#define TD_C(x) x##f
#define td_fabs fabsf
/* |s|^gamma in float (x = |s| >= 0) as exp(gamma log x): newlib's powf for a single-precision
   FPU costs about 290 instructions on a Cortex-M4F, expf and logf together about 200
   (benchmarks/mcu.py), and float's tolerance (export/golden.py) covers the difference.  The
   exact cases first: pow(x, 0) = 1, pow(x, 1) = x, pow(0, gamma) = 0 (and no logf(0), which
   would set errno). */
static float td_pow(float x, float g) {
  if (g == 0.0f) return 1.0f;
  if (g == 1.0f) return x;
  if (x == 0.0f) return 0.0f;
  return expf(g * logf(x));
}
#else
#define TD_C(x) x
#define td_pow pow
#define td_fabs fabs
#endif

static td_real sgn(td_real x) { /* np.sign: sgn(0) = 0, and NaN stays NaN */
  return x > TD_C(0.0) ? TD_C(1.0) : (x < TD_C(0.0) ? TD_C(-1.0) : x);
}

static td_real sgn0(td_real x) { /* sgn(0) = 0 */
  return x > TD_C(0.0) ? TD_C(1.0) : (x < TD_C(0.0) ? TD_C(-1.0) : TD_C(0.0));
}

static void estimator_reset(td_estimator* e, const td_real* y0, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    e->y1[i] = e->y2[i] = y0[i];
    e->z[0][i] = y0[i];
    e->z[1][i] = e->z[2][i] = TD_C(0.0);
  }
}

/* v: the velocity at this sample; a: the acceleration over the last period, qdd_{t-L}. */
static void estimator_update(td_estimator* e, const td_real* y, const td_real* tau_prev, td_real L,
                             int n, td_real* v, td_real* a) {
  const td_real LL = L * L, hLL = TD_C(0.5) * L * L;
  int i;
  for (i = 0; i < n; ++i) {
    if (e->kind == TD_DIFFERENCE) { /* difference.py */
      v[i] = (y[i] - e->y1[i]) / L;
      a[i] = (y[i] - TD_C(2.0) * e->y1[i] + e->y2[i]) / LL; /* (14) */
      e->y2[i] = e->y1[i];
      e->y1[i] = y[i];
    } else if (e->kind == TD_LEVANT) { /* levant.py */
      const td_real z0 = e->z[0][i], z1 = e->z[1][i], z2 = e->z[2][i];
      const td_real s0 = z0 - y[i];
      const td_real v0 =
          z1 - e->k[0][i] * (td_pow(td_fabs(s0), TD_C(2.0) / TD_C(3.0)) * sgn0(s0)); /* [L1] */
      const td_real s1 = z1 - v0;
      const td_real v1 = z2 - e->k[1][i] * (td_pow(td_fabs(s1), TD_C(0.5)) * sgn0(s1)); /* [L2] */
      const td_real v2 = -e->k[2][i] * sgn0(z2 - v1);                                   /* [L3] */
      e->z[0][i] = z0 + L * v0 + hLL * z2;                                              /* [L4] */
      e->z[1][i] = z1 + L * v1;
      e->z[2][i] = z2 + L * v2;
      v[i] = v0;
      a[i] = v1;
    } else { /* kalman.py */
      const td_real u = e->input ? e->b[i] * tau_prev[i] : TD_C(0.0);
      const td_real acc = u + e->z[2][i];
      const td_real qp = e->z[0][i] + L * e->z[1][i] + hLL * acc; /* [K2] */
      const td_real vp = e->z[1][i] + L * acc;
      const td_real r = y[i] - qp;
      e->z[0][i] = qp + e->k[0][i] * r;
      e->z[1][i] = vp + e->k[1][i] * r;
      e->z[2][i] = e->z[2][i] + e->k[2][i] * r;
      v[i] = e->z[1][i];
      a[i] = u + e->z[2][i];
    }
  }
}

void td_law_reset(td_law* c, const td_real* y0, const td_real* tau0) {
  int i;
  estimator_reset(&c->est, y0, c->g.n);
  for (i = 0; i < c->g.n; ++i) c->tau0[i] = tau0 ? tau0[i] : TD_C(0.0);
  c->started = 0;
}

void td_law_step(td_law* c, const td_real* y, const td_real* q_d, const td_real* qd_d,
                 const td_real* qdd_d, const td_real* tau_prev, td_real* tau) {
  const td_gains* g = &c->g;
  const td_real L = g->L;
  const int first = !c->started;
  const td_real* tp = tau_prev ? tau_prev : c->tau0;
  td_real vel[TD_MAXJ], acc[TD_MAXJ];
  int i;
  estimator_update(&c->est, y, tp, L, g->n, vel, acc);
  for (i = 0; i < g->n; ++i) {
    const td_real qdd_past = acc[i]; /* (14) by default */
    const td_real e = q_d[i] - y[i];
    const td_real e_dot = qd_d[i] - vel[i];
    td_real si, u0, v, ti;
    if (first) {
      c->e0[i] = e;
      c->e_dot0[i] = e_dot;
      c->int_e[i] = TD_C(0.0);
    } else {
      c->int_e[i] = c->int_e[i] + TD_C(0.5) * L * (e + c->e_prev[i]); /* trapezoidal rule */
    }
    c->e_prev[i] = e;
    si = (e_dot - c->e_dot0[i]) + g->k_d[i] * (e - c->e0[i]) + g->k_p[i] * c->int_e[i]; /* (3) */
    u0 = qdd_d[i] + g->k_d[i] * e_dot + g->k_p[i] * e;                                  /* (8) */
    v = g->beta[i] * (td_pow(td_fabs(si), g->gamma[i]) * sgn(si)); /* (7), (9) */
    ti = tp[i] - g->m_bar[i] * qdd_past + g->m_bar[i] * (u0 + v);  /* (13) */
    if (g->lpf_cutoff >= TD_C(0.0)) {
      const td_real a = g->lpf_cutoff * L;                                 /* alpha' = alpha L */
      ti = a / (TD_C(1.0) + a) * ti + TD_C(1.0) / (TD_C(1.0) + a) * tp[i]; /* (35), (34) */
    }
    tau[i] = ti;
    c->s[i] = si;
    c->n_hat[i] = tp[i] - g->m_bar[i] * qdd_past; /* (11)-(12) */
    c->injection[i] = g->m_bar[i] * u0;
    c->correction[i] = g->m_bar[i] * v;
  }
  c->started = 1;
}
