/* Batches on worker threads (csrc/step/sr_batch.c): at any number of threads a batch gives
 * bitwise what one work gives step by step (sr_step, sr_control_bounds), and an invalid row
 * is reported at the smallest index that fails, whichever thread met it. */
#include <string.h>

#include "check.h"
#include "stepreach.h"

#define NB 41

int main(void) {
  sr_model *m = model_or_exit("ip");
  sr_model_info info;
  CHECK(!sr_model_info_get(m, &info) && info.nq == 1 && info.nu == 2 && info.nout <= 16 &&
            info.ncon <= 16,
        "the IP's dimensions");
  int nout = info.nout, ncon = info.ncon;
  double q0[NB], u[2 * NB];
  for (int i = 0; i < NB; ++i) {
    q0[i] = 0.3 + 0.9 * urand();
    u[2 * i] = 0.2 + 0.6 * urand();
    u[2 * i + 1] = 0.2 * urand();
  }
  /* the reference: one work, one step after another */
  sr_work *w;
  CHECK(!sr_work_create(m, &w), "%s", sr_errmsg());
  double q1r[NB], outr[NB * 16], mgr[NB * 16], lor[2 * NB], hir[2 * NB];
  int32_t fr[NB];
  for (int i = 0; i < NB; ++i) {
    CHECK(!sr_step(m, w, &q0[i], &u[2 * i], &q1r[i], &outr[i * nout], &mgr[i * ncon], &fr[i]),
          "step %d: %s", i, sr_errmsg());
    CHECK(!sr_control_bounds(m, w, &q0[i], &lor[2 * i], &hir[2 * i]), "bounds %d", i);
  }
  for (int threads = 1; threads <= 5; ++threads) {
    double q1[NB], out[NB * 16], mg[NB * 16], lo[2 * NB], hi[2 * NB];
    int32_t f[NB];
    CHECK(!sr_step_batch(m, NB, q0, u, threads, q1, out, mg, f), "%s", sr_errmsg());
    CHECK(!memcmp(q1, q1r, sizeof q1) && !memcmp(f, fr, sizeof f) &&
              !memcmp(out, outr, sizeof(double) * NB * nout) &&
              !memcmp(mg, mgr, sizeof(double) * NB * ncon),
          "threads %d: the batch differs from the steps one by one", threads);
    CHECK(!sr_control_bounds_batch(m, NB, q0, threads, lo, hi), "%s", sr_errmsg());
    CHECK(!memcmp(lo, lor, sizeof lo) && !memcmp(hi, hir, sizeof hi),
          "threads %d: the bounds batch differs", threads);
    /* invalid states at rows 29 and 7 (NaN): the error names row 7 */
    double qb[NB];
    memcpy(qb, q0, sizeof qb);
    qb[29] = NAN;
    qb[7] = NAN;
    int st = sr_step_batch(m, NB, qb, u, threads, q1, NULL, NULL, NULL);
    CHECK(st == SR_EINVAL && strstr(sr_errmsg(), "at index 7") != NULL,
          "threads %d: error %d '%s' should name index 7", threads, st, sr_errmsg());
  }
  sr_work_free(w);
  sr_model_free(m);
  DONE();
}
