/* The structured path's step evaluation (sr_struct.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_struct.h"
#include "sr_work.h"

/* ---------------------------------------------------------------- backward curves */
void sr_curves_free(sr_curves *cs) {
  for (int k = 0; k < cs->n; ++k) sr_rec_free(&cs->rec[k]);
  free(cs->q);
  free(cs->rec);
  memset(cs, 0, sizeof *cs);
}

const sr_rec *sr_curves_find(const sr_curves *cs, double q) {
  for (int k = 0; k < cs->n; ++k)
    if (cs->q[k] == q) return &cs->rec[k];
  return NULL;
}

int sr_curves_add(sr_curves *cs, const sr_model *m, sr_work *w, double q) {
  if (sr_curves_find(cs, q)) return 0;
  if (cs->n == cs->cap) {
    int cap = cs->cap ? 2 * cs->cap : 16;
    double *qq = realloc(cs->q, sizeof(double) * cap);
    if (qq) cs->q = qq;
    sr_rec *r = realloc(cs->rec, sizeof(sr_rec) * cap);
    if (r) cs->rec = r;
    if (!qq || !r) return sr_set_error(SR_ENOMEM, "out of memory for backward curves");
    cs->cap = cap;
  }
  const sr_model_def *d = m->def;
  double q0 = q, u[SR_MAX_U] = {0}, y[SR_MAX_Y];
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = &q0, .u = u};
  if (d->section_start(&c, q, y))
    return sr_set_error(SR_EINTERNAL, "model '%s': section_start failed", d->name);
  int st = sr_record_backward(w, &c, 1, y, d->curve_config_min, 1e3, &cs->rec[cs->n]);
  if (st) {
    sr_rec_free(&cs->rec[cs->n]); /* what was recorded before it failed */
    return st;
  }
  cs->q[cs->n++] = q;
  return 0;
}

/* Start of step k of a record (its other end is te[k]). */
static double step_start(const sr_rec *r, int k) {
  return k ? r->te[k - 1] : r->t0;
}

/* Component i of y (and its derivative into *dv, if not NULL) at time t of step k of r: one
 * component of sr_rec_eval, in the same operations. */
static inline double rec_comp(const sr_rec *r, int k, double t, int i, double *dv) {
  const double *d = r->d + (size_t)k * SR_REC_ORD * r->ny + i;
  double s = t - r->tc[k], v = 0.0, w = 0.0;
  int ny = r->ny;
  if (dv) {
    for (int j = r->ord[k]; j > 0; --j) {
      w = w * s + j * d[j * ny];
      v = v * s + d[j * ny];
    }
    *dv = w;
  } else {
    for (int j = r->ord[k]; j > 0; --j) v = v * s + d[j * ny];
  }
  return v * s + d[0];
}

double sr_curve_rate(const sr_rec *r, double x) {
  if (!(x < 0.0) || r->n == 0) return NAN;
  /* y[0] falls along the record (backward in time); first step whose end is at or below x */
  int lo = 0, hi = r->n - 1;
  if (r->ye[(size_t)hi * r->ny] > x) return NAN;
  /* Between the curve's start and 0: only the curve of q = 0 starts below 0, on the stable
   * manifold next to the equilibrium (sr_model_def.section_start), along which the rate is
   * linear in x to second order (exact for the LIP). */
  const double *y = r->y0;
  if (x > y[0]) return y[0] < 0.0 ? y[1] * (x / y[0]) : NAN;
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (r->ye[(size_t)mid * r->ny] <= x)
      hi = mid;
    else
      lo = mid + 1;
  }
  int k = lo;
  double ta = step_start(r, k), tb = r->te[k]; /* y0(ta) > x >= y0(tb) */
  double ya = rec_comp(r, k, ta, 0, NULL), yb = rec_comp(r, k, tb, 0, NULL);
  double t = ya != yb ? ta + (tb - ta) * (ya - x) / (ya - yb) : tb;
  for (int it = 0; it < 30; ++it) { /* Newton on the polynomial, kept inside [tb, ta] */
    double yd0, f = rec_comp(r, k, t, 0, &yd0) - x;
    if (f > 0.0)
      ta = t;
    else
      tb = t;
    if (f == 0.0) break;
    double tn = yd0 != 0.0 ? t - f / yd0 : 0.5 * (ta + tb);
    if (!(tn <= fmax(ta, tb) && tn >= fmin(ta, tb))) tn = 0.5 * (ta + tb);
    if (fabs(tn - t) <= 1e-16 * (1.0 + fabs(t))) {
      t = tn;
      break;
    }
    t = tn;
  }
  return rec_comp(r, k, t, 1, NULL);
}

/* ---------------------------------------------------------------- phase 0 record */
int sr_se_record(const sr_model *m, sr_work *w, double s, const double *u_far, sr_rec *rec) {
  const sr_model_def *d = m->def;
  double y0[SR_MAX_Y], out[SR_MAX_OUT], mg[SR_MAX_CON];
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = &s, .u = u_far};
  if (d->begin(&c, y0, out, mg))
    return sr_set_error(SR_EINTERNAL, "model '%s': begin failed", d->name);
  int st = sr_record_phase(w, &c, 0, y0, rec);
  if (!st) { /* a record that failed part way answers no full step map */
    rec->m = m;
    rec->q0 = s;
  }
  return st;
}

static double end_root(const sr_model_def *d, const sr_step_ctx *c, const sr_rec *r, int k,
                       double t, double *y) {
  double g[SR_MAX_ROOTS];
  sr_rec_eval(r, k, t, y, NULL);
  if (d->end_root) return d->end_root(c, t, y);
  if (d->roots(c, 0, t, y, g)) return NAN;
  return g[0];
}

/* end_root at the end of step k, from the state stored there */
static double end_root_at_end(const sr_model_def *d, const sr_step_ctx *c, const sr_rec *r, int k,
                              double *y) {
  double g[SR_MAX_ROOTS];
  memcpy(y, r->ye + (size_t)k * r->ny, sizeof(double) * r->ny);
  if (d->end_root) return d->end_root(c, r->te[k], y);
  if (d->roots(c, 0, r->te[k], y, g)) return NAN;
  return g[0];
}

/* Rates R_k at configuration x on the grid of curves, computed when first asked for. */
static double grid_rate(const sr_curves *G, double *cache, int k, double x) {
  if (cache[0] != x) {
    cache[0] = x;
    for (int q = 0; q < G->n; ++q) cache[1 + q] = -1.0;
  }
  if (cache[1 + k] == -1.0) cache[1 + k] = sr_curve_rate(&G->rec[k], x);
  return cache[1 + k];
}

/* q1 from the curves around (x, rate): q1^2 is interpolated linearly in rate^2 between them
 * (exact for the IP family and the LIP, where both are linear in the energy); below the curve of
 * q1 = 0 minus the rate missing. Only brackets the scan: results never use it. */
static double grid_q1(const sr_curves *G, double *cache, double x, double rate) {
  double r0 = grid_rate(G, cache, 0, x);
  if (isnan(r0)) return NAN;
  if (rate < r0) return -(r0 - rate);
  int lo = 0, hi = G->n - 1;
  double rh = grid_rate(G, cache, hi, x);
  if (!isnan(rh) && rate >= rh)
    lo = hi - 1;
  else {
    while (hi - lo > 1) { /* R_lo <= rate < R_hi (NAN: beyond the curve, above every rate) */
      int mid = (lo + hi) / 2;
      double rm = grid_rate(G, cache, mid, x);
      if (!isnan(rm) && rm <= rate)
        lo = mid;
      else
        hi = mid;
    }
  }
  double ra = grid_rate(G, cache, lo, x), rb = grid_rate(G, cache, hi, x);
  if (isnan(rb) || rb == ra) return G->q[lo];
  double qa = G->q[lo], qb = G->q[hi];
  double wgt = (rate * rate - ra * ra) / (rb * rb - ra * ra);
  double q2 = qa * qa + wgt * (qb * qb - qa * qa);
  return q2 > 0.0 ? sqrt(q2) : 0.0;
}

static void fold(const sr_phase_def *ph, const double *g, double *mg) {
  for (int i = 0; i < ph->nevents; ++i) {
    const sr_event_def *e = &ph->events[i];
    if (e->kind != SR_EV_PATH) continue;
    if (isnan(mg[e->margin]) || g[i] < mg[e->margin]) mg[e->margin] = g[i];
    ++i;
  }
}

/* The end of phase 0 on record r for the controls of c: step k, time t and state y there.
 * 0, or 1 if the record cannot answer. */
static int phase0_end(const sr_model_def *d, const sr_step_ctx *c, const sr_rec *r, int *kout,
                      double *tout, double *y) {
  /* the end event: first step whose end has the END root >= 0 (it rises once) */
  if (!(end_root(d, c, r, 0, r->t0, y) < 0.0)) return 1;
  int lo = 0, hi = r->n - 1;
  if (!(end_root_at_end(d, c, r, hi, y) >= 0.0)) return 1;
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (end_root_at_end(d, c, r, mid, y) >= 0.0)
      hi = mid;
    else
      lo = mid + 1;
  }
  int k = lo;
  double ta = step_start(r, k), tb = r->te[k];
  double fa = end_root(d, c, r, k, ta, y), fb = end_root_at_end(d, c, r, k, y);
  if (isnan(fa) || isnan(fb)) return 1;
  double t = tb;
  if (fa >= 0.0)
    t = ta;
  else if (fb > 0.0) {
    /* Illinois: regula falsi on the polynomial, to the last bits of t */
    int side = 0;
    for (int it = 0; it < 60; ++it) {
      t = (ta * fb - tb * fa) / (fb - fa);
      if (!(t > ta && t < tb)) t = 0.5 * (ta + tb);
      double f = end_root(d, c, r, k, t, y);
      if (isnan(f)) return 1;
      if (f == 0.0 || (tb - ta) <= 4e-16 * fabs(t)) break;
      if (f < 0.0) {
        ta = t;
        fa = f;
        if (side == -1) fb *= 0.5;
        side = -1;
      } else {
        tb = t;
        fb = f;
        if (side == 1) fa *= 0.5;
        side = 1;
      }
    }
  }
  sr_rec_eval(r, k, t, y, NULL);
  *kout = k;
  *tout = t;
  return 0;
}

/* The path margins of phase ph from src into dst (a path event is followed by its partner,
 * skipped). */
static void copy_path_margins(const sr_phase_def *ph, double *dst, const double *src) {
  for (int i = 0; i < ph->nevents; ++i)
    if (ph->events[i].kind == SR_EV_PATH) {
      dst[ph->events[i].margin] = src[ph->events[i].margin];
      ++i;
    }
}

/* Phase 0's end on record r for the controls of c (begin() done): time *t, state y, and
 * phase 0's path minima up to it in mg (from the last checkpoint at or before t, then the
 * value at t). 0, or 1 if the record cannot answer. */
static int se_phase0(const sr_model_def *d, const sr_step_ctx *c, const sr_rec *r, double s,
                     sr_se_memo *memo, double *t, double *y, double *mg) {
  int k = 0;
  double ue = c->u[d->end_control], g[SR_MAX_ROOTS];
  const sr_phase_def *ph0 = &d->phases[0];
  if (memo && memo->r == r && memo->stamp == r->stamp && memo->s == s && memo->ue == ue) {
    if (!memo->ok) return 1;
    k = memo->k;
    *t = memo->t;
    memcpy(y, memo->y, sizeof(double) * d->ny);
    if (memo->pm_ok) {
      copy_path_margins(ph0, mg, memo->pm);
      return 0;
    }
  } else {
    int no = phase0_end(d, c, r, &k, t, y);
    if (memo) {
      *memo = (sr_se_memo){.r = r, .stamp = r->stamp, .s = s, .ue = ue, .ok = !no, .k = k, .t = *t};
      memcpy(memo->y, y, sizeof(double) * d->ny);
    }
    if (no) return 1;
  }
  int j = 0;
  for (int q = 0; q < r->ncp; ++q)
    if (r->cpt[q] <= *t) j = q;
  copy_path_margins(ph0, mg, r->cpm + (size_t)j * SR_MAX_CON);
  if (d->roots(c, 0, *t, y, g)) return 1;
  fold(ph0, g, mg);
  if (memo) { /* the entry of (r, s, ue) at hand */
    copy_path_margins(ph0, memo->pm, mg);
    memo->pm_ok = 1;
  }
  return 0;
}

int sr_se_step(const sr_model *m, const sr_rec *r, double s, const double *u, const sr_curves *G,
               double *cache, sr_se_memo *memo, int want_q1, sr_se_out *o) {
  const sr_model_def *d = m->def;
  double y0[SR_MAX_Y], y[SR_MAX_Y], yn[SR_MAX_Y], out[SR_MAX_OUT], g[SR_MAX_ROOTS];
  double *mg = o->mg;
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = &s, .u = u};
  for (int i = 0; i < d->ncon; ++i) mg[i] = NAN;
  for (int i = 0; i < d->nout; ++i) out[i] = 0.0;
  if (r->n == 0 || d->begin(&c, y0, out, mg)) return 1;
  double t = 0.0;
  if (se_phase0(d, &c, r, s, memo, &t, y, mg)) return 1;
  int tr = d->transition(&c, 0, t, y, yn, out, mg);
  if (tr < 0) return sr_set_error(SR_EINTERNAL, "model '%s': transition failed", d->name);
  o->landed = 0;
  if (tr > 0) {
    double q1;
    if (d->finish(&c, 1, tr, 0.0, yn, &q1, out, mg))
      return sr_set_error(SR_EINTERNAL, "model '%s': finish failed", d->name);
    o->q1 = q1;
  } else {
    if (d->roots(&c, 1, 0.0, yn, g)) return 1;
    fold(&d->phases[1], g, mg); /* phase 1's path margins are smallest at its start */
    if (d->path_margins) d->path_margins(&c, mg);
    o->config = yn[0];
    o->rate = yn[1];
    double r0 = grid_rate(G, cache, 0, yn[0]);
    if (isnan(r0)) return 1;
    for (int i = 0; i < d->ncon; ++i)
      if (d->margin_landing && d->margin_landing[i]) mg[i] = yn[1] - r0;
    o->q1 = want_q1 ? grid_q1(G, cache, yn[0], yn[1]) : NAN; /* not NAN: r0 is a number */
    o->landed = 1;
  }
  int code = SR_FAIL_NONE;
  for (int i = 0; i < d->ncon; ++i)
    if (!isnan(mg[i]) && mg[i] < 0.0) {
      code = d->margin_codes[i];
      break;
    }
  if (code == SR_FAIL_NONE && tr > 0) code = tr;
  for (int i = 0; i < d->ncon; ++i)
    if (isnan(mg[i]))
      mg[i] = SR_UNREACHED;
    else if (mg[i] > SR_UNLIMITED)
      mg[i] = SR_UNLIMITED;
    else if (mg[i] < SR_UNREACHED)
      mg[i] = SR_UNREACHED;
  o->failure = code;
  return 0;
}

/* ---------------------------------------------------------------- full step maps */
typedef struct {
  const sr_rec *r;
  sr_se_memo *memo;
} full_arg;

static int full_phase0(void *arg, sr_step_ctx *c, double *t, double *y, double *mg) {
  const full_arg *a = arg;
  return se_phase0(c->m->def, c, a->r, c->q0[0], a->memo, t, y, mg);
}

int sr_se_full(const sr_model *m, sr_work *w, const sr_rec *r, double s, const double *u,
               sr_se_memo *memo, double *q1, double *mg, int32_t *failure) {
  const sr_model_def *d = m->def;
  if (!d->phase0_proven || !sr_model_structured(m) || r->m != m || r->n == 0 ||
      memcmp(&r->q0, &s, sizeof s) || d->nq != 1)
    return sr_step(m, w, &s, u, q1, NULL, mg, failure);
  full_arg a = {.r = r, .memo = memo};
  return sr_step_p0(m, w, &s, u, full_phase0, &a, q1, NULL, mg, failure);
}
