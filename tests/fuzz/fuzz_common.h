/* Shared by the libFuzzer harnesses: arbitrary bytes become arbitrary doubles (NaN, inf,
 * denormals, huge, negative) and sizes; every call must end in a valid result with finite
 * outputs or an error status with a message. Anything else traps. */
#ifndef SR_FUZZ_COMMON_H
#define SR_FUZZ_COMMON_H
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "stepreach.h"

typedef struct {
  const uint8_t *p;
  size_t n;
} fz_t;

static uint8_t fz_u8(fz_t *f) {
  if (!f->n) return 0;
  f->n--;
  return *f->p++;
}

/* A double: mostly raw bit patterns, sometimes a "nice" value in a useful range. */
static double fz_double(fz_t *f, double lo, double hi) {
  uint8_t mode = fz_u8(f);
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | fz_u8(f);
  if (mode < 96) {
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
  }
  if (mode < 112) {
    static const double sp[] = {0.0,    -0.0, INFINITY, -INFINITY, NAN,   1e-310, -1e-310, 1e308,
                                -1e308, 2.0,  1.0,      -1.0,      1e-14, 1e-2,   1e3,     1e6};
    return sp[bits % 16];
  }
  return lo + (hi - lo) * (double)(bits >> 11) * 0x1.0p-53;
}

static void fz_check(int cond) {
  if (!cond) __builtin_trap();
}

/* On error the status is negative and there is a message. */
static void fz_check_status(int st) {
  fz_check(st <= 0);
  if (st < 0) fz_check(sr_errmsg()[0] != 0);
}

static void fz_check_finite(const double *v, size_t n) {
  for (size_t i = 0; i < n; ++i) fz_check(isfinite(v[i]));
}

static sr_model *fz_model(fz_t *f) {
  sr_limits lim;
  sr_tolerances tol;
  sr_limits_default(&lim);
  sr_tolerances_default(&tol);
  uint8_t which = fz_u8(f);
  if (which & 1) lim.p_max = fz_double(f, 0, 2);
  if (which & 2) lim.t_min = fz_double(f, 0, 2);
  if (which & 4) lim.x_min = fz_double(f, 0, 1);
  if (which & 8) lim.x_max = fz_double(f, 0.5, 2);
  if (which & 16) tol.rtol = fz_double(f, 1e-12, 1e-4);
  if (which & 32) tol.atol = fz_double(f, 1e-14, 1e-4);
  if (which & 64) tol.max_steps = (long)(fz_u8(f) | (fz_u8(f) << 8)) * ((which & 128) ? -1 : 1);
  if (which & 128) tol.horizon = fz_double(f, 1, 1e3);
  sr_model *m = NULL;
  /* the model: "none" (refused), the IP, the LIP or the IP with leg mass (fuzzed parameters,
   * a law value of 2 is refused) */
  uint8_t pick = fz_u8(f);
  static const char *const names[] = {"ip", "lip", "legmass"};
  const char *name = (pick & 15) ? names[(pick >> 4) % 3] : "none";
  double par[7];
  size_t np = 0;
  if (strcmp(name, "legmass") == 0) {
    np = fz_u8(f) % 8; /* 7 is refused */
    const double lo[] = {0, 0, 0, 0, 0, 0.01, 0}, hi[] = {1, 1, 1, 0, 1, 2, 1};
    for (size_t i = 0; i < np; ++i)
      par[i] = i == 3 ? (double)(fz_u8(f) % 3) : fz_double(f, lo[i], hi[i]);
  }
  int st = sr_model_create(&m, name, np ? par : NULL, np, &lim, &tol);
  fz_check_status(st);
  fz_check((st == SR_OK) == (m != NULL));
  return m;
}
#endif
