/* libFuzzer harness: the region engine and the controls query with arbitrary grids, target
 * intervals and options. Sizes are clamped here (grid <= 6, scan <= 6, steps <= 3) so that an
 * input takes well under a second; the values themselves are arbitrary. */
#include <stdlib.h>

#include "fuzz_common.h"

static void check_regions(const sr_regions *r) {
  int ns = -1;
  fz_check(sr_regions_steps(r, &ns) == SR_OK && ns >= 0);
  const double *s;
  size_t N;
  fz_check(sr_regions_grid(r, &s, &N) == SR_OK);
  fz_check_finite(s, N);
  for (int n = 0; n <= ns; ++n) {
    const double *iv;
    size_t c;
    fz_check(sr_regions_C(r, n, &iv, &c) == SR_OK);
    fz_check_finite(iv, 2 * c);
    for (size_t k = 0; k < c; ++k) fz_check(iv[2 * k] <= iv[2 * k + 1]);
    if (n >= 1)
      for (size_t i = 0; i < N; ++i)
        for (int ctl = 0; ctl < 2; ++ctl) {
          fz_check(sr_regions_extended(r, n, ctl, i, &iv, &c) == SR_OK);
          fz_check_finite(iv, 2 * c);
        }
  }
  fz_check_status(sr_regions_C(r, ns + 1, NULL, NULL));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  fz_t f = {data, size};
  sr_model *m = fz_model(&f);
  if (!m) return 0;
  sr_region_opts o;
  sr_region_opts_default(&o);
  uint8_t b = fz_u8(&f);
  o.grid = b % 7; /* 0, 1 are refused */
  o.max_steps = (int)(fz_u8(&f) % 4);
  o.scan[0] = (int)(fz_u8(&f) % 7);
  o.scan[1] = (int)(fz_u8(&f) % 7);
  o.kernel = fz_u8(&f) & 1;
  o.kernel_max_steps = 1 + fz_u8(&f) % 3;
  o.threads = 1 + fz_u8(&f) % 2;
  if (b & 128) o.tol = fz_double(&f, 1e-10, 1e-3);
  if (b & 64) {
    o.state_lo = fz_double(&f, 0, 0.5);
    o.state_hi = fz_double(&f, 0.5, 1);
  }
  size_t nt = fz_u8(&f) % 4;
  double target[8];
  for (size_t k = 0; k < nt; ++k) {
    target[2 * k] = fz_double(&f, 0, 1);
    target[2 * k + 1] = (fz_u8(&f) & 1) ? target[2 * k] : fz_double(&f, 0, 1);
  }
  sr_regions *r = NULL;
  int st = sr_regions_compute(m, target, nt, &o, NULL, &r);
  fz_check_status(st);
  fz_check((st == SR_OK) == (r != NULL));
  if (r) {
    check_regions(r);
    sr_regions_free(r);
  }
  /* feasible controls at a few states, with and without a fixed control */
  size_t n = fz_u8(&f) % 4;
  double states[3], fixed[3];
  for (size_t i = 0; i < n; ++i) {
    states[i] = fz_double(&f, 0, 1);
    fixed[i] = fz_double(&f, 0, 1.5);
  }
  int fc = (int)(fz_u8(&f) % 4) - 2; /* -2 is refused */
  o.grid = 2;
  st = sr_controls_compute(m, n, states, fc, fixed, target, nt, &o, &r);
  fz_check_status(st);
  if (r) {
    check_regions(r);
    sr_regions_free(r);
  }
  sr_model_free(m);
  return 0;
}
