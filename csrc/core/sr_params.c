/* The parameter tables: the ranges and defaults of the limits, the tolerances and the
 * models' own parameters (each model's rows are in its sr_model_def), one place for each.
 * sr_model_create checks its arguments against them; the Python registry reads them. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sr_model.h"

const sr_param_info sr_limit_table[SR_NLIMITS] = {
    {"p_max", SR_PARAM_REAL_OR_INF, INFINITY, 0.0, INFINITY, 0, 0, "largest push-off impulse"},
    {"t_min", SR_PARAM_REAL, 0.0, 0.0, 1e3, 0, 0, "smallest step time"},
    {"x_min", SR_PARAM_REAL, 0.0, 0.0, 2.0, 0, 1, "smallest step length"},
    {"x_max", SR_PARAM_REAL, 2.0, 0.0, 2.0, 1, 0, "largest step length"},
};

const sr_param_info sr_tol_table[SR_NTOLS] = {
    {"rtol", SR_PARAM_REAL, 1e-13, 1e-14, 1e-2, 0, 0, "CVODE relative tolerance"},
    {"atol", SR_PARAM_REAL, 1e-15, 1e-16, 1e-2, 0, 0, "CVODE absolute tolerance"},
    {"max_steps", SR_PARAM_INT, 1e5, 10.0, 1e8, 0, 0, "CVODE steps per stance phase"},
    /* a horizon CVODE cannot step to (1e-300 from t = 0) fails every step with a solver error */
    {"horizon", SR_PARAM_REAL, 1e3, 1e-6, 1e6, 0, 0, "longest stance phase"},
};

int sr_param_check(const sr_param_info *p, double v, char *msg) {
  switch (p->kind) {
    case SR_PARAM_REAL:
      return sr_check_finite_range(p->name, v, p->lo, p->hi, p->lo_open, p->hi_open, msg);
    case SR_PARAM_REAL_OR_INF:
      if (v == INFINITY || (isfinite(v) && (p->lo_open ? v > p->lo : v >= p->lo))) return SR_OK;
      snprintf(msg, SR_MSG, "%s must be %s %g (INFINITY for no limit), got %.17g", p->name,
               p->lo_open ? ">" : ">=", p->lo, v);
      return SR_EINVAL;
    case SR_PARAM_INT:
      if (v >= p->lo && v <= p->hi && v == floor(v)) return SR_OK;
      snprintf(msg, SR_MSG, "%s must be in [%.0f, %.0f], got %.17g", p->name, p->lo, p->hi, v);
      return SR_EINVAL;
    default: /* SR_PARAM_CHOICE */
      if (v >= p->lo && v <= p->hi && v == floor(v)) return SR_OK;
      snprintf(msg, SR_MSG, "%s must be %s, got %.17g", p->name, p->doc, v);
      return SR_EINVAL;
  }
}

/* The rows of a table by name into *rows, *n (0: an unknown table); *over, *nover: a model's
 * narrowed limits. */
static int table_rows(const char *table, const sr_param_info **rows, int *n,
                      const sr_param_info **over, int *nover) {
  *over = NULL;
  *nover = 0;
  if (strcmp(table, "limits") == 0) return *rows = sr_limit_table, *n = SR_NLIMITS, 1;
  if (strcmp(table, "tolerances") == 0) return *rows = sr_tol_table, *n = SR_NTOLS, 1;
  char name[64];
  const char *dot = strchr(table, '.');
  size_t len = dot ? (size_t)(dot - table) : strlen(table);
  if (len >= sizeof name) return 0;
  memcpy(name, table, len);
  name[len] = 0;
  const sr_model_def *d = sr_find_model(name);
  if (!d) return 0;
  if (!dot) return *rows = d->param_table, *n = d->nparam_table, 1;
  if (strcmp(dot, ".limits") != 0) return 0;
  *over = d->limit_table;
  *nover = d->nlimit_table;
  return *rows = sr_limit_table, *n = SR_NLIMITS, 1;
}

int sr_param_count(const char *table, int *count) {
  if (!table || !count) return sr_set_error(SR_EINVAL, "table and count must not be NULL");
  const sr_param_info *rows, *over;
  int n, nover;
  if (!table_rows(table, &rows, &n, &over, &nover))
    return sr_set_error(SR_EINVAL,
                        "no parameter table '%s' (limits, tolerances, a model's "
                        "name or '<model>.limits')",
                        table);
  *count = n;
  return SR_OK;
}

int sr_param_info_at(const char *table, int i, sr_param_info *out) {
  int n = 0;
  int st = sr_param_count(table, &n);
  if (st != SR_OK) return st;
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  if (i < 0 || i >= n)
    return sr_set_error(SR_EINVAL, "row i of table '%s' must be in [0, %d], got %d", table, n - 1,
                        i);
  const sr_param_info *rows = NULL, *over = NULL;
  int nover = 0;
  table_rows(table, &rows, &n, &over, &nover);
  *out = rows[i];
  for (int k = 0; k < nover; ++k)
    if (strcmp(over[k].name, rows[i].name) == 0) *out = over[k];
  return SR_OK;
}
