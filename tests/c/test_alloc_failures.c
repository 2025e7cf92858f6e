/* Every allocation of a small region computation, controls computation and step batch made
 * to fail in turn (the C library's malloc, calloc and realloc are wrapped at link time):
 * each call returns SR_OK or SR_ENOMEM with a message and no result, never crashes; under
 * tests/sanitize.sh (AddressSanitizer) nothing leaks either. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "stepreach.h"

static long fail_at = -1, count = 0;
void *__real_malloc(size_t n);
void *__real_calloc(size_t a, size_t b);
void *__real_realloc(void *p, size_t n);
static int should_fail(void) {
  return count++ == fail_at;
}
void *__wrap_malloc(size_t n) {
  return should_fail() ? NULL : __real_malloc(n);
}
void *__wrap_calloc(size_t a, size_t b) {
  return should_fail() ? NULL : __real_calloc(a, b);
}
void *__wrap_realloc(void *p, size_t n) {
  return should_fail() ? NULL : __real_realloc(p, n);
}

/* which 0: regions (with the kernel), 1: controls, 2: a step batch on 2 threads */
static int run(int which, sr_model *m) {
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.grid = 3;
  o.max_steps = 2;
  o.scan[0] = o.scan[1] = 4;
  o.kernel_max_steps = 2;
  o.tol = 1e-5;
  double tg[2] = {0.3, 0.3};
  sr_regions *r = NULL;
  int st;
  if (which == 0) {
    st = sr_regions_compute(m, tg, 1, &o, NULL, &r);
  } else if (which == 1) {
    double s[2] = {0.3, 0.6};
    st = sr_controls_compute(m, 2, s, -1, NULL, tg, 1, &o, &r);
  } else {
    double q0[3] = {0.3, 0.4, 0.5}, u[6] = {0.5, 0.1, 0.5, 0.1, 0.5, 0.1}, q1[3];
    st = sr_step_batch(m, 3, q0, u, 2, q1, NULL, NULL, NULL);
  }
  CHECK(st == SR_OK || (st == SR_ENOMEM && sr_errmsg()[0] && !r),
        "case %d, allocation %ld failing: status %d, result %p, '%s'", which, fail_at, st,
        (void *)r, sr_errmsg());
  sr_regions_free(r);
  return st;
}

int main(void) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.p_max = 0.25;
  lim.t_min = 0.5;
  sr_tolerances tol; /* looser than the defaults: every allocation is failed in turn */
  sr_tolerances_default(&tol);
  tol.rtol = 1e-8;
  tol.atol = 1e-10;
  sr_model *m = NULL;
  CHECK(sr_model_create(&m, "ip", NULL, 0, &lim, &tol) == SR_OK, "model: %s", sr_errmsg());
  if (!m) DONE();
  for (int which = 0; which < 3; ++which) {
    fail_at = -1;
    count = 0;
    CHECK(run(which, m) == SR_OK, "case %d without failures: %s", which, sr_errmsg());
    long total = count, failed = 0;
    for (fail_at = 0; fail_at < total; ++fail_at) {
      count = 0;
      failed += run(which, m) == SR_ENOMEM;
    }
    CHECK(failed > 0, "case %d: no allocation failure reached the caller (%ld allocations)", which,
          total);
    printf("case %d: %ld allocations, each failed in turn: %ld calls returned SR_ENOMEM\n", which,
           total, failed);
  }
  fail_at = -1;
  sr_model_free(m);
  DONE();
}
