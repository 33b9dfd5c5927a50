/* What `--controller DIR` asks of an exported law's shared library beside its API (law.h):
   the size of its state, for the caller to hold it.  Compiled by tdetsm with the folder's
   own law.c and td_law.c (control/foreign.py). */
#include <stddef.h>

#include "law.h"

size_t td_shim_size(void) { return sizeof(law_state); }
