/* The configuration the simulator compiles td_law.c with.  `tdetsm export` writes its own
   beside the same td_law.h and td_law.c: the joint count of the export and its precision. */
#ifndef TD_CONFIG_H
#define TD_CONFIG_H

#define TD_MAXJ 12 /* most joints of an arm: the size of every per-joint array */
#define TD_FLOAT 0 /* 0: double; 1: single precision (float, its functions and constants) */

#endif
