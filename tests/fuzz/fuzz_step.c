/* libFuzzer harness: model creation with arbitrary limits and tolerances, then single steps,
 * a batch of steps (1 or 2 threads) and control bounds with arbitrary doubles. */
#include <stdlib.h>

#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  fz_t f = {data, size};
  sr_model *m = fz_model(&f);
  if (!m) return 0;
  sr_model_info info;
  fz_check(sr_model_info_get(m, &info) == SR_OK);
  sr_work *w = NULL;
  fz_check_status(sr_work_create(m, &w));
  if (!w) {
    sr_model_free(m);
    return 0;
  }
  for (int k = 0; k < 2; ++k) {
    double q0 = fz_double(&f, 0, 1), u[2] = {fz_double(&f, 0, 2), fz_double(&f, 0, 1.2)};
    double q1, out[16], mg[32], lo[2], hi[2];
    int32_t fail = -1;
    int st = sr_step(m, w, &q0, u, &q1, out, mg, &fail);
    fz_check_status(st);
    if (st == SR_OK) {
      fz_check(fail >= 0 && fail < SR_NFAIL);
      fz_check_finite(&q1, 1);
      fz_check_finite(out, info.nout);
      fz_check_finite(mg, info.ncon);
    }
    if (info.nprobe > 0) { /* diagnostics at an arbitrary state of an arbitrary phase */
      double y[2] = {fz_double(&f, -1.5, 1.5), fz_double(&f, -3, 3)}, pv[32];
      int ph = (int)(fz_u8(&f) % 4) - 1; /* -1 and 2 are refused */
      st = sr_model_probe(m, &q0, u, ph, y, pv);
      fz_check_status(st);
      if (st == SR_OK) fz_check_finite(pv, info.nprobe);
    }
    if (fz_u8(&f) & 1) { /* the trajectory of the same step into a small buffer */
      double tt[64], yy[128];
      int32_t pp[64];
      size_t cnt = 0;
      st = sr_step_trajectory(m, w, &q0, u, 64, tt, pp, yy, &cnt);
      fz_check_status(st);
      if (st == SR_OK) {
        size_t k = cnt < 64 ? cnt : 64;
        fz_check(cnt >= 2);
        fz_check_finite(tt, k);
        fz_check_finite(yy, k * info.ny);
      }
    }
    st = sr_control_bounds(m, w, &q0, lo, hi);
    fz_check_status(st);
    if (st == SR_OK) fz_check(!isnan(lo[0]) && !isnan(lo[1]) && !isnan(hi[0]) && !isnan(hi[1]));
  }
  size_t n = fz_u8(&f) % 9; /* 0 is refused */
  int threads = 1 + fz_u8(&f) % 2;
  double q0[8], u[16], q1[8], out[8 * 16], mg[8 * 32];
  int32_t fail[8];
  for (size_t i = 0; i < n; ++i) {
    q0[i] = fz_double(&f, 0, 1);
    u[2 * i] = fz_double(&f, 0, 2);
    u[2 * i + 1] = fz_double(&f, 0, 1.2);
  }
  int st = sr_step_batch(m, n, q0, u, threads, q1, out, mg, fail);
  fz_check_status(st);
  if (st == SR_OK) {
    fz_check_finite(q1, n);
    fz_check_finite(out, n * info.nout);
    fz_check_finite(mg, n * info.ncon);
  }
  sr_work_free(w);
  sr_model_free(m);
  return 0;
}
