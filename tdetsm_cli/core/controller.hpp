// The model-free controller family of Jin et al. (2011) as the core uses it: the C99 law of
// law/td_law.c (its equations in law/td_law.h), the one source `tdetsm export` also writes
// out, wrapped for C++.  Compiled with the core's flags as C (CMakeLists.txt).
//
// The boundary holds here too: neither this header nor the law includes a dynamics library or
// is given a model (tests/test_compiled.py checks the includes).
#pragma once

#include "law/td_law.h"

static_assert(TD_FLOAT == 0, "the simulator runs the law in double");

namespace tdetsm {

constexpr int MAXJ = TD_MAXJ;  // most joints of an arm the compiled core takes

using Gains = td_gains;
using Estimator = td_estimator;

// The estimators' codes (td_law.h's TD_DIFFERENCE, ...), read by Python
constexpr const char* ESTIMATOR_KINDS[] = {"difference", "levant", "kalman"};
constexpr int N_ESTIMATOR_KINDS = TD_N_ESTIMATORS;
static_assert(sizeof(ESTIMATOR_KINDS) / sizeof(ESTIMATOR_KINDS[0]) == TD_N_ESTIMATORS,
              "a name for every estimator code");

struct TDEController : td_law {
  TDEController() : td_law() { g.lpf_cutoff = -1.0; }  // zero gains, no low-pass filter
  void reset(const double* y0, const double* tau0 = nullptr) { td_law_reset(this, y0, tau0); }
  void step(const double* y, const double* q_d, const double* qd_d, const double* qdd_d,
            const double* tau_prev, double* tau) {
    td_law_step(this, y, q_d, qd_d, qdd_d, tau_prev, tau);
  }
};

}  // namespace tdetsm
