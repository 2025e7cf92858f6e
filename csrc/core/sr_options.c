/* The region options: one table (name, default, range, kind, doc) of the fields of
 * sr_region_opts. The defaults, the range checks of sr_regions_compute and
 * sr_controls_compute, and the Python layers (through sr_region_option_info) all read it. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "sr_model.h"
#include "sr_options.h"

enum { T_SIZE, T_INT, T_DOUBLE }; /* the C type of the field */

typedef struct {
  sr_option_info info;
  size_t offset; /* of the field in sr_region_opts */
  int ctype;
  const char *choices; /* the message's "must be ..." for a field of a few values, or NULL */
  int above;           /* index of the row whose value is an open lower bound, or -1 */
  int needs;           /* index of the bool row that must be 1 for the check, or -1 */
} row_t;

#define ROW(field, ctype, kind, count, def, lo, hi, doc, choices, above, needs)               \
  {                                                                                           \
    {#field, kind, count, def, lo, hi, doc}, offsetof(sr_region_opts, field), ctype, choices, \
        above, needs                                                                          \
  }

enum {
  R_GRID,
  R_STATE_LO,
  R_STATE_HI,
  R_MAX_STEPS,
  R_TOL,
  R_THREADS,
  R_SCAN,
  R_KERNEL,
  R_KERNEL_MAX_STEPS,
  R_PATH,
  NROWS
};

static const row_t ROWS[NROWS] = {
    [R_GRID] = ROW(grid, T_SIZE, SR_OPTION_INT, 1, 200, 2, 1000000,
                   "N grid states evenly spaced over [state_lo, state_hi], both ends included",
                   NULL, -1, -1),
    [R_STATE_LO] = ROW(state_lo, T_DOUBLE, SR_OPTION_DOUBLE, 1, 0.0, -1e6, 1e6,
                       "lower end of the state interval", NULL, -1, -1),
    [R_STATE_HI] = ROW(state_hi, T_DOUBLE, SR_OPTION_DOUBLE, 1, 1.0, -1e6, 1e6,
                       "upper end of the state interval (> state_lo)", NULL, R_STATE_LO, -1),
    [R_MAX_STEPS] = ROW(max_steps, T_INT, SR_OPTION_INT, 1, 20, 1, 1000,
                        "K: C_1 .. C_K at most (fewer when C_n stops changing)", NULL, -1, -1),
    [R_TOL] = ROW(tol, T_DOUBLE, SR_OPTION_DOUBLE, 1, 1e-9, 1e-11, 1e-2,
                  "tolerance of every refined boundary (state or control units)", NULL, -1, -1),
    [R_THREADS] = ROW(threads, T_INT, SR_OPTION_INT, 1, 1, 1, 256,
                      "worker threads (the results do not depend on them)", NULL, -1, -1),
    [R_SCAN] =
        ROW(scan, T_INT, SR_OPTION_INT, 2, 32, 3, 1000,
            "samples per control of the box scan that brackets the feasible pieces", NULL, -1, -1),
    [R_KERNEL] = ROW(kernel, T_INT, SR_OPTION_BOOL, 1, 1, 0, 1,
                     "also compute the viability kernel (0/1)", "0 or 1", -1, -1),
    [R_KERNEL_MAX_STEPS] =
        ROW(kernel_max_steps, T_INT, SR_OPTION_INT, 1, 50, 1, 1000,
            "iterations K_n of the viability kernel at most", NULL, -1, R_KERNEL),
    [R_PATH] = ROW(path, T_INT, SR_OPTION_INT, 1, 0, 0, 1,
                   "0: the structured path where the model has it, 1: the generic path",
                   "0 (structured where the model has it) or 1 (generic)", -1, -1),
};

int sr_region_option_count(void) {
  return NROWS;
}

int sr_region_option_info(int i, sr_option_info *out) {
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  if (i < 0 || i >= NROWS)
    return sr_set_error(SR_EINVAL, "i must be in [0, %d], got %d", NROWS - 1, i);
  *out = ROWS[i].info;
  return SR_OK;
}

static void *field_at(sr_region_opts *o, const row_t *r, int k) {
  char *p = (char *)o + r->offset;
  return p + k * (r->ctype == T_SIZE  ? sizeof(size_t)
                  : r->ctype == T_INT ? sizeof(int)
                                      : sizeof(double));
}

static double value_at(const sr_region_opts *o, const row_t *r, int k) {
  const void *p = field_at((sr_region_opts *)o, r, k);
  return r->ctype == T_SIZE  ? (double)*(const size_t *)p
         : r->ctype == T_INT ? (double)*(const int *)p
                             : *(const double *)p;
}

void sr_region_opts_default(sr_region_opts *o) {
  if (!o) return;
  for (int i = 0; i < NROWS; ++i) {
    const row_t *r = &ROWS[i];
    for (int k = 0; k < r->info.count; ++k) {
      void *p = field_at(o, r, k);
      if (r->ctype == T_SIZE)
        *(size_t *)p = (size_t)r->info.default_value;
      else if (r->ctype == T_INT)
        *(int *)p = (int)r->info.default_value;
      else
        *(double *)p = r->info.default_value;
    }
  }
}

/* An integer field outside [lo, hi]: the message, as "max_steps must be in [1, 1000], got 0". */
static int check_int(const sr_region_opts *o, const row_t *r, int k, char *msg) {
  const void *p = field_at((sr_region_opts *)o, r, k);
  char name[64];
  if (r->info.count > 1)
    snprintf(name, sizeof name, "%s[%d]", r->info.name, k);
  else
    snprintf(name, sizeof name, "%s", r->info.name);
  if (r->ctype == T_SIZE) {
    size_t v = *(const size_t *)p;
    if (v >= (size_t)r->info.lo && v <= (size_t)r->info.hi) return SR_OK;
    snprintf(msg, SR_MSG, "%s must be in [%.0f, %.0f], got %zu", name, r->info.lo, r->info.hi, v);
    return SR_EINVAL;
  }
  int v = *(const int *)p;
  if (v >= (int)r->info.lo && v <= (int)r->info.hi) return SR_OK;
  if (r->choices)
    snprintf(msg, SR_MSG, "%s must be %s, got %d", name, r->choices, v);
  else
    snprintf(msg, SR_MSG, "%s must be in [%.0f, %.0f], got %d", name, r->info.lo, r->info.hi, v);
  return SR_EINVAL;
}

int sr_region_opts_check_ranges(const sr_region_opts *o, char *msg) {
  for (int i = 0; i < NROWS; ++i) {
    const row_t *r = &ROWS[i];
    if (r->needs >= 0 && value_at(o, &ROWS[r->needs], 0) == 0.0) continue;
    for (int k = 0; k < r->info.count; ++k) {
      if (r->ctype != T_DOUBLE) {
        if (check_int(o, r, k, msg)) return SR_EINVAL;
        continue;
      }
      double v = value_at(o, r, k);
      int bad = r->above >= 0
                    ? sr_check_finite_range(r->info.name, v, value_at(o, &ROWS[r->above], 0),
                                            r->info.hi, 1, 0, msg)
                    : sr_check_finite_range(r->info.name, v, r->info.lo, r->info.hi, 0, 0, msg);
      if (bad) return SR_EINVAL;
    }
  }
  return SR_OK;
}

double sr_region_ctol(double tol) {
  return fmax(0.1 * tol, 1e-11);
}

double sr_region_search_ctol(double tol, int state_varies) {
  return sr_region_ctol(tol) * (state_varies ? 0.1 : 0.01);
}
