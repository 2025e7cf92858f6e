/* Models from generated kernels (stepreach.h, "models from generated kernels"): a model
 * definition written in Python is compiled into plain C kernels (python/stepreach/usermodel),
 * whose addresses this file wraps into an sr_model_def. Nothing here knows the model: the
 * callbacks call the kernels with the step's inputs gathered in one vector. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_model.h"

#define NK_PHASE (3 + SR_NFAIL)
#define W_Q0     4 /* w = (p_max, t_min, x_min, x_max, q0, u...) */

struct sr_user_def {
  sr_model_def def; /* first: a model's def points here */
  char *strings;    /* every name, one block */
  const char *names[1 + SR_MAX_U + SR_MAX_OUT + SR_MAX_CON + 32];
  int codes[SR_MAX_CON];
  unsigned char box[SR_MAX_CON], landing[SR_MAX_CON];
  double state_range[2], control_range[2 * SR_MAX_U];
  double pdef[32], plo[32], phi[32];
  int nparams;
  int map_fail[SR_MAX_PHASES];
  sr_kernel begin, bounds, rhs[SR_MAX_PHASES], roots[SR_MAX_PHASES], map[SR_MAX_PHASES];
  sr_kernel finish[SR_MAX_PHASES][SR_NFAIL];
  const char *const *param_names;
};

static const struct sr_user_def *udef(const sr_step_ctx *c) {
  return (const struct sr_user_def *)c->m->def;
}

/* w of a step: the limits, the state and the controls (nu may be 0 values of u: bounds) */
static void fill_w(const sr_step_ctx *c, double *w, int with_u) {
  w[0] = c->lim->p_max;
  w[1] = c->lim->t_min;
  w[2] = c->lim->x_min;
  w[3] = c->lim->x_max;
  w[W_Q0] = c->q0[0];
  for (int i = 0; i < c->m->def->nu; ++i) w[W_Q0 + 1 + i] = with_u ? c->u[i] : 0.0;
}

static int u_init(void *params, const double *v, size_t n, char *msg) {
  (void)params;
  (void)v;
  (void)n;
  (void)msg;
  return 0; /* sr_user_model_create fills the block itself (it needs the definition) */
}

static int u_check_state(const sr_step_ctx *c, char *msg) {
  const struct sr_user_def *d = udef(c);
  return sr_check_finite_range(d->def.state_names[0], c->q0[0], d->state_range[0],
                               d->state_range[1], 0, 0, msg);
}

static int u_check_control(const sr_step_ctx *c, char *msg) {
  const struct sr_user_def *d = udef(c);
  for (int i = 0; i < d->def.nu; ++i)
    if (sr_check_finite_range(d->def.control_names[i], c->u[i], d->control_range[2 * i],
                              d->control_range[2 * i + 1], 0, 0, msg))
      return SR_EINVAL;
  return 0;
}

static int u_begin(sr_step_ctx *c, double *y0, double *out, double *mg) {
  fill_w(c, c->aux, 1);
  udef(c)->begin(0.0, NULL, c->params, c->aux, y0, out, mg);
  return 0;
}

static int u_rhs(const sr_step_ctx *c, int k, double t, const double *y, double *yd) {
  udef(c)->rhs[k](t, y, c->params, c->aux, yd, NULL, NULL);
  return 0;
}

static int u_roots(const sr_step_ctx *c, int k, double t, const double *y, double *g) {
  udef(c)->roots[k](t, y, c->params, c->aux, g, NULL, NULL);
  return 0;
}

static void fold_start(const sr_step_ctx *c, int k, const double *y, double *mg) {
  const sr_phase_def *ph = &c->m->def->phases[k];
  double g[SR_MAX_ROOTS];
  udef(c)->roots[k](0.0, y, c->params, c->aux, g, NULL, NULL);
  for (int i = 0; i < ph->nevents; ++i)
    if (ph->events[i].kind == SR_EV_PATH) {
      double *m = &mg[ph->events[i].margin];
      if (isnan(*m) || g[i] < *m) *m = g[i];
      ++i;
    }
}

static int u_transition(sr_step_ctx *c, int k, double t, const double *y, double *yn, double *out,
                        double *mg) {
  const struct sr_user_def *d = udef(c);
  double v[SR_MAX_Y + 1];
  d->map[k](t, y, c->params, c->aux, v, out, mg);
  memcpy(yn, v, sizeof(double) * d->def.ny);
  double ok = v[d->def.ny];
  if (!(ok > 0.0)) { /* -ok: the failure code, when it is one */
    fold_start(c, k + 1, yn, mg);
    int code = (ok <= -1.0 && ok >= -(SR_NFAIL - 1)) ? (int)(-ok) : d->map_fail[k];
    return code;
  }
  return 0;
}

static int u_finish(sr_step_ctx *c, int k, int fail, double t, const double *y, double *q1,
                    double *out, double *mg) {
  const struct sr_user_def *d = udef(c);
  if (fail < 0 || fail >= SR_NFAIL) return -1;
  d->finish[k][fail](t, y, c->params, c->aux, q1, out, mg);
  return 0;
}

static int u_control_bounds(sr_step_ctx *c, sr_work *w, double *lo, double *hi) {
  (void)w;
  const struct sr_user_def *d = udef(c);
  double v[2 * SR_MAX_U], ww[W_Q0 + 1 + SR_MAX_U];
  fill_w(c, ww, 0);
  d->bounds(0.0, NULL, c->params, ww, v, NULL, NULL);
  for (int i = 0; i < d->def.nu; ++i) {
    /* inside the valid controls, which check_control accepts */
    lo[i] = fmax(v[i], d->control_range[2 * i]);
    hi[i] = fmin(v[d->def.nu + i], d->control_range[2 * i + 1]);
    if (isnan(v[i]) || isnan(v[d->def.nu + i]))
      return sr_set_error(SR_EINVAL,
                          "model '%s': the bounds of control %s are not finite "
                          "at %s = %.17g",
                          d->def.name, d->def.control_names[i], d->def.state_names[0], c->q0[0]);
  }
  return 0;
}

/* ------------------------------------------------------ the structured path's claim */
/* Phase 1's right-hand side at (x, r): its kernels use no step input (the definition's check
 * in Python), so w is zeros, as the backward curves' integration has it. */
static void rhs1(const struct sr_user_def *d, const void *params, double x, double r, double *f) {
  double y[2] = {x, r}, w[W_Q0 + 1 + SR_MAX_U] = {0};
  d->rhs[1](0.0, y, params, w, f, NULL, NULL);
}

/* The slope dr/dx of the stable manifold of phase 1's equilibrium at (0, 0), from its
 * Jacobian by central differences; 1 if the equilibrium is not a saddle. */
static int stable_slope(const struct sr_user_def *d, const void *params, double *slope) {
  const double h = 1e-6;
  double fp[2], fm[2], J[4];
  rhs1(d, params, h, 0.0, fp);
  rhs1(d, params, -h, 0.0, fm);
  J[0] = (fp[0] - fm[0]) / (2 * h);
  J[2] = (fp[1] - fm[1]) / (2 * h);
  rhs1(d, params, 0.0, h, fp);
  rhs1(d, params, 0.0, -h, fm);
  J[1] = (fp[0] - fm[0]) / (2 * h);
  J[3] = (fp[1] - fm[1]) / (2 * h);
  double tr = J[0] + J[3], det = J[0] * J[3] - J[1] * J[2], disc = tr * tr - 4.0 * det;
  if (!(disc > 0.0)) return 1;
  double lam = 0.5 * (tr - sqrt(disc)); /* the negative eigenvalue of a saddle */
  if (!(lam < 0.0) || !(det < 0.0)) return 1;
  double v0 = J[1], v1 = lam - J[0];
  if (fabs(v0) < 1e-12) {
    v0 = lam - J[3];
    v1 = J[2];
  }
  if (!(fabs(v0) > 1e-12)) return 1;
  *slope = v1 / v0;
  return !isfinite(*slope);
}

/* The section states: (0, q) for q > 0, and for q = 0 a point on the stable manifold of the
 * equilibrium next to it, 1e-6 before the section (as the built-in models place it). */
static int u_section_start(const sr_step_ctx *c, double q, double *y) {
  double k;
  y[0] = 0.0;
  y[1] = q;
  if (q > 0.0) return 0;
  if (q < 0.0 || stable_slope(udef(c), c->params, &k)) return 1; /* no section state */
  y[0] = -1e-6;
  y[1] = -1e-6 * k;
  return !(y[1] > 0.0);
}

#define CLAIM(...) (snprintf(msg, SR_MSG, __VA_ARGS__), SR_EINVAL)

/* Phase 1's promises on samples of configurations in [config_min, 0) and rates in
 * [1e-3, 1e2]: an equilibrium at the section that is a saddle; the acceleration at rate 0 is
 * negative (a trajectory that stops does not reach the section: those that do keep rate > 0);
 * every path margin grows along the flow where it holds (so a margin that holds at the
 * phase's start is smallest there; one that does not fails the step at once). */
static int claim_phase1(const struct sr_user_def *d, const sr_model *m, char *msg) {
  const char *nm = d->def.name;
  double f[2], k, cmin = d->def.curve_config_min;
  rhs1(d, m->params, 0.0, 0.0, f);
  if (!(fabs(f[0]) <= 1e-9 && fabs(f[1]) <= 1e-9))
    return CLAIM(
        "model '%s', structured: phase 1 has no equilibrium at the section "
        "(configuration 0, rate 0): dy/dt = (%g, %g) there",
        nm, f[0], f[1]);
  if (stable_slope(d, m->params, &k) || !(k < 0.0))
    return CLAIM(
        "model '%s', structured: phase 1's equilibrium at the section is not a "
        "saddle with a stable manifold from configurations < 0 at rates > 0",
        nm);
  const sr_phase_def *ph = &d->def.phases[1];
  for (int i = 0; i < 64; ++i) {
    double x = cmin * (64 - i) / 64.0;
    rhs1(d, m->params, x, 0.0, f);
    if (!(f[1] < 0.0))
      return CLAIM(
          "model '%s', structured: at configuration %.6g and rate 0 phase 1's "
          "acceleration is %.6g, not < 0 (a trajectory that stops could still "
          "reach the section)",
          nm, x, f[1]);
    for (int j = 0; j <= 40; ++j) {
      double y[2] = {x, 1e-3 * pow(1e5, j / 40.0)}, g[SR_MAX_ROOTS];
      double w[W_Q0 + 1 + SR_MAX_U] = {0};
      d->roots[1](0.0, y, m->params, w, g, NULL, NULL);
      for (int e = 0; e < ph->nevents; ++e) {
        if (ph->events[e].kind != SR_EV_PATH) continue;
        double c = g[e], dc = g[e + 1];
        ++e;
        /* a margin below 1e-12 (under any feasibility tolerance, sr_region_ctol) at the start
         * fails the step there, or is the boundary itself */
        if (!isfinite(c) || fabs(c) >= SR_UNLIMITED || c <= 1e-12) continue;
        if (!(dc >= -1e-12 * (1.0 + fabs(c))))
          return CLAIM(
              "model '%s', structured: phase 1's path margin '%s' falls along the "
              "flow (d/dt = %.6g at configuration %.6g, rate %.6g): it must be "
              "smallest at the phase's start",
              nm, d->def.margin_names[ph->events[e - 1].margin], dc, y[0], y[1]);
      }
    }
  }
  return 0;
}

/* The trajectory of the step (q, u) into *tt, *ph, *yy (grown as it needs), its length in *n. */
static int claim_trajectory(const sr_model *m, sr_work *wk, double q, const double *u, size_t *cap,
                            double **tt, int32_t **ph, double **yy, size_t *n) {
  for (;;) {
    int st = sr_step_trajectory(m, wk, &q, u, *cap, *tt, *ph, *yy, n);
    if (st || *n <= *cap) return st;
    double *t2 = realloc(*tt, sizeof(double) * *n), *y2 = realloc(*yy, sizeof(double) * 2 * *n);
    if (t2) *tt = t2;
    if (y2) *yy = y2;
    int32_t *p2 = realloc(*ph, sizeof(int32_t) * *n);
    if (p2) *ph = p2;
    if (!t2 || !y2 || !p2) return sr_set_error(SR_ENOMEM, "out of memory checking a claim");
    *cap = *n;
  }
}

/* Phase 0's end event along the step from each of 7 states of the valid range with the end
 * control at its box's upper end, evaluated at every point for 9 values of the end control
 * across its box: for each value it rises through 0 at most once (once >= 0 it stays), and at
 * every point it falls with the end control, so that a larger value ends phase 0 later. A
 * state whose step cannot be taken makes the claim fail (it could not be checked there). */
static int claim_phase0(const struct sr_user_def *d, const sr_model *m, char *msg) {
  enum { NS = 7, NU = 9 };
  const sr_model_def *df = &d->def;
  int ec = df->end_control, st = 0, checked = 0;
  size_t cap = 4096;
  double *tt = malloc(sizeof(double) * cap), *yy = malloc(sizeof(double) * 2 * cap);
  int32_t *ph = malloc(sizeof(int32_t) * cap);
  sr_work *wk = NULL;
  if (!tt || !yy || !ph || sr_work_create(m, &wk)) {
    free(tt);
    free(yy);
    free(ph);
    return sr_set_error(SR_ENOMEM, "out of memory checking a structured claim");
  }
  for (int i = 0; i < NS && !st; ++i) {
    double q = d->state_range[0] + (d->state_range[1] - d->state_range[0]) * (i + 0.5) / NS;
    double lo[SR_MAX_U], hi[SR_MAX_U], u[SR_MAX_U];
    size_t n = 0;
    int e = sr_control_bounds(m, wk, &q, lo, hi);
    if (!e && !(lo[ec] < hi[ec])) continue; /* no box of the end control to check here */
    for (int j = 0; !e && j < df->nu; ++j) u[j] = lo[j];
    u[ec] = hi[ec];
    if (!e) e = claim_trajectory(m, wk, q, u, &cap, &tt, &ph, &yy, &n);
    if (e) {
      st = CLAIM("model '%s', structured: the claim could not be checked at %s = %.6g: %s",
                 df->name, df->state_names[0], q, sr_errmsg());
      break;
    }
    ++checked;
    sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = &q, .u = u};
    int reached[NU] = {0};
    for (size_t k = 0; k < n && ph[k] == 0 && !st; ++k) {
      double prev = INFINITY;
      for (int a = 0; a < NU && !st; ++a) {
        double g[SR_MAX_ROOTS], ua = lo[ec] + (hi[ec] - lo[ec]) * a / (NU - 1.0);
        u[ec] = ua;
        fill_w(&c, c.aux, 1);
        d->roots[0](tt[k], &yy[2 * k], m->params, c.aux, g, NULL, NULL);
        if (!(g[0] <= prev + 1e-12 * (1.0 + fabs(prev))))
          st = CLAIM(
              "model '%s', structured: phase 0's end event grows with %s (at %s = "
              "%.6g, t = %.6g): a larger %s must end phase 0 later",
              df->name, df->control_names[ec], df->state_names[0], q, tt[k], df->control_names[ec]);
        else if (reached[a] && g[0] < 0.0)
          st = CLAIM(
              "model '%s', structured: phase 0's end event falls back through 0 at "
              "t = %.6g (%s = %.6g, %s = %.6g): it must rise through 0 once",
              df->name, tt[k], df->state_names[0], q, df->control_names[ec], ua);
        reached[a] |= g[0] >= 0.0;
        prev = g[0];
      }
    }
  }
  if (!st && !checked)
    st = CLAIM(
        "model '%s', structured: no state of the valid range has a box of %s to "
        "check the claim on",
        df->name, df->control_names[ec]);
  sr_work_free(wk);
  free(tt);
  free(yy);
  free(ph);
  return st;
}

static int bad(const char *what) {
  return sr_set_error(SR_EINVAL, "user model: %s", what);
}

int sr_user_def_create(const sr_user_model *s, sr_user_def **out) {
  if (!out) return bad("out must not be NULL");
  *out = NULL;
  if (!s) return bad("the description must not be NULL");
  if (!s->name || !s->state_name) return bad("name and state_name must not be NULL");
  if (s->nu < 1 || s->nu > 2) return bad("nu must be 1 or 2");
  if (s->ny < 1 || s->ny > SR_MAX_Y) return bad("ny must be in [1, 16]");
  if (s->nphases < 1 || s->nphases > SR_MAX_PHASES) return bad("nphases must be in [1, 4]");
  if (s->nout < 0 || s->nout > SR_MAX_OUT) return bad("nout must be in [0, 16]");
  if (s->ncon < 0 || s->ncon > SR_MAX_CON) return bad("ncon must be in [0, 24]");
  if (s->nparams < 0 || s->nparams > 32) return bad("nparams must be in [0, 32]");
  if (s->nkernels != (size_t)(2 + s->nphases * NK_PHASE))
    return sr_set_error(SR_EINVAL, "user model: nkernels must be %d, got %zu",
                        2 + s->nphases * NK_PHASE, s->nkernels);
  if (!s->kernels || !s->nevents || !s->event_kind || !s->event_direction || !s->event_code ||
      !s->event_margin || !s->map_fail_code || !s->state_range || !s->control_range ||
      !s->scan_cap || !s->control_names || (s->nout && !s->output_names) ||
      (s->ncon && (!s->margin_names || !s->margin_codes || !s->margin_box || !s->margin_landing)) ||
      (s->nparams && (!s->param_names || !s->param_default || !s->param_lo || !s->param_hi)))
    return bad("an array of the description is NULL");
  struct sr_user_def *d = calloc(1, sizeof *d);
  if (!d) return sr_set_error(SR_ENOMEM, "out of memory for a user model");
  /* the names, copied into one block */
  const char *src[1 + 1 + SR_MAX_U + SR_MAX_OUT + SR_MAX_CON + 32];
  int ns = 0;
  src[ns++] = s->name;
  src[ns++] = s->state_name;
  for (int i = 0; i < s->nu; ++i) src[ns++] = s->control_names[i];
  for (int i = 0; i < s->nout; ++i) src[ns++] = s->output_names[i];
  for (int i = 0; i < s->ncon; ++i) src[ns++] = s->margin_names[i];
  for (int i = 0; i < s->nparams; ++i) src[ns++] = s->param_names[i];
  size_t len = 0;
  for (int i = 0; i < ns; ++i) {
    if (!src[i]) {
      free(d);
      return bad("a name is NULL");
    }
    len += strlen(src[i]) + 1;
  }
  if (!(d->strings = malloc(len))) {
    free(d);
    return sr_set_error(SR_ENOMEM, "out of memory");
  }
  const char *copy[sizeof src / sizeof src[0]];
  char *at = d->strings;
  for (int i = 0; i < ns; ++i) {
    size_t n = strlen(src[i]) + 1;
    memcpy(at, src[i], n);
    copy[i] = at;
    at += n;
  }
  memcpy(d->names, copy + 1, sizeof(char *) * (size_t)(ns - 1));
  int o = 0;
  sr_model_def *m = &d->def;
  m->name = copy[0];
  m->state_names = &d->names[o];
  o += 1;
  m->control_names = &d->names[o];
  o += s->nu;
  m->output_names = &d->names[o];
  o += s->nout;
  m->margin_names = &d->names[o];
  o += s->ncon;
  d->param_names = &d->names[o];
  m->nq = 1;
  m->nu = s->nu;
  m->ny = s->ny;
  m->nout = s->nout;
  m->ncon = s->ncon;
  m->nphases = s->nphases;
  for (int i = 0; i < s->ncon; ++i) {
    if (s->margin_codes[i] < 1 || s->margin_codes[i] >= SR_NFAIL) {
      sr_user_def_free(d);
      return sr_set_error(SR_EINVAL,
                          "user model: margin %d has failure code %d, not in "
                          "[1, %d]",
                          i, s->margin_codes[i], SR_NFAIL - 1);
    }
    d->codes[i] = s->margin_codes[i];
    d->box[i] = s->margin_box[i];
    d->landing[i] = s->margin_landing[i];
  }
  m->margin_codes = d->codes;
  m->margin_box = d->box;
  m->margin_landing = d->landing;
  for (int k = 0; k < s->nphases; ++k) {
    int ne = s->nevents[k];
    if (ne < 1 || ne > SR_USER_MAX_EVENTS) {
      sr_user_def_free(d);
      return bad("nevents must be in [1, 16]");
    }
    m->phases[k].nevents = ne;
    int has_end = 0;
    for (int i = 0; i < ne; ++i) {
      sr_event_def *e = &m->phases[k].events[i];
      int j = k * SR_USER_MAX_EVENTS + i;
      e->kind = s->event_kind[j];
      e->direction = s->event_direction[j];
      e->code = s->event_code[j];
      e->margin = s->event_margin[j];
      if (e->kind == SR_EV_END) has_end = 1;
      int okk = (e->kind == SR_EV_END || e->kind == SR_EV_FAIL ||
                 (e->kind == SR_EV_PATH && i + 1 < ne && s->event_kind[j + 1] == 0 &&
                  e->margin >= 0 && e->margin < s->ncon)) &&
                e->direction >= -1 && e->direction <= 1 &&
                (e->kind == SR_EV_END || (e->code >= 1 && e->code < SR_NFAIL));
      if (!okk) {
        sr_user_def_free(d);
        return sr_set_error(SR_EINVAL, "user model: event slot %d of phase %d is malformed", i, k);
      }
      if (e->kind == SR_EV_PATH) ++i; /* its rate slot */
    }
    if (!has_end) {
      sr_user_def_free(d);
      return bad("every phase needs an END event");
    }
    d->map_fail[k] = s->map_fail_code[k];
    if (k < s->nphases - 1 && (d->map_fail[k] < 1 || d->map_fail[k] >= SR_NFAIL)) {
      sr_user_def_free(d);
      return bad("map_fail_code must be a failure code in [1, 9]");
    }
  }
  d->state_range[0] = s->state_range[0];
  d->state_range[1] = s->state_range[1];
  for (int i = 0; i < 2 * s->nu; ++i) d->control_range[i] = s->control_range[i];
  for (int i = 0; i < s->nu; ++i) {
    if (!isfinite(s->scan_cap[i]) || !isfinite(d->control_range[2 * i]) ||
        !isfinite(d->control_range[2 * i + 1]) ||
        !(d->control_range[2 * i] < d->control_range[2 * i + 1])) {
      sr_user_def_free(d);
      return bad("control ranges and scan caps must be finite, with lo < hi");
    }
    m->scan_cap[i] = s->scan_cap[i];
  }
  if (!(d->state_range[0] < d->state_range[1]) || !isfinite(d->state_range[0]) ||
      !isfinite(d->state_range[1])) {
    sr_user_def_free(d);
    return bad("state_range must be finite with lo < hi");
  }
  d->nparams = s->nparams;
  for (int i = 0; i < s->nparams; ++i) {
    d->pdef[i] = s->param_default[i];
    d->plo[i] = s->param_lo[i];
    d->phi[i] = s->param_hi[i];
  }
  /* the kernels: every one must be given */
  for (size_t i = 0; i < s->nkernels; ++i) {
    int is_map = i >= 2 && (i - 2) % NK_PHASE == 2;
    int last = i >= 2 && (int)((i - 2) / NK_PHASE) == s->nphases - 1;
    if (!s->kernels[i] && !(is_map && last)) {
      sr_user_def_free(d);
      return sr_set_error(SR_EINVAL, "user model: kernel %zu is missing", i);
    }
  }
  d->begin = (sr_kernel)s->kernels[0];
  d->bounds = (sr_kernel)s->kernels[1];
  for (int k = 0; k < s->nphases; ++k) {
    const uintptr_t *b = s->kernels + 2 + k * NK_PHASE;
    d->rhs[k] = (sr_kernel)b[0];
    d->roots[k] = (sr_kernel)b[1];
    d->map[k] = (sr_kernel)b[2];
    for (int f = 0; f < SR_NFAIL; ++f) d->finish[k][f] = (sr_kernel)b[3 + f];
  }
  m->params_size = sizeof(double) * 32;
  m->init_params = u_init;
  m->check_state = u_check_state;
  m->check_control = u_check_control;
  m->begin = u_begin;
  m->transition = u_transition;
  m->finish = u_finish;
  m->rhs = u_rhs;
  m->roots = u_roots;
  m->control_bounds = u_control_bounds;
  if (s->structured) {
    if (s->nphases != 2 || s->ny != 2 || s->nu != 2 || s->end_control < 0 || s->end_control > 1 ||
        !(s->config_min < 0.0) || !isfinite(s->config_min)) {
      sr_user_def_free(d);
      return bad(
          "structured needs nphases = 2, ny = 2, nu = 2, end_control 0 or 1 and a "
          "finite config_min < 0");
    }
    m->structured = 1;
    m->end_control = s->end_control;
    m->phase0_by_end_control = 1;
    m->curve_config_min = s->config_min;
    m->section_start = u_section_start;
  }
  *out = d;
  return SR_OK;
}

void sr_user_def_free(sr_user_def *d) {
  if (!d) return;
  free(d->strings);
  free(d);
}

int sr_user_model_create(sr_model **out, const sr_user_def *d, const double *params, size_t nparams,
                         const sr_limits *lim, const sr_tolerances *tol) {
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!d) return sr_set_error(SR_EINVAL, "the user definition must not be NULL");
  if (nparams > (size_t)d->nparams)
    return sr_set_error(SR_EINVAL, "model '%s' takes at most %d parameters, got %zu", d->def.name,
                        d->nparams, nparams);
  if (nparams > 0 && !params)
    return sr_set_error(SR_EINVAL, "params must not be NULL when nparams = %zu", nparams);
  double v[32];
  char msg[SR_MSG];
  for (int i = 0; i < d->nparams; ++i) {
    v[i] = (size_t)i < nparams ? params[i] : d->pdef[i];
    if (sr_check_finite_range(d->param_names[i], v[i], d->plo[i], d->phi[i], 0, 0, msg))
      return sr_set_error(SR_EINVAL, "%s", msg);
  }
  int st = sr_model_create_def(out, &d->def, NULL, 0, lim, tol);
  if (st) return st;
  memcpy((*out)->params, v, sizeof(double) * (size_t)d->nparams);
  if (d->def.structured) { /* the claim, checked for this instance's parameters and limits */
    st = claim_phase1(d, *out, msg);
    if (!st) st = claim_phase0(d, *out, msg);
    if (st) {
      sr_model_free(*out);
      *out = NULL;
      return st == SR_EINVAL ? sr_set_error(SR_EINVAL, "%s", msg) : st;
    }
  }
  return SR_OK;
}
