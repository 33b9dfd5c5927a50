/* What `--controller DIR` asks of an exported law's shared library beside its API (law.h):
   the size of its state and the joint count, period and precision it was exported with.
   Compiled by tdetsm with the folder's own law.c and td_law.c (control/foreign.py). */
#include <stddef.h>

#include "law.h"

size_t td_shim_size(void) { return sizeof(law_state); }
int td_shim_n(void) { return LAW_N; }
double td_shim_period(void) { return (double)LAW_PERIOD; }
int td_shim_float(void) { return TD_FLOAT; }
