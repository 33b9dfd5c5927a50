/* The golden vectors replayed through an exported law, open loop: each sample's measurements,
   reference and applied torque in, the law's torque out, compared with the torque of the run
   they were recorded from (golden.py has the file's layout and the tolerances).  The same
   program runs on a computer and, through semihosting, on an emulated microcontroller.

   Usage: test_law [golden.bin].  Exit status 0 when every torque is within its tolerance. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "law.h"

#ifdef TD_TICKS /* a clock of the target's own (startup.c): its ticks and their rate, 1/s */
unsigned long td_ticks(void);
double td_tick_rate(void);
#endif

static int read_doubles(FILE* f, double* out, int count) {
  return (int)fread(out, sizeof(double), (size_t)count, f) == count;
}

int main(int argc, char** argv) {
  const char* path = argc > 1 ? argv[1] : "golden.bin";
  FILE* f = fopen(path, "rb");
  char magic[8];
  int head[2], n, K, k, i, worst_joint = 0, failed = 0;
  double tol_double[TD_MAXJ], tol_float[TD_MAXJ], rec[6][TD_MAXJ], worst = 0.0;
  double err_max[TD_MAXJ];
  td_real in[5][TD_MAXJ], tau[TD_MAXJ];
  law_state law;
#ifdef TD_TICKS
  unsigned long t0, most = 0;
  double ticks = 0.0; /* the total: an unsigned long is 32 bits on a Cortex-M */
#endif
  if (!f) {
    printf("test_law: cannot open %s\n", path);
    return 2;
  }
  if (fread(magic, 1, 8, f) != 8 || memcmp(magic, "TDGOLDEN", 8) != 0 ||
      fread(head, sizeof(int), 2, f) != 2) {
    printf("test_law: %s is not a golden file\n", path);
    return 2;
  }
  n = head[0];
  K = head[1];
  if (n != LAW_N) {
    printf("test_law: %s has %d joints, the law %d\n", path, n, LAW_N);
    return 2;
  }
  if (!read_doubles(f, tol_double, n) || !read_doubles(f, tol_float, n)) {
    printf("test_law: %s: no tolerances\n", path);
    return 2;
  }
  law_init(&law);
  for (i = 0; i < n; ++i) err_max[i] = 0.0;
  for (k = 0; k < K; ++k) {
    int r;
    for (r = 0; r < 6; ++r)
      if (!read_doubles(f, rec[r], n)) {
        printf("test_law: %s ends at sample %d of %d\n", path, k, K);
        return 2;
      }
    for (r = 0; r < 5; ++r)
      for (i = 0; i < n; ++i) in[r][i] = (td_real)rec[r][i];
    if (k == 0) law_reset(&law, in[0], in[4]);
#ifdef TD_TICKS
    t0 = td_ticks();
#endif
    law_step(&law, in[0], in[1], in[2], in[3], in[4], tau);
#ifdef TD_TICKS
    t0 = td_ticks() - t0;
    ticks += (double)t0;
    if (t0 > most) most = t0;
#endif
    for (i = 0; i < n; ++i) {
      const double err = fabs((double)tau[i] - rec[5][i]);
      const double tol = TD_FLOAT ? tol_float[i] : tol_double[i];
      if (!(err <= tol)) { /* NaN fails too */
        if (!failed)
          printf("sample %d joint %d: %.17g, the run %.17g\n", k, i + 1, (double)tau[i], rec[5][i]);
        failed = 1;
      }
      if (err > err_max[i] || err != err) err_max[i] = err;
      if (err / tol > worst) {
        worst = err / tol;
        worst_joint = i;
      }
    }
  }
  fclose(f);
  printf("%s: %d samples, %d joints, %s\n", path, K, n, TD_FLOAT ? "float" : "double");
  for (i = 0; i < n; ++i)
    printf("  joint %d: largest error %.3g N m, tolerance %.3g\n", i + 1, err_max[i],
           TD_FLOAT ? tol_float[i] : tol_double[i]);
  printf("largest error / tolerance: %.3g (joint %d)\n", worst, worst_joint + 1);
#ifdef TD_TICKS
  printf("ticks per step: mean %.1f, most %lu (%.6g ticks/s)\n", ticks / K, most, td_tick_rate());
#endif
  printf("%s\n", failed ? "FAIL" : "PASS");
  return failed;
}
