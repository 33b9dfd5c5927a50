"""The C an export writes around the law: its configuration (td_config.h), its API with the
scenario's gains (law.h, law.c) and the build (Makefile).  td_law.h and td_law.c themselves
are copied unchanged from the package (core/law/): the code the simulator runs.

The API (law.h), for n = LAW_N joints and td_real = double, or float with ``--float``:

    law_state s;                      the whole state, the caller's (static, no allocation)
    law_init(&s);                     the exported gains and period into s
    law_reset(&s, y0, tau0);          before the first sample: the first measurement and the
                                      start-up torque (NULL: zero)
    law_step(&s, y, q_d, qd_d, qdd_d, tau_prev, tau);
                                      each period L = LAW_PERIOD s: the measured positions,
                                      the reference, the torque applied over the last period
                                      (NULL at the first sample: tau0) in; the torque out.
                                      Returns 0, or 1 when a torque is not finite (as it
                                      is when an input is).
"""

from __future__ import annotations

import numpy as np

from ..plant.compiled import ESTIMATOR_KINDS

PRECISIONS = ("double", "float")


def literal(x: float, precision: str) -> str:
    """A C literal of x that the compiler reads back as the same double, or as float32(x) in
    float: the shortest decimal that round-trips in that precision (numpy's, as Python's
    repr is for double)."""
    text = str(np.float32(x)) if precision == "float" else repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return text + ("f" if precision == "float" else "")


def config_h(n: int, precision: str) -> str:
    return (
        "/* The configuration of this export (tdetsm export): its joint count and precision. */\n"
        "#ifndef TD_CONFIG_H\n#define TD_CONFIG_H\n\n"
        f"#define TD_MAXJ {n} /* the joints of this law: the size of every per-joint array */\n"
        f"#define TD_FLOAT {int(precision == 'float')} /* 0: double; 1: single precision */\n"
        "\n#endif\n"
    )


def law_h(header: str, n: int, period: float, precision: str) -> str:
    return f"""{header}
#ifndef LAW_H
#define LAW_H

#include "td_law.h"

#ifdef __cplusplus
extern "C" {{
#endif

#define LAW_N {n}                                   /* joints */
#define LAW_PERIOD {literal(period, precision)} /* the control period L, s */

typedef td_law law_state; /* the whole state of the law: the caller's, no allocation */

/* The exported gains and period into s; then law_reset. */
void law_init(law_state* s);

/* Before the first sample: the first measurement y0 (rad) and the start-up torque tau0
   (N m; NULL: zero, a cold start). */
void law_reset(law_state* s, const td_real y0[LAW_N], const td_real tau0[LAW_N]);

/* Each period: the measured positions y, the reference q_d, qd_d, qdd_d, and the torque
   applied over the last period tau_prev (NULL at the first sample: tau0) in; the torque tau
   out (N m).  Returns 0, or 1 when a torque is not finite (as it is when an input is): it
   is then not to be applied, and the law is to be reset before it runs again. */
int law_step(law_state* s, const td_real y[LAW_N], const td_real q_d[LAW_N],
             const td_real qd_d[LAW_N], const td_real qdd_d[LAW_N],
             const td_real tau_prev[LAW_N], td_real tau[LAW_N]);

#ifdef __cplusplus
}}
#endif

#endif
"""


def law_c(header: str, fields: dict, precision: str) -> str:
    n = len(fields["m_bar"])

    def row(values) -> str:
        return "{" + ", ".join(literal(v, precision) for v in values) + "}"

    rows = "\n".join(
        f"  static const td_real {name}[LAW_N] = {row(fields[name])};"
        for name in ("m_bar", "k_p", "k_d", "beta", "gamma")
    )
    k = fields["estimator_k"]
    b = fields["inverse_m_bar"]
    est_rows = "\n".join(
        f"  static const td_real k{r}[LAW_N] = {row(np.asarray(k)[r])};" for r in range(3)
    )
    b_row = row(b if b is not None else np.zeros(n))
    kind = int(fields["estimator"])
    kind_name = {v: k for k, v in ESTIMATOR_KINDS.items()}[kind]
    return f"""{header}
#include "law.h"

#include <math.h>
#include <string.h>

void law_init(law_state* s) {{
{rows}
{est_rows}
  static const td_real b[LAW_N] = {b_row};
  int i;
  memset(s, 0, sizeof *s);
  s->g.n = LAW_N;
  s->g.L = LAW_PERIOD;
  s->g.lpf_cutoff = {literal(fields["lpf_cutoff"], precision)}; /* < 0: no low-pass filter */
  s->est.kind = {kind}; /* {kind_name} */
  s->est.input = {int(b is not None)};
  for (i = 0; i < LAW_N; ++i) {{
    s->g.m_bar[i] = m_bar[i];
    s->g.k_p[i] = k_p[i];
    s->g.k_d[i] = k_d[i];
    s->g.beta[i] = beta[i];
    s->g.gamma[i] = gamma[i];
    s->est.k[0][i] = k0[i];
    s->est.k[1][i] = k1[i];
    s->est.k[2][i] = k2[i];
    s->est.b[i] = b[i];
  }}
}}

void law_reset(law_state* s, const td_real y0[LAW_N], const td_real tau0[LAW_N]) {{
  td_law_reset(s, y0, tau0);
}}

int law_step(law_state* s, const td_real y[LAW_N], const td_real q_d[LAW_N],
             const td_real qd_d[LAW_N], const td_real qdd_d[LAW_N],
             const td_real tau_prev[LAW_N], td_real tau[LAW_N]) {{
  int i, finite = 1;
  td_law_step(s, y, q_d, qd_d, qdd_d, tau_prev, tau);
  for (i = 0; i < LAW_N; ++i) finite &= isfinite(tau[i]) != 0;
  return !finite; /* an input that is not finite makes a torque so: (13) adds every input */
}}
"""


def makefile(header: str, target) -> str:
    """The build: ``make`` compiles the law and its test program with the target's compiler
    (targets.py), ``make test`` replays the golden vectors on it."""
    extra = " ".join(n.replace(".c", ".o") for n in target.files if n.endswith(".c"))
    objects = "law.o td_law.o" + (f" {extra}" if extra else "")
    scripts = "".join(f" {n}" for n in target.files if n.endswith(".ld"))  # relink on edit
    exe = f"test_law{target.exe}"
    return f"""{header}
# make: the law and its test program; make test: the golden vectors replayed through the law
CC = {target.cc}
CFLAGS = -std=c99 -Wall -Wextra -Werror -pedantic -O2 -ffp-contract=off{target.cflags}
LDFLAGS = {target.ldflags}
LDLIBS = -lm

all: {exe}

law.o: law.c law.h td_law.h td_config.h
td_law.o: td_law.c td_law.h td_config.h
test_law.o: test_law.c law.h td_law.h td_config.h

{exe}: test_law.o {objects}{scripts}
\t$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $(filter %.o,$^) $(LDLIBS)

test: {exe}
\t{target.run}

clean:
\trm -f *.o {exe} test.out

.PHONY: all test clean
"""
