/* Errors, defaults, model objects and their queries. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_model.h"

/* the version, from project() in CMakeLists.txt */
#ifndef SR_VERSION_STRING
#error "SR_VERSION_STRING is not defined: build through CMakeLists.txt, which defines it"
#endif

static _Thread_local char sr_errbuf[SR_MSG];

const char *sr_errmsg(void) {
  return sr_errbuf;
}
const char *sr_version(void) {
  return SR_VERSION_STRING;
}

int sr_set_error(int status, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(sr_errbuf, sizeof sr_errbuf, fmt, ap);
  va_end(ap);
  return status;
}

static const char *const failure_names[SR_NFAIL] = {
    "none",    "push_off",  "step_length", "flight",    "step_time",
    "impulse", "fall_back", "stall",       "placement", "torque"};

const char *sr_failure_name(int code) {
  return (code >= 0 && code < SR_NFAIL) ? failure_names[code] : "unknown";
}

/* Check that v is finite and inside [lo, hi] (open ends on request); on failure write a
 * message naming the parameter and its range into msg and return SR_EINVAL. */
/* v in the fewest significant digits (up to 17) that read back as v: 1e-11, not
 * 9.9999999999999994e-12. */
static const char *shortest(double v, char *buf, size_t n) {
  if (isfinite(v) && v == floor(v) && fabs(v) < 1e15) { /* an integer as one: 1000, not 1e+03 */
    snprintf(buf, n, "%.0f", v);
    return buf;
  }
  for (int p = 1; p <= 17; ++p) {
    snprintf(buf, n, "%.*g", p, v);
    if (!isfinite(v) || strtod(buf, NULL) == v) break;
  }
  return buf;
}

int sr_check_finite_range(const char *name, double v, double lo, double hi, int lo_open,
                          int hi_open, char *msg) {
  int bad =
      !isfinite(v) || (lo_open ? !(v > lo) : !(v >= lo)) || (hi_open ? !(v < hi) : !(v <= hi));
  if (!bad) return SR_OK;
  char a[40], b[40], c[40];
  snprintf(msg, SR_MSG, "%s must be finite and in %c%s, %s%c, got %s", name, lo_open ? '(' : '[',
           shortest(lo, a, sizeof a), shortest(hi, b, sizeof b), hi_open ? ')' : ']',
           shortest(v, c, sizeof c));
  return SR_EINVAL;
}

void sr_limits_default(sr_limits *lim) {
  if (!lim) return;
  lim->p_max = sr_limit_table[0].default_value;
  lim->t_min = sr_limit_table[1].default_value;
  lim->x_min = sr_limit_table[2].default_value;
  lim->x_max = sr_limit_table[3].default_value;
}

void sr_tolerances_default(sr_tolerances *tol) {
  if (!tol) return;
  tol->rtol = sr_tol_table[0].default_value;
  tol->atol = sr_tol_table[1].default_value;
  tol->max_steps = (long)sr_tol_table[2].default_value;
  tol->horizon = sr_tol_table[3].default_value;
}

/* The limits against the common table, each row replaced by the model's narrower one where it
 * has one. */
static int check_limits(const sr_model_def *def, const sr_limits *l, char *msg) {
  const double v[SR_NLIMITS] = {l->p_max, l->t_min, l->x_min, l->x_max};
  for (int i = 0; i < SR_NLIMITS; ++i) {
    const sr_param_info *row = &sr_limit_table[i];
    for (int k = 0; k < def->nlimit_table; ++k)
      if (strcmp(def->limit_table[k].name, row->name) == 0) row = &def->limit_table[k];
    if (sr_param_check(row, v[i], msg)) return SR_EINVAL;
  }
  if (!(l->x_min < l->x_max)) {
    snprintf(msg, SR_MSG, "x_min must be < x_max, got x_min = %.17g, x_max = %.17g", l->x_min,
             l->x_max);
    return SR_EINVAL;
  }
  return SR_OK;
}

static int check_tolerances(const sr_tolerances *t, char *msg) {
  const double v[SR_NTOLS] = {t->rtol, t->atol, (double)t->max_steps, t->horizon};
  for (int i = 0; i < SR_NTOLS; ++i)
    if (sr_param_check(&sr_tol_table[i], v[i], msg)) return SR_EINVAL;
  return SR_OK;
}

int sr_model_structured(const sr_model *m) {
  const sr_model_def *d = m->def;
  return d->structured && (!d->has_structure || d->has_structure(m->params, &m->lim));
}

int sr_model_create_def(sr_model **out, const sr_model_def *def, const double *params,
                        size_t nparams, const sr_limits *lim, const sr_tolerances *tol) {
  char msg[SR_MSG];
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!def) return sr_set_error(SR_EINVAL, "model definition must not be NULL");
  if (def->nq < 1 || def->nq > SR_MAX_Q || def->nu < 0 || def->nu > SR_MAX_U || def->ny < 1 ||
      def->ny > SR_MAX_Y || def->ncon > SR_MAX_CON || def->nout > SR_MAX_OUT || def->nphases < 1 ||
      def->nphases > SR_MAX_PHASES || def->params_size > sizeof(((sr_model *)0)->params))
    return sr_set_error(SR_EINTERNAL, "model '%s': dimensions out of the supported range",
                        def->name);
  if (nparams > 0 && !params)
    return sr_set_error(SR_EINVAL, "params must not be NULL when nparams = %zu", nparams);
  sr_limits l;
  sr_tolerances t;
  if (lim)
    l = *lim;
  else
    sr_limits_default(&l);
  if (tol)
    t = *tol;
  else
    sr_tolerances_default(&t);
  if (check_limits(def, &l, msg) || check_tolerances(&t, msg) ||
      (def->check_limits && def->check_limits(&l, msg)))
    return sr_set_error(SR_EINVAL, "%s", msg);
  sr_model *m = calloc(1, sizeof *m);
  if (!m) return sr_set_error(SR_ENOMEM, "out of memory creating model '%s'", def->name);
  m->def = def;
  m->lim = l;
  m->tol = t;
  if (def->init_params) {
    if (def->init_params(m->params, params, nparams, msg)) {
      free(m);
      return sr_set_error(SR_EINVAL, "%s", msg);
    }
  } else if (nparams != 0) {
    free(m);
    return sr_set_error(SR_EINVAL, "model '%s' takes no parameters, got %zu", def->name, nparams);
  }
  *out = m;
  return SR_OK;
}

int sr_model_create(sr_model **out, const char *name, const double *params, size_t nparams,
                    const sr_limits *lim, const sr_tolerances *tol) {
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!name) return sr_set_error(SR_EINVAL, "model name must not be NULL");
  const sr_model_def *def = sr_find_model(name);
  if (!def) {
    char known[256] = "";
    size_t len = 0;
    const char *k;
    for (size_t i = 0; (k = sr_model_name_at(i)) != NULL && len < sizeof known; ++i)
      len += (size_t)snprintf(known + len, sizeof known - len, "%s\"%s\"", i ? ", " : "", k);
    return sr_set_error(SR_EINVAL, "unknown model '%.64s' (known: %s)", name, known);
  }
  return sr_model_create_def(out, def, params, nparams, lim, tol);
}

int sr_model_recheck_create(const sr_model *m, double tol_factor, sr_model **out) {
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (!(tol_factor >= 1e-6 && tol_factor <= 1.0))
    return sr_set_error(SR_EINVAL, "tol_factor must be in [1e-6, 1], got %.17g", tol_factor);
  sr_model *c = malloc(sizeof *c);
  if (!c) return sr_set_error(SR_ENOMEM, "out of memory copying model '%s'", m->def->name);
  *c = *m;
  c->bdf = 1;
  c->tol.rtol = fmax(m->tol.rtol * tol_factor, 1e-15);
  c->tol.atol = fmax(m->tol.atol * tol_factor, 1e-300);
  *out = c;
  return SR_OK;
}

void sr_model_free(sr_model *m) {
  free(m);
}

int sr_model_phase0_control(const sr_model *m, int *control) {
  if (!m || !control) return sr_set_error(SR_EINVAL, "model and control must not be NULL");
  *control = m->def->phase0_by_end_control && m->def->nphases > 1 ? m->def->end_control : -1;
  return SR_OK;
}

int sr_model_info_get(const sr_model *m, sr_model_info *info) {
  if (!m || !info) return sr_set_error(SR_EINVAL, "model and info must not be NULL");
  info->name = m->def->name;
  info->nq = m->def->nq;
  info->nu = m->def->nu;
  info->nout = m->def->nout;
  info->ncon = m->def->ncon;
  info->nprobe = m->def->nprobe;
  info->nphases = m->def->nphases;
  info->ny = m->def->ny;
  return SR_OK;
}

static const char *name_at(const char *const *names, int n, int i) {
  return (names && i >= 0 && i < n) ? names[i] : NULL;
}
const char *sr_model_state_name(const sr_model *m, int i) {
  return m ? name_at(m->def->state_names, m->def->nq, i) : NULL;
}
const char *sr_model_control_name(const sr_model *m, int i) {
  return m ? name_at(m->def->control_names, m->def->nu, i) : NULL;
}
const char *sr_model_output_name(const sr_model *m, int i) {
  return m ? name_at(m->def->output_names, m->def->nout, i) : NULL;
}
const char *sr_model_margin_name(const sr_model *m, int i) {
  return m ? name_at(m->def->margin_names, m->def->ncon, i) : NULL;
}
const char *sr_model_probe_name(const sr_model *m, int i) {
  return m ? name_at(m->def->probe_names, m->def->nprobe, i) : NULL;
}

int sr_model_limits(const sr_model *m, sr_limits *lim) {
  if (!m || !lim) return sr_set_error(SR_EINVAL, "model and lim must not be NULL");
  *lim = m->lim;
  return SR_OK;
}

int sr_model_tolerances(const sr_model *m, sr_tolerances *tol) {
  if (!m || !tol) return sr_set_error(SR_EINVAL, "model and tol must not be NULL");
  *tol = m->tol;
  return SR_OK;
}
