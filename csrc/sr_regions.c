/* The region engine: n-step controllable regions, extended regions, minimum steps and the
 * viability kernel of any model with a 1-D section state and 2 controls. It sees a model only
 * through sr_step / sr_control_bounds and the model's dimensions and scan caps.
 *
 * Per grid state: a scan of the control box (cached: it does not depend on the target), then
 * for each target the pieces of the projections onto each control, bracketed by scan columns
 * (rows); each piece's endpoints are refined by NLopt (SLSQP with forward-difference
 * gradients, COBYLA as fallback) inside their bracket, and confirmed by the step map. The
 * boundaries of pre(T) between grid states are refined the same way with the state as a third
 * variable. */
#include <math.h>
#include <nlopt.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_model.h"
#include "sr_struct.h"

/* ---------------------------------------------------------------- interval sets */
typedef struct { double lo, hi; } iv_t;
typedef struct { iv_t *v; int n, cap; } ivset;

static void ivs_free(ivset *s) { free(s->v); s->v = NULL; s->n = s->cap = 0; }

/* Append [lo, hi], kept sorted by the caller; merges with the last interval if they meet. */
static int ivs_push(ivset *s, double lo, double hi) {
  if (s->n > 0 && lo <= s->v[s->n - 1].hi) {
    if (hi > s->v[s->n - 1].hi) s->v[s->n - 1].hi = hi;
    if (lo < s->v[s->n - 1].lo) s->v[s->n - 1].lo = lo;
    return 0;
  }
  if (s->n == s->cap) {
    int cap = s->cap ? 2 * s->cap : 4;
    iv_t *v = realloc(s->v, sizeof(iv_t) * cap);
    if (!v) return -1;
    s->v = v;
    s->cap = cap;
  }
  s->v[s->n].lo = lo;
  s->v[s->n].hi = hi;
  s->n++;
  return 0;
}

static int ivs_copy(const ivset *a, ivset *out) {
  out->n = 0;
  for (int i = 0; i < a->n; ++i)
    if (ivs_push(out, a->v[i].lo, a->v[i].hi)) return -1;
  return 0;
}

static int ivs_union(const ivset *a, const ivset *b, ivset *out) {
  int i = 0, j = 0;
  out->n = 0;
  while (i < a->n || j < b->n) {
    const iv_t *x = (j >= b->n || (i < a->n && a->v[i].lo <= b->v[j].lo)) ? &a->v[i++] : &b->v[j++];
    if (ivs_push(out, x->lo, x->hi)) return -1;
  }
  return 0;
}

static int ivs_intersect(const ivset *a, const ivset *b, ivset *out) {
  out->n = 0;
  for (int i = 0, j = 0; i < a->n && j < b->n;) {
    double lo = fmax(a->v[i].lo, b->v[j].lo), hi = fmin(a->v[i].hi, b->v[j].hi);
    if (lo <= hi && ivs_push(out, lo, hi)) return -1;
    if (a->v[i].hi < b->v[j].hi) ++i; else ++j;
  }
  return 0;
}

/* Index of an interval of s that meets [lo, hi], or -1. */
static int ivs_meets(const ivset *s, double lo, double hi) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo <= hi && lo <= s->v[i].hi) return i;
  return -1;
}

static int ivs_contains(const ivset *s, double q) { return ivs_meets(s, q, q) >= 0; }

/* Index in Tn of the interval containing interval j of Tp (Tp within Tn), or -1. */
static int remap_target(int j, const ivset *Tp, const ivset *Tn) {
  return j >= 0 && j < Tp->n ? ivs_meets(Tn, Tp->v[j].lo, Tp->v[j].hi) : -1;
}

/* The closure of Tn minus Tp (Tp within Tn, both sorted): the part of the target that is new
 * at this step. Controls landing in Tn are those landing in Tp or in this part. */
static int ivs_new_part(const ivset *Tn, const ivset *Tp, ivset *D) {
  D->n = 0;
  for (int k = 0; k < Tn->n; ++k) {
    double lo = Tn->v[k].lo, hi = Tn->v[k].hi, cur = lo;
    int inside = 0;
    for (int q = 0; q < Tp->n; ++q) {
      double a = Tp->v[q].lo, b = Tp->v[q].hi;
      if (b < lo || a > hi) continue;
      if (a > cur && ivs_push(D, cur, a)) return -1;
      inside = 1;
      cur = fmax(cur, b);
    }
    if (!inside) { if (ivs_push(D, lo, hi)) return -1; }
    else if (hi > cur && ivs_push(D, cur, hi)) return -1;
  }
  return 0;
}

/* 1 if one interval of s holds [lo, hi] but for at most tol at either end. */
static int ivs_covers(const ivset *s, double lo, double hi, double tol) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo <= lo + tol && hi - tol <= s->v[i].hi) return 1;
  return 0;
}

/* 1 if s meets the open interval (lo + tol, hi - tol). */
static int ivs_meets_open(const ivset *s, double lo, double hi, double tol) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo < hi - tol && lo + tol < s->v[i].hi) return 1;
  return 0;
}

static int ivs_close(const ivset *a, const ivset *b, double tol) {
  if (a->n != b->n) return 0;
  for (int i = 0; i < a->n; ++i)
    if (fabs(a->v[i].lo - b->v[i].lo) > tol || fabs(a->v[i].hi - b->v[i].hi) > tol) return 0;
  return 1;
}

/* ---------------------------------------------------------------- options, results */
void sr_region_opts_default(sr_region_opts *o) {
  if (!o) return;
  o->grid = 200;
  o->state_lo = 0.0;
  o->state_hi = 1.0;
  o->max_steps = 20;
  o->tol = 1e-9;
  o->threads = 1;
  o->scan[0] = o->scan[1] = 32;
  o->kernel = 1;
  o->kernel_max_steps = 50;
  o->path = 0;
}

#define MAX_SCAN_CELLS 50000000.0 /* grid * scan[0] * scan[1] */

/* a confirmed feasible control, landing in target interval j (at q1, when kq is set) */
typedef struct { double u[2]; int j; int ok; int kq; double q1; } witness_t;

struct sr_regions {
  size_t N;
  int M[2];
  double *s;
  int nsteps;
  ivset *C;      /* [nsteps + 1] */
  ivset *ext;    /* [(n - 1) * 2 * N + c * N + i], n = 1..nsteps */
  int conv[3];
  int32_t *min_steps;
  ivset kernel;
  int kernel_iters;
  long evals, endpoints, unconfirmed;
};

void sr_regions_free(sr_regions *r) {
  if (!r) return;
  if (r->C)
    for (int n = 0; n <= r->nsteps; ++n) ivs_free(&r->C[n]);
  if (r->ext)
    for (size_t k = 0; k < (size_t)r->nsteps * 2 * r->N; ++k) ivs_free(&r->ext[k]);
  free(r->C);
  free(r->ext);
  free(r->s);
  free(r->min_steps);
  ivs_free(&r->kernel);
  free(r);
}

/* ---------------------------------------------------------------- the engine */
typedef struct point_out point_out_t;
typedef struct {
  const sr_model *m;
  const sr_region_opts *o;
  sr_progress *prog;
  size_t N;
  int M0, M1;
  double *s;
  /* per grid state: box and scan */
  double *box;           /* [i*4 + 0..3]: lo0, hi0, lo1, hi1 (shrunk inside the bounds) */
  unsigned char *viable; /* [i*M0*M1 + c*M1 + r] */
  double *q1;
  double tol, ctol;
  sr_model scan_m;      /* the model with looser tolerances, for the bracketing scan only */
  int fixed_c;          /* -1, or the control held at fixed[i] (line solves) */
  const double *fixed;
  /* the neighbour repair (stage 2): states to retry, their new results, what changed */
  const unsigned char *todo;
  point_out_t *rep;
  unsigned char *chg;
  const ivset *prev; /* the previous step's extended regions ([c * N + i]), or NULL */
  const ivset *dnew; /* while C grows: the new part of the target; a state whose scan meets
                       * nothing of it keeps the previous step's result */
  /* while C grows: the previous step's extended regions ([c * N + i]), which the projection's
   * result is joined with: an end inside them is not confirmed */
  const ivset *cover;
  /* the structured path (sr_struct.h), when the model declares it: phase 0 recorded per grid
   * state, backward curves on a grid of section states (scan brackets) and at the ends of
   * the current target (landing constraints) */
  int se_on;
  sr_rec *rec;   /* [N] */
  sr_curves cg, ct;
  long se_evals;
} engine_t;

#define SE_GRID 65 /* backward curves on [0, state_hi] for the scan's brackets */

/* The structured path's shared data: records for N states and the grid of curves. */
static int se_init(engine_t *E) {
  const sr_model_def *d = E->m->def;
  if (!d->structured || E->o->path == 1 || d->nphases != 2 || d->ny != 2) return 0;
  E->rec = calloc(E->N + 1, sizeof(sr_rec)); /* + the probe slot */
  if (!E->rec) return sr_set_error(SR_ENOMEM, "out of memory");
  sr_work *w;
  int st = sr_work_create(E->m, &w);
  if (st) return st;
  double qhi = fmax(E->o->state_hi, 1e-3);
  for (int k = 0; k < SE_GRID && !st; ++k) st = sr_curves_add(&E->cg, E->m, w, qhi * k / (SE_GRID - 1.0));
  sr_work_free(w);
  if (!st) E->se_on = 1;
  return st;
}

/* Curves at the ends of target T (landing constraints of the searches). */
static int se_target(engine_t *E, const ivset *T) {
  if (!E->se_on) return 0;
  sr_work *w;
  int st = sr_work_create(E->m, &w);
  for (int k = 0; k < T->n && !st; ++k) {
    st = sr_curves_add(&E->ct, E->m, w, T->v[k].lo);
    if (!st) st = sr_curves_add(&E->ct, E->m, w, T->v[k].hi);
  }
  sr_work_free(w);
  return st;
}

static void se_free(engine_t *E) {
  for (size_t i = 0; E->rec && i <= E->N; ++i) sr_rec_free(&E->rec[i]);
  free(E->rec);
  E->rec = NULL;
  sr_curves_free(&E->cg);
  sr_curves_free(&E->ct);
}

/* The target curves' rates at one configuration (valid while the curves are the same). */
typedef struct { int ok, ncurves; double a, b, x, Ra, Rb; } rates_memo_t;

typedef struct {
  engine_t *E;
  sr_work *w;
  sr_work *wb; /* scan stage only: a work for the model itself, for the control bounds */
  sr_work *ws; /* probes only: a work for the scan model (made when first needed) */
  int scan; /* uses the scan model */
  const sr_rec *cur; /* the structured path's record of the grid state at hand, or NULL */
  double *cache;     /* rates at the last configuration on the grid of curves */
  sr_se_memo memo;   /* the end of phase 0 at the last value of the end control */
  rates_memo_t rates; /* the target curves' rates at the last configuration */
  long evals, endpoints, unconfirmed, se_evals;
  int status;
  char msg[SR_MSG];
} worker_t;

static int fail_w(worker_t *wk, int st) {
  if (!wk->status) {
    wk->status = st;
    snprintf(wk->msg, sizeof wk->msg, "%s", sr_errmsg());
  }
  return st;
}

static int eval_full(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                     int32_t *fail) {
  double u[2] = {x, p};
  wk->evals++;
  int st = sr_step(wk->scan ? &wk->E->scan_m : wk->E->m, wk->w, &s, u, q1, NULL, mg, fail);
  return st ? fail_w(wk, st) : 0;
}

/* A structured evaluation at the grid state at hand: 0 with *o, 1 if it cannot answer. */
static int eval_se(worker_t *wk, double s, double x, double p, int want_q1, sr_se_out *o) {
  if (!wk->cur) return 1;
  double u[2] = {x, p};
  int st = sr_se_step(wk->E->m, wk->cur, s, u, &wk->E->cg, wk->cache, &wk->memo, want_q1, o);
  if (st < 0) return fail_w(wk, st);
  if (st == 0) wk->se_evals++;
  return st;
}

/* A step for the scan and the searches: structured when it can be, else integrated. */
static int eval_step(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                     int32_t *fail) {
  sr_se_out o;
  int st = eval_se(wk, s, x, p, 1, &o);
  if (st < 0) return st;
  if (st == 1) return eval_full(wk, s, x, p, q1, mg, fail);
  *q1 = o.q1;
  memcpy(mg, o.mg, sizeof(double) * wk->E->m->def->ncon);
  *fail = o.failure;
  return 0;
}

/* A sample counts for the scan when it is viable, or fails only margins that restate
 * q1 >= 0 (margin_landing; the landing set is within q1 >= 0 then, see sr_model.h). */
static int scan_viable(const sr_model_def *d, int32_t f, const double *mg) {
  if (f == SR_FAIL_NONE) return 1;
  if (!d->margin_landing) return 0;
  for (int k = 0; k < d->ncon; ++k)
    if (!d->margin_landing[k] && !(mg[k] >= 0.0)) return 0;
  return 1;
}

static double col_value(const double *box, int c, int M, int which) {
  double lo = box[2 * which], hi = box[2 * which + 1];
  return M > 1 ? lo + (hi - lo) * (double)c / (double)(M - 1) : lo;
}

/* -------- NLopt problems -------- */
typedef struct {
  worker_t *wk;
  int nvar;      /* 2: (x, p) at fixed s; 3: (s, x, p) */
  double s;
  double a, b;   /* target interval */
  int ncon;
  double last[3];
  int have, have_grad;
  double c[SR_MAX_CON + 2];
  double g[(SR_MAX_CON + 2) * 3];
  double lb[3], ub[3];
  int err;
  int slsqp_only; /* no COBYLA fallback and fewer SLSQP evaluations (the repair's retries) */
  const ivset *cover; /* (or NULL) confirmed values of variable cover_v: a candidate whose */
  int cover_v;        /* value lies inside needs no step map (the union takes cover's end) */
  int j;              /* index of [a, b] in the caller's target */
  struct cand *pool;  /* (or NULL) solve_endpoint leaves its candidates here, unconfirmed */
  int *npool;
} prob_t;

/* The rates of the backward curves from a and b at configuration x (NAN where there is no
 * curve or it does not reach x); the last answer is kept: a search's finite differences
 * along the other control meet the same configuration again. */
static void target_rates(worker_t *wk, double a, double b, double x, double *Ra, double *Rb) {
  rates_memo_t *c = &wk->rates;
  if (!(c->ok && c->ncurves == wk->E->ct.n && c->a == a && c->b == b && c->x == x)) {
    const sr_rec *ra = sr_curves_find(&wk->E->ct, a), *rb = sr_curves_find(&wk->E->ct, b);
    c->Ra = ra ? sr_curve_rate(ra, x) : NAN;
    c->Rb = rb ? sr_curve_rate(rb, x) : NAN;
    c->a = a;
    c->b = b;
    c->x = x;
    c->ncurves = wk->E->ct.n;
    c->ok = 1;
  }
  *Ra = c->Ra;
  *Rb = c->Rb;
}

static double sq(double q) { return q * fabs(q); }
static double clampm(double v) { return v > 1e3 ? 1e3 : (v < -1e3 ? -1e3 : v); }

/* Constraint vector at vars in NLopt's c <= 0 form: -margins, then the landing pair. With
 * full = 0 the structured path answers when it can: the landing pair then compares the
 * post-impact rate with the backward curves from a and b (2 rate (R - rate): to first order
 * the same values as q|q| below). */
static int prob_values_at(prob_t *P, const double *v, double *c, int full) {
  double s = P->nvar == 3 ? v[0] : P->s;
  const double *u = P->nvar == 3 ? v + 1 : v;
  double q1, mg[SR_MAX_CON];
  const unsigned char *box = P->wk->E->m->def->margin_box;
  const unsigned char *land = P->wk->E->m->def->margin_landing;
  if (!full && P->nvar == 2) {
    sr_se_out o = {.landed = 0};
    int st = eval_se(P->wk, s, u[0], u[1], 0, &o);
    if (st < 0) { P->err = 1; return -1; }
    double Ra = NAN, Rb = NAN;
    if (st == 0 && o.landed) target_rates(P->wk, P->a, P->b, o.config, &Ra, &Rb);
    if (st == 0 && (!o.landed || (!isnan(Ra) && !isnan(Rb)))) {
      for (int k = 0; k < P->ncon; ++k)
        c[k] = ((box && box[k]) || (land && land[k])) ? -1.0 : -clampm(o.mg[k]);
      if (o.landed) {
        c[P->ncon] = 2.0 * o.rate * (Ra - o.rate);
        c[P->ncon + 1] = 2.0 * o.rate * (o.rate - Rb);
      } else {
        c[P->ncon] = sq(P->a) - sq(o.q1);
        c[P->ncon + 1] = sq(o.q1) - sq(P->b);
      }
      return 0;
    }
  }
  int32_t f;
  if (eval_full(P->wk, s, u[0], u[1], &q1, mg, &f)) { P->err = 1; return -1; }
  for (int k = 0; k < P->ncon; ++k)
    c[k] = ((box && box[k]) || (land && land[k])) ? -1.0 : -clampm(mg[k]);
  /* landing in [a, b] through the monotone q|q|: the same set, smoother near q = 0 */
  c[P->ncon] = sq(P->a) - sq(q1);
  c[P->ncon + 1] = sq(q1) - sq(P->b);
  return 0;
}

static int prob_values(prob_t *P, const double *v, double *c) { return prob_values_at(P, v, c, 0); }

static int prob_eval(prob_t *P, const double *v, int grad) {
  int same = P->have;
  for (int j = 0; j < P->nvar && same; ++j) same = P->last[j] == v[j];
  if (!same) {
    if (prob_values(P, v, P->c)) return -1;
    memcpy(P->last, v, sizeof(double) * P->nvar);
    P->have = 1;
    P->have_grad = 0;
  }
  if (grad && !P->have_grad) {
    int m = P->ncon + 2;
    double vv[3], cc[SR_MAX_CON + 2];
    for (int j = 0; j < P->nvar; ++j) {
      memcpy(vv, v, sizeof(double) * P->nvar);
      double h = 1e-6 * fmax(1.0, fabs(v[j]));
      if (vv[j] + h > P->ub[j]) h = -h;
      if (vv[j] + h < P->lb[j] || P->lb[j] == P->ub[j]) { /* a fixed variable */
        for (int k = 0; k < m; ++k) P->g[k * 3 + j] = 0.0;
        continue;
      }
      vv[j] += h;
      if (prob_values(P, vv, cc)) return -1;
      for (int k = 0; k < m; ++k) P->g[k * 3 + j] = (cc[k] - P->c[k]) / h;
    }
    P->have_grad = 1;
  }
  return 0;
}

static void nl_ineq(unsigned m, double *res, unsigned n, const double *x, double *grad, void *d) {
  prob_t *P = d;
  if (prob_eval(P, x, grad != NULL)) {
    for (unsigned k = 0; k < m; ++k) res[k] = 1e3;
    return;
  }
  int pair = P->a < P->b;
  unsigned mm = P->ncon + (pair ? 2 : 0);
  (void)mm;
  for (unsigned k = 0; k < m; ++k) {
    res[k] = P->c[k];
    if (grad)
      for (unsigned j = 0; j < n; ++j) grad[k * n + j] = P->g[k * 3 + j];
  }
}

static void nl_eq(unsigned m, double *res, unsigned n, const double *x, double *grad, void *d) {
  prob_t *P = d;
  (void)m;
  if (prob_eval(P, x, grad != NULL)) { res[0] = 1e3; return; }
  res[0] = -P->c[P->ncon]; /* q1 - a */
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = -P->g[P->ncon * 3 + j];
}

typedef struct { int j; double sign; } obj_t;
static double nl_obj(unsigned n, const double *x, double *grad, void *d) {
  obj_t *o = d;
  if (grad) {
    for (unsigned j = 0; j < n; ++j) grad[j] = 0.0;
    grad[o->j] = o->sign;
  }
  return o->sign * x[o->j];
}

/* Whether v is feasible to ctol (every constraint within it); the constraint values go to
 * cout when it is given (for bound_or_active, without a second evaluation). With full = 0 the
 * structured path may answer (*se = 1 then, when se is given); full = 1: the step map. */
static int prob_check(prob_t *P, const double *v, double ctol, double *cout, int full, int *se) {
  double cl[SR_MAX_CON + 2], *c = cout ? cout : cl;
  long ev = P->wk->evals;
  if (prob_values_at(P, v, c, full)) return 0;
  if (se) *se = P->wk->evals == ev;
  for (int k = 0; k < P->ncon + 2; ++k)
    if (c[k] > ctol) return 0;
  return 1;
}

static int prob_confirm(prob_t *P, const double *v, double ctol, double *cout) {
  return prob_check(P, v, ctol, cout, 1, NULL);
}

/* Whether variable jobj is at a bound or some constraint is (nearly) active at v, given its
 * constraint values c: a point where neither holds cannot be the extreme of a linear
 * objective. "Nearly" is 1e-10 (NLopt holds active constraints to ctol / 10 <= 1e-11): with
 * 1e-6, SLSQP points 3e-7 short of the extreme (a constraint at -3e-7) passed as converged
 * (measured: x_st ends 3.2e-7 and 1.1e-8 short in Fig. 3 at N = 1000). */
static int bound_or_active(const prob_t *P, const double *v, const double *c, int jobj) {
  double tb = 10.0 * P->wk->E->tol;
  if (v[jobj] - P->lb[jobj] < tb || P->ub[jobj] - v[jobj] < tb) return 1;
  int pair = P->a < P->b;
  for (int k = 0; k < P->ncon + 2; ++k) {
    if (k >= P->ncon && !pair) return 1; /* a point target: the landing is an equality */
    if (c[k] > -1e-10) return 1;
  }
  return 0;
}

static int run_nlopt(prob_t *P, nlopt_algorithm alg, obj_t *obj, double *v, int maxeval) {
  nlopt_opt opt = nlopt_create(alg, P->nvar);
  if (!opt) return -1;
  nlopt_set_lower_bounds(opt, P->lb);
  nlopt_set_upper_bounds(opt, P->ub);
  nlopt_set_min_objective(opt, nl_obj, obj);
  double tolv[SR_MAX_CON + 2];
  double ct = P->wk->E->ctol * 0.1;
  for (int k = 0; k < SR_MAX_CON + 2; ++k) tolv[k] = ct;
  int pair = P->a < P->b;
  nlopt_add_inequality_mconstraint(opt, P->ncon + (pair ? 2 : 0), nl_ineq, P, tolv);
  if (!pair) nlopt_add_equality_mconstraint(opt, 1, nl_eq, P, tolv);
  /* no ftol: a linear objective can stall at a bound while the landing is still violated */
  nlopt_set_xtol_abs1(opt, P->wk->E->tol * 0.01);
  nlopt_set_maxeval(opt, maxeval);
  for (int j = 0; j < P->nvar; ++j) v[j] = fmin(fmax(v[j], P->lb[j]), P->ub[j]);
  double f;
  nlopt_result res = nlopt_optimize(opt, v, &f);
  nlopt_destroy(opt);
  return res < 0 ? -1 : 0; /* failure, roundoff-limited, ...: the caller tries another way */
}

/* Extreme (maximize != 0: largest) of variable jobj over the feasible set within P's bounds.
 * Tries the starts in order (SLSQP, then COBYLA) until NLopt returns a point the step map
 * confirms; the result is the better of that point and the start. Without any confirmed NLopt
 * point it falls back to the best confirmed start. Returns 1 if best is confirmed, 0 if not
 * (best is then starts[0] and the endpoint is counted as unconfirmed), -1 on a solver error. */
/* Candidates of solve_endpoint: points feasible to ctol, by the step map (full) or by the
 * structured path (then confirmed by the step map before one is returned). */
#define NCAND 16
#define NPOOL 128
typedef struct cand { double v[3], a, b; int full, j; } cand_t; /* a, b: its target interval */

static void cand_add(const prob_t *P, cand_t *cs, int *n, const double *v, int se) {
  for (int k = 0; k < *n; ++k)
    if (!memcmp(cs[k].v, v, sizeof(double) * P->nvar) && cs[k].a == P->a && cs[k].b == P->b) return;
  if (*n == NCAND) return;
  memset(cs[*n].v, 0, sizeof cs[*n].v);
  memcpy(cs[*n].v, v, sizeof(double) * P->nvar);
  cs[*n].a = P->a;
  cs[*n].b = P->b;
  cs[*n].j = P->j;
  cs[(*n)++].full = !se;
}

/* The most extreme candidate that the step map confirms (each structured one is integrated
 * once): 1 with best, 0 if none, -1 on an error. Candidates that fail are dropped. */
static int cand_pick(prob_t *P, cand_t *cs, int *n, int jobj, double sign, double *best) {
  double ctol = P->wk->E->ctol;
  while (*n > 0) {
    int b = 0;
    for (int k = 1; k < *n; ++k)
      if (sign * cs[k].v[jobj] < sign * cs[b].v[jobj]) b = k;
    if (P->cover && ivs_contains(P->cover, cs[b].v[P->cover_v])) {
      memcpy(best, cs[b].v, sizeof(double) * P->nvar);
      return 1;
    }
    P->a = cs[b].a;
    P->b = cs[b].b;
    P->j = cs[b].j;
    if (!cs[b].full) {
      int ok = prob_confirm(P, cs[b].v, ctol, NULL);
      if (P->err) return -1;
      if (!ok) { cs[b] = cs[--*n]; continue; }
      cs[b].full = 1;
    }
    memcpy(best, cs[b].v, sizeof(double) * P->nvar);
    return 1;
  }
  return 0;
}

/* Extreme (maximize != 0: largest) of variable jobj over the feasible set within P's bounds.
 * Tries the starts in order (SLSQP, then COBYLA) until NLopt converges to a feasible point;
 * the result is the most extreme feasible point met (starts included) that the step map
 * confirms. The searches evaluate steps on the structured path when the model has one;
 * the answer is always confirmed by a full step map. Returns 1 if best is confirmed, 0 if
 * not (best is then starts[0] and the endpoint is counted as unconfirmed), -1 on a solver
 * error. */
static int solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts,
                          int nstarts, double *best) {
  worker_t *wk = P->wk;
  double ctol = wk->E->ctol;
  obj_t obj = {jobj, maximize ? -1.0 : 1.0};
  double v[3];
  cand_t cs[NCAND];
  int ncand = 0, se = 0;
  wk->endpoints++;
  for (int k = 0; k < nstarts; ++k) {
    int start_ok = prob_check(P, starts[k], ctol, NULL, 0, &se);
    if (P->err) return -1;
    if (start_ok) cand_add(P, cs, &ncand, starts[k], se);
    int found = 0;
    for (int attempt = 0; attempt < (P->slsqp_only ? 1 : 2) && !found; ++attempt) {
      memcpy(v, starts[k], sizeof(double) * P->nvar);
      P->have = 0;
      int rc = run_nlopt(P, attempt == 0 ? NLOPT_LD_SLSQP : NLOPT_LN_COBYLA, &obj, v,
                         attempt == 0 ? (P->slsqp_only ? 50 : 200) : 600);
      if (P->err) return -1;
      /* feasibility decides, whatever NLopt's return code says */
      double cv[SR_MAX_CON + 2];
      if (!prob_check(P, v, ctol, cv, 0, &se)) {
        if (P->err) return -1;
        continue;
      }
      /* SLSQP can stop (XTOL_REACHED) short of the optimum after a failed line search: a
       * linear objective's optimum has an active constraint or bound, so a point with none
       * active is restarted from (a few times, while it improves) */
      for (int r = 0; r < 4 && attempt == 0 && rc == 0 && !bound_or_active(P, v, cv, jobj); ++r) {
        double w[3], cw[SR_MAX_CON + 2];
        int se2 = 0;
        memcpy(w, v, sizeof w);
        P->have = 0;
        int rc2 = run_nlopt(P, NLOPT_LD_SLSQP, &obj, w, P->slsqp_only ? 50 : 200);
        if (P->err) return -1;
        if (rc2 || !prob_check(P, w, ctol, cw, 0, &se2) ||
            !(obj.sign * w[jobj] < obj.sign * v[jobj] - 1e-3 * wk->E->tol)) {
          if (P->err) return -1;
          break;
        }
        memcpy(v, w, sizeof w);
        memcpy(cv, cw, sizeof cw);
        se = se2;
      }
      cand_add(P, cs, &ncand, v, se);
      /* A bound of another variable and a constraint active together are degenerate for
       * SLSQP (measured: the largest push-off along the IP's longest step length 4.7e-3
       * short): from a point on such a bound the search goes on along it, that variable
       * held. */
      for (int q = 0; q < P->nvar && attempt == 0 && rc == 0; ++q) {
        double tq = 10.0 * wk->E->tol;
        if (q == jobj || P->lb[q] == P->ub[q]) continue;
        int at = v[q] - P->lb[q] < tq ? 0 : (P->ub[q] - v[q] < tq ? 1 : -1);
        if (at < 0) continue;
        double w[3], keep[2] = {P->lb[q], P->ub[q]}, cw[SR_MAX_CON + 2];
        int se2 = 0;
        memcpy(w, v, sizeof w);
        w[q] = P->lb[q] = P->ub[q] = at ? keep[1] : keep[0];
        P->have = 0;
        int rc2 = run_nlopt(P, NLOPT_LD_SLSQP, &obj, w, P->slsqp_only ? 50 : 200);
        P->lb[q] = keep[0];
        P->ub[q] = keep[1];
        P->have = 0;
        if (P->err) return -1;
        if (!rc2 && prob_check(P, w, ctol, cw, 0, &se2) && obj.sign * w[jobj] < obj.sign * v[jobj])
          cand_add(P, cs, &ncand, w, se2);
        if (P->err) return -1;
      }
      /* converged: no need for COBYLA, unless SLSQP stopped where it started, away from the
       * variable's bounds (it can stall on its first line search) */
      double tb = 10.0 * wk->E->tol;
      int moved = fabs(v[jobj] - starts[k][jobj]) > 1e-3 * wk->E->tol ||
                  (maximize ? P->ub[jobj] - v[jobj] : v[jobj] - P->lb[jobj]) < tb;
      found = rc == 0 && moved;
    }
    if (found && !P->pool) {
      int ok = cand_pick(P, cs, &ncand, jobj, obj.sign, best);
      if (ok) return ok;
    }
    if (found && P->pool) break;
  }
  if (P->pool) { /* the caller confirms the most extreme candidate of all its searches */
    int kb = -1;
    for (int k = 0; k < ncand; ++k) {
      if (kb < 0 || obj.sign * cs[k].v[jobj] < obj.sign * cs[kb].v[jobj]) kb = k;
      if (*P->npool < NPOOL) P->pool[(*P->npool)++] = cs[k];
    }
    memcpy(best, kb >= 0 ? cs[kb].v : starts[0], sizeof(double) * P->nvar);
    return kb >= 0 ? 2 : 0;
  }
  int ok = cand_pick(P, cs, &ncand, jobj, obj.sign, best);
  if (ok) return ok;
  memcpy(best, starts[0], sizeof(double) * P->nvar);
  wk->unconfirmed++;
  return 0;
}

/* -------- the scan (once per grid state) -------- */
static int scan_point(worker_t *wk, size_t i) {
  engine_t *E = wk->E;
  const sr_model *m = E->m;
  double lo[SR_MAX_U], hi[SR_MAX_U];
  double s = E->s[i];
  double *box = &E->box[i * 4];
  /* the box comes from the model's own tolerances: refinement and confirmation use it as it
   * is, so a bound computed by the scan's looser integration would end up in the result */
  int st = sr_control_bounds(m, wk->wb, &s, lo, hi);
  if (st) return fail_w(wk, st);
  for (int c = 0; c < 2; ++c) {
    double l = lo[c], h = fmin(hi[c], m->def->scan_cap[c]);
    double eps = 1e-12 * fmax(1.0, fabs(h - l));
    box[2 * c] = l + eps;
    box[2 * c + 1] = h - eps;
    if (h >= l && h - l <= 2.0 * eps) box[2 * c] = box[2 * c + 1] = 0.5 * (l + h); /* p_max = 0 */
    if (c == E->fixed_c) { /* a line solve: this control is held at the given value */
      double v = E->fixed[i];
      box[2 * c] = box[2 * c + 1] = v;
      if (!(v >= l && v <= h)) box[2 * c + 1] = v - 1.0; /* outside the bounds: empty */
    }
  }
  size_t base = i * (size_t)E->M0 * E->M1;
  int empty = !(box[0] <= box[1]) || !(box[2] <= box[3]);
  if (E->se_on && !empty) {
    /* phase 0 recorded once, up to where the far end of the end control's box ends it */
    int e = m->def->end_control;
    double uf[2] = {box[0], box[2]};
    uf[e] = E->fixed_c == e ? box[2 * e + 1] : fmin(hi[e], m->def->scan_cap[e]);
    sr_rec_free(&E->rec[i]); /* the probe slot is recorded again for every probe */
    st = sr_se_record(m, wk->wb, s, uf, &E->rec[i]);
    if (st) return fail_w(wk, st);
    wk->cur = &E->rec[i];
  }
  /* the end control in the outer loop: a line of samples shares the end of phase 0 */
  int outer1 = E->se_on && m->def->end_control == 1;
  int na = outer1 ? E->M1 : E->M0, nb = outer1 ? E->M0 : E->M1;
  for (int a = 0; a < na; ++a)
    for (int b = 0; b < nb; ++b) {
      int c = outer1 ? b : a, r = outer1 ? a : b;
      size_t k = base + (size_t)c * E->M1 + r;
      E->viable[k] = 0;
      E->q1[k] = 0.0;
      if (empty) continue;
      double q1, mg[SR_MAX_CON];
      int32_t f;
      /* edge samples are nudged inward by 1e-5 of the box: the scan's looser tolerances must
       * not turn a bound that holds exactly (t_st = t_min at the step-length bound) into a
       * failure; refinement and confirmation then use the exact box */
      double x = col_value(box, c, E->M0, 0), p = col_value(box, r, E->M1, 1);
      double dx = 1e-5 * (box[1] - box[0]), dp = 1e-5 * (box[3] - box[2]);
      if (E->M0 > 1) x += c == 0 ? dx : (c == E->M0 - 1 ? -dx : 0.0);
      if (E->M1 > 1) p += r == 0 ? dp : (r == E->M1 - 1 ? -dp : 0.0);
      if (eval_step(wk, s, x, p, &q1, mg, &f)) return wk->status;
      E->viable[k] = scan_viable(m->def, f, mg);
      E->q1[k] = q1;
    }
  wk->cur = NULL;
  return 0;
}

/* -------- one grid state, one target: projections onto both controls -------- */
struct point_out {
  ivset X[2];   /* projections onto control 0 and 1 */
  witness_t wit;
  /* per piece of X[c]: the confirmed controls at its lower and upper end (eu: 4 values) and
   * their target intervals (ej: 2 values), the starts of the neighbour repair */
  double *eu[2];
  int *ej[2];
  int ecap[2];
};

static void po_free(point_out_t *o) {
  for (int c = 0; c < 2; ++c) {
    ivs_free(&o->X[c]);
    free(o->eu[c]);
    free(o->ej[c]);
    o->eu[c] = NULL;
    o->ej[c] = NULL;
    o->ecap[c] = 0;
  }
}

static int po_reserve(point_out_t *o, int c, int n) {
  if (n <= o->ecap[c]) return 0;
  int cap = o->ecap[c] ? 2 * o->ecap[c] : 4;
  while (cap < n) cap *= 2;
  double *eu = realloc(o->eu[c], sizeof(double) * 4 * cap);
  if (eu) o->eu[c] = eu;
  int *ej = realloc(o->ej[c], sizeof(int) * 2 * cap);
  if (ej) o->ej[c] = ej;
  if (!eu || !ej) return -1;
  o->ecap[c] = cap;
  return 0;
}

/* Append the piece [lo, hi] of control c (sorted by the caller; merged with the last piece if
 * they meet) with the controls ulo, uhi at its ends and their target intervals. */
static int po_push(point_out_t *o, int c, double lo, double hi, const double *ulo,
                   const double *uhi, int jlo, int jhi) {
  ivset *X = &o->X[c];
  int merge = X->n > 0 && lo <= X->v[X->n - 1].hi;
  int k = merge ? X->n - 1 : X->n;
  double olo = merge ? X->v[k].lo : 0.0, ohi = merge ? X->v[k].hi : 0.0;
  if (ivs_push(X, lo, hi) || po_reserve(o, c, X->n)) return -1;
  if (!merge || lo < olo) {
    o->eu[c][4 * k] = ulo[0]; o->eu[c][4 * k + 1] = ulo[1]; o->ej[c][2 * k] = jlo;
  }
  if (!merge || hi > ohi) {
    o->eu[c][4 * k + 2] = uhi[0]; o->eu[c][4 * k + 3] = uhi[1]; o->ej[c][2 * k + 1] = jhi;
  }
  return 0;
}

static int po_copy(const point_out_t *a, point_out_t *b) {
  b->wit = a->wit;
  for (int c = 0; c < 2; ++c) {
    b->X[c].n = 0;
    for (int k = 0; k < a->X[c].n; ++k)
      if (po_push(b, c, a->X[c].v[k].lo, a->X[c].v[k].hi, &a->eu[c][4 * k],
                  &a->eu[c][4 * k + 2], a->ej[c][2 * k], a->ej[c][2 * k + 1]))
        return -1;
  }
  return 0;
}

#define NSTART 4 /* runs of hits along a line that give starts (one or two each) */
#define SUBLINES 6 /* finer lines tried inside a bracket when the scan start makes no progress */

/* Starts from samples along a line (n samples with viability, q1 and controls u[2k..2k+1]):
 * the hits are feasible samples and sample-to-sample segments with a viable end whose q1
 * range meets the target (q1 is continuous across a viability boundary, so a landing next to
 * it is caught too). Runs of hits give starts, up to NSTART runs: first one per run (its last
 * feasible sample, else a segment point), returned in start[0 .. *nfirst - 1]; then, with
 * 'second', the first feasible sample of each run with two or more of them, after those. A
 * run can hold several local extremes of the other control's bound (measured: the largest
 * push-off at theta0 = 0.95 has a local maximum near the step-length bound, 0.2592, and the
 * global one, 0.2673, at the middle of the run; a start from its far end finds only the
 * first). Returns the number of starts, at most 2 NSTART. */
static int runs_starts(int n, const unsigned char *viable, const double *q1, const double *u,
                       const ivset *T, int half, int second, int *js, double *start,
                       int *nfirst) {
  int ns = 0, in_run = 0, nsec = 0, js2[NSTART], nfeas = 0;
  double st2[2 * NSTART], first[2] = {0.0, 0.0};
  int jfirst = -1;
  for (int pos = 0; pos < 2 * n - 1; ++pos) {
    int t = pos / 2, j = -1;
    double x, p, q = q1[t];
    if (pos % 2 == 0) {
      if (viable[t]) j = ivs_meets(T, q, q);
      x = u[2 * t];
      p = u[2 * t + 1];
    } else {
      double q2 = q1[t + 1], w = 0.5;
      if (half ? (viable[t] || viable[t + 1]) : (viable[t] && viable[t + 1]))
        j = ivs_meets(T, fmin(q, q2), fmax(q, q2));
      if (j >= 0 && q2 != q) {
        double tg = q < T->v[j].lo ? T->v[j].lo : (q > T->v[j].hi ? T->v[j].hi : q);
        w = fmin(fmax((tg - q) / (q2 - q), 0.0), 1.0);
      }
      x = u[2 * t] + w * (u[2 * t + 2] - u[2 * t]);
      p = u[2 * t + 1] + w * (u[2 * t + 3] - u[2 * t + 1]);
    }
    if (j < 0) {
      if (in_run && second && nfeas >= 2) {
        memcpy(&st2[2 * nsec], first, sizeof first);
        js2[nsec++] = jfirst;
      }
      in_run = 0;
      continue;
    }
    if (!in_run) {
      if (ns == NSTART) break;
      js[ns] = j;
      start[2 * ns] = x;
      start[2 * ns + 1] = p;
      ++ns;
      in_run = 1;
      nfeas = 0;
    }
    if (pos % 2 == 0) { /* prefer a feasible sample of the run to a segment point */
      start[2 * (ns - 1)] = x;
      start[2 * (ns - 1) + 1] = p;
      js[ns - 1] = j;
      if (nfeas++ == 0) { first[0] = x; first[1] = p; jfirst = j; }
    }
  }
  if (in_run && second && nfeas >= 2) {
    memcpy(&st2[2 * nsec], first, sizeof first);
    js2[nsec++] = jfirst;
  }
  *nfirst = ns;
  for (int k = 0; k < nsec; ++k) {
    js[ns] = js2[k];
    start[2 * ns] = st2[2 * k];
    start[2 * ns + 1] = st2[2 * k + 1];
    ++ns;
  }
  return ns;
}

#define LINE_MAX 1000
/* Starts on the cached scan line at index 'fix' of the other control, along control 'along'. */
static int line_starts(engine_t *E, size_t i, const ivset *T, int along, int fix, int half,
                       int *js, double *start, int *nfirst) {
  const double *box = &E->box[i * 4];
  size_t base = i * (size_t)E->M0 * E->M1;
  int M = along == 1 ? E->M1 : E->M0;
  unsigned char via[LINE_MAX];
  double q1[LINE_MAX], u[2 * LINE_MAX];
  for (int t = 0; t < M; ++t) {
    int c = along == 1 ? fix : t, r = along == 1 ? t : fix;
    size_t k = base + (size_t)c * E->M1 + r;
    via[t] = E->viable[k];
    q1[t] = E->q1[k];
    u[2 * t] = col_value(box, c, E->M0, 0);
    u[2 * t + 1] = col_value(box, r, E->M1, 1);
  }
  return runs_starts(M, via, q1, u, T, half, 1, js, start, nfirst);
}

/* Starts on a new line where control c = v (the other control over its box), evaluated now. */
static int fresh_line_starts(worker_t *wk, size_t i, const ivset *T, int c, double v, int *js,
                             double *start) {
  engine_t *E = wk->E;
  const double *box = &E->box[i * 4];
  int M = c == 0 ? E->M1 : E->M0;
  unsigned char via[LINE_MAX];
  double q1[LINE_MAX], u[2 * LINE_MAX], mg[SR_MAX_CON];
  int32_t f;
  for (int t = 0; t < M; ++t) {
    u[2 * t + c] = v;
    u[2 * t + (c ^ 1)] = col_value(box, t, M, c ^ 1);
    if (eval_step(wk, E->s[i], u[2 * t], u[2 * t + 1], &q1[t], mg, &f)) return -1;
    via[t] = scan_viable(E->m->def, f, mg);
  }
  int nf;
  return runs_starts(M, via, q1, u, T, 1, 0, js, start, &nf);
}

/* The most extreme confirmed endpoint over several starts (each with its target interval).
 * Returns 1 with best/jbest if any start gave a confirmed point, 0 if none, -1 on error.
 * The searches of all starts pool their feasible points and only the most extreme of them
 * is confirmed by the step map (the next one if it fails). With 'all' (room for nst points),
 * each start's most extreme point goes there too (*nall of them, jall their target intervals;
 * starts for what follows, not results). */
static int best_endpoint(prob_t *P, const ivset *T, int jobj, int side, int nst,
                         const double *starts, const int *js, double *best, int *jbest,
                         double *all, int *jall, int *nall) {
  double cand[3];
  cand_t pool[NPOOL];
  int npool = 0;
  if (nall) *nall = 0;
  P->pool = pool;
  P->npool = &npool;
  for (int k = 0; k < nst; ++k) {
    P->a = T->v[js[k]].lo;
    P->b = T->v[js[k]].hi;
    P->j = js[k];
    const double *sp[1] = {&starts[P->nvar * k]};
    int ok = solve_endpoint(P, jobj, side, sp, 1, cand);
    if (ok < 0) { P->pool = NULL; return -1; }
    if (ok && all) {
      memcpy(&all[P->nvar * *nall], cand, sizeof(double) * P->nvar);
      jall[(*nall)++] = js[k];
    }
  }
  P->pool = NULL;
  P->npool = NULL;
  int have = cand_pick(P, pool, &npool, jobj, side ? -1.0 : 1.0, best);
  if (have < 0) return -1;
  if (have) *jbest = P->j;
  else P->wk->unconfirmed++;
  return have;
}

static int project(worker_t *wk, size_t i, const ivset *T, int c, point_out_t *po, witness_t *wit) {
  ivset *out = &po->X[c];
  engine_t *E = wk->E;
  const double *box = &E->box[i * 4];
  int M = c == 0 ? E->M0 : E->M1;
  out->n = 0;
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  int *nst = malloc(sizeof(int) * M * (2 * NSTART + 2));
  double *st = malloc(sizeof(double) * M * 2 * 2 * NSTART);
  if (!nst || !st) { free(nst); free(st); return fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory")); }
#define NST(t) nst[(t) * (2 * NSTART + 2)]
#define NFIRST(t) nst[(t) * (2 * NSTART + 2) + 1]
#define JS(t) (&nst[(t) * (2 * NSTART + 2) + 2])
#define ST(t) (&st[(t) * 2 * 2 * NSTART])
  int any = 0;
  for (int t = 0; t < M; ++t) any += NST(t) = line_starts(E, i, T, c ^ 1, t, 0, JS(t), ST(t), &NFIRST(t));
  prob_t P = {.wk = wk, .nvar = 2, .s = E->s[i], .ncon = E->m->def->ncon,
              .cover = E->cover && i < E->N ? &E->cover[c * E->N + i] : NULL, .cover_v = c};
  if (!any) {
    /* No line across the other control meets the target: the feasible set can still be
     * thin across it (p_max = 1e-4: landing in a point target then varies along such a line
     * by less than the target's width; measured: x_st's set empty where p's was not). The
     * lines along control c give starts, and from each both ends of c are searched over the
     * whole box. */
    int Mo = c == 0 ? E->M1 : E->M0, js[2 * NSTART], nf, np = 0;
    double sp[4 * NSTART], pl[2 * NSTART][6];
    int pj[2 * NSTART][2];
    for (int r = 0; r < Mo && np < 2 * NSTART; ++r) {
      int ns = line_starts(E, i, T, c, r, 0, js, sp, &nf);
      for (int k = 0; k < ns && np < 2 * NSTART; ++k) {
        double b2[2][2];
        int ok2[2], j2[2];
        for (int q = 0; q < 2; ++q) { P.lb[q] = box[2 * q]; P.ub[q] = box[2 * q + 1]; }
        for (int sd = 0; sd < 2; ++sd) {
          ok2[sd] = best_endpoint(&P, T, c, sd, 1, &sp[2 * k], &js[k], b2[sd], &j2[sd], NULL, NULL, NULL);
          if (ok2[sd] < 0) { free(nst); free(st); return wk->status; }
        }
        if (!ok2[0] && !ok2[1]) continue;
        if (!ok2[0]) { memcpy(b2[0], b2[1], sizeof b2[0]); j2[0] = j2[1]; }
        if (!ok2[1]) { memcpy(b2[1], b2[0], sizeof b2[1]); j2[1] = j2[0]; }
        int q = np++;
        while (q > 0 && pl[q - 1][0] > b2[0][c]) { /* sorted by the lower end */
          memcpy(pl[q], pl[q - 1], sizeof pl[q]);
          memcpy(pj[q], pj[q - 1], sizeof pj[q]);
          --q;
        }
        pl[q][0] = b2[0][c]; pl[q][1] = b2[1][c];
        memcpy(&pl[q][2], b2[0], sizeof b2[0]);
        memcpy(&pl[q][4], b2[1], sizeof b2[1]);
        pj[q][0] = j2[0]; pj[q][1] = j2[1];
      }
    }
    for (int q = 0; q < np; ++q) {
      if (wit && !wit->ok) { wit->u[0] = pl[q][2]; wit->u[1] = pl[q][3]; wit->j = pj[q][0]; wit->ok = 1; }
      if (po_push(po, c, pl[q][0], pl[q][1], &pl[q][2], &pl[q][4], pj[q][0], pj[q][1])) { free(nst); free(st); return fail_w(wk, SR_ENOMEM); }
    }
    free(nst);
    free(st);
    return 0;
  }
  for (int t = 0; t < M;) {
    if (!NST(t)) { ++t; continue; }
    int t1 = t, t2 = t;
    while (t2 + 1 < M && NST(t2 + 1)) ++t2;
    double ends[2], endu[2][2];
    int conf[2] = {0, 0}, jend[2] = {0, 0};
    for (int side = 0; side < 2; ++side) {
      int te = side ? t2 : t1;
      int edge = side ? (te == M - 1) : (te == 0);
      double best[2];
      int j = JS(te)[0];
      P.lb[c ^ 1] = box[2 * (c ^ 1)];
      P.ub[c ^ 1] = box[2 * (c ^ 1) + 1];
      if (edge || M == 1) { /* the piece reaches the box edge if a step there is confirmed */
        double ve = col_value(box, te, M, c);
        P.lb[c] = P.ub[c] = ve;
        int ok = best_endpoint(&P, T, c ^ 1, 0, NFIRST(te), ST(te), JS(te), best, &j, NULL, NULL, NULL);
        if (ok < 0) { free(nst); free(st); return wk->status; }
        if (ok) {
          wk->endpoints--; /* a confirmation, not an endpoint */
          ends[side] = ve;
          memcpy(endu[side], best, sizeof best);
          conf[side] = 1;
          jend[side] = j;
          continue;
        }
        wk->unconfirmed--; /* retried as an interior endpoint below */
        if (M == 1) continue;
        te = side ? te - 1 : te + 1; /* bracket inward: [te, edge] */
        if (!NST(te)) continue;
      }
      /* Refine inside the bracket [line te, its outer neighbour]; an optimum on the far
       * side means the scan missed a thin part: move the bracket outward and go on. */
      /* No warm start from the previous step's endpoint: it converges quickly, but to a
       * point that can be a local extreme once the target has grown (measured: x_st ends
       * 4e-2 short at n = 3), and then it hides the scan starts' better answer. */
      double starts[2 * 2 * NSTART];
      int js[2 * NSTART], ns = 0;
      for (int k = 0; k < NST(te); ++k) {
        memcpy(&starts[2 * ns], &ST(te)[2 * k], sizeof(double) * 2);
        js[ns++] = JS(te)[k];
      }
      /* Starts of the inner neighbour line far (over 2 sample spacings of the other control)
       * from every start of line te: a ridge there can rise beyond line te between its
       * samples (measured: the largest push-off at theta0 = 0.83 has a narrow peak 6e-5
       * above the local extreme the start on line te climbs to). They search from their
       * own line outward (bracket [inner line, far line]). */
      double inner[2 * 2 * NSTART];
      int jin[2 * NSTART], nin = 0, ti = side ? te - 1 : te + 1;
      if (ti >= 0 && ti < M) {
        double sp = (box[2 * (c ^ 1) + 1] - box[2 * (c ^ 1)]) / ((c ? E->M0 : E->M1) - 1.0);
        for (int k = 0; k < NST(ti); ++k) {
          int near = 0;
          for (int q = 0; q < ns && !near; ++q)
            near = fabs(ST(ti)[2 * k + (c ^ 1)] - starts[2 * q + (c ^ 1)]) <= 2.0 * sp;
          if (near) continue;
          memcpy(&inner[2 * nin], &ST(ti)[2 * k], sizeof(double) * 2);
          jin[nin++] = JS(ti)[k];
        }
      }
      j = js[0];
      for (;;) {
        int tn = side ? te + 1 : te - 1;
        double vn = col_value(box, tn, M, c), ve = col_value(box, te, M, c);
        P.lb[c] = fmin(ve, vn);
        P.ub[c] = fmax(ve, vn);
        /* every start of the line: a run can hold several local extremes (runs_starts) */
        double reached[2 * 4 * NSTART];
        int jr[4 * NSTART], nr = 0;
        int ok = best_endpoint(&P, T, c, side, ns, starts, js, best, &j, reached, jr, &nr);
        if (ok < 0) { free(nst); free(st); return wk->status; }
        if (nin) {
          double b2[2], keep[2] = {P.lb[c], P.ub[c]};
          double vi = col_value(box, ti, M, c);
          int j2, n2 = 0;
          P.lb[c] = fmin(vi, vn);
          P.ub[c] = fmax(vi, vn);
          int ok2 = best_endpoint(&P, T, c, side, nin, inner, jin, b2, &j2, &reached[2 * nr], &jr[nr], &n2);
          P.lb[c] = keep[0];
          P.ub[c] = keep[1];
          if (ok2 < 0) { free(nst); free(st); return wk->status; }
          if (!ok2 || !ok) wk->unconfirmed--; /* one endpoint, counted once */
          nr += n2;
          if (ok2 && (!ok || (side ? b2[c] > best[c] : b2[c] < best[c]))) {
            memcpy(best, b2, sizeof b2);
            j = j2;
            ok = 1;
          }
          nin = 0; /* once, from the scan's lines */
        }
        if (!ok || best[c] == ve) {
          /* No progress from the scan line: the extreme may sit on a thin sliver or another
           * branch. Scan finer lines inside the bracket, from the far side inward, and start
           * again from the outermost one that meets the target. */
          for (int q = SUBLINES; q >= 1; --q) {
            double v = ve + (vn - ve) * q / (SUBLINES + 1.0);
            int js2[NSTART];
            double st2[2 * NSTART], b2[2];
            int n2 = fresh_line_starts(wk, i, T, c, v, js2, st2), j2;
            if (n2 < 0) { free(nst); free(st); return wk->status; }
            if (n2 == 0) continue;
            long unconf = wk->unconfirmed;
            int ok2 = best_endpoint(&P, T, c, side, n2, st2, js2, b2, &j2, NULL, NULL, NULL);
            if (ok2 < 0) { free(nst); free(st); return wk->status; }
            wk->unconfirmed = unconf;
            if (ok2 && (!ok || (side ? b2[c] > best[c] : b2[c] < best[c]))) {
              memcpy(best, b2, sizeof b2);
              j = j2;
              if (!ok) wk->unconfirmed--; /* now confirmed */
              ok = 1;
            }
            break;
          }
        }
        if (!ok) break; /* this side stays unconfirmed */
        ends[side] = best[c];
        memcpy(endu[side], best, sizeof best);
        conf[side] = 1;
        jend[side] = j;
        if (wit && !wit->ok) {
          wit->u[0] = best[0]; wit->u[1] = best[1]; wit->j = j; wit->ok = 1;
        }
        if (fabs(best[c] - vn) > 1e-3 * E->tol || tn == 0 || tn == M - 1) break;
        /* every start that reached the far line goes on from there: they can climb to
         * different local extremes beyond it (measured: two runs reached it at theta0 =
         * 0.83, and only the one not kept led to the largest push-off, 6e-5 further) */
        te = tn;
        memcpy(starts, best, sizeof best);
        js[0] = j;
        ns = 1;
        for (int k = 0; k < nr && ns < 2 * NSTART; ++k)
          if (fabs(reached[2 * k + c] - vn) <= 1e-3 * E->tol &&
              (reached[2 * k] != best[0] || reached[2 * k + 1] != best[1])) {
            memcpy(&starts[2 * ns], &reached[2 * k], sizeof(double) * 2);
            js[ns++] = jr[k];
          }
      }
    }
    /* Only confirmed points bound a piece: an unconfirmed end falls back to the confirmed
     * one (an inner bound, counted in stats), a piece with neither is dropped. */
    if (!conf[0] && !conf[1]) { t = t2 + 1; continue; }
    if (!conf[0]) { ends[0] = ends[1]; memcpy(endu[0], endu[1], sizeof endu[0]); jend[0] = jend[1]; }
    if (!conf[1]) { ends[1] = ends[0]; memcpy(endu[1], endu[0], sizeof endu[1]); jend[1] = jend[0]; }
    if (wit && !wit->ok) { wit->u[0] = endu[0][0]; wit->u[1] = endu[0][1]; wit->j = jend[0]; wit->ok = 1; }
    if (po_push(po, c, ends[0], ends[1], endu[0], endu[1], jend[0], jend[1])) { free(nst); free(st); return fail_w(wk, SR_ENOMEM); }
    t = t2 + 1;
  }
  free(nst);
  free(st);
  return 0;
#undef NST
#undef NFIRST
#undef JS
#undef ST
}

/* Whether a scan sample or a sample-to-sample segment with a viable end at grid state i lands
 * in D, along either control's lines. */
static int scan_meets(engine_t *E, size_t i, const ivset *D) {
  int js[2 * NSTART], nf;
  double st[4 * NSTART];
  for (int along = 0; along < 2; ++along)
    for (int t = 0; t < (along ? E->M0 : E->M1); ++t)
      if (line_starts(E, i, D, along, t, 1, js, st, &nf)) return 1;
  return 0;
}

/* Feasible values of control f at grid state i with the other control fixed (a line solve):
 * pieces of samples and sample-to-sample segments that meet the target, each end refined by
 * NLopt inside its bracket (the fixed control has equal bounds). */
/* Whether position pos of a scan line (starting at index base) lands in T: even pos = sample
 * pos / 2, odd = the segment between samples (pos - 1) / 2 and (pos + 1) / 2. On a hit, *j is
 * T's interval and *w the fraction along the segment where it enters T (0 for a sample). */
static int line_hit(const engine_t *E, const ivset *T, size_t base, int pos, int *j, double *w) {
  int t = pos / 2;
  const double q = E->q1[base + t];
  if (pos % 2 == 0) {
    if (E->viable[base + t] && (*j = ivs_meets(T, q, q)) >= 0) { *w = 0.0; return 1; }
    return 0;
  }
  if (!(E->viable[base + t] && E->viable[base + t + 1])) return 0;
  double q2 = E->q1[base + t + 1];
  if ((*j = ivs_meets(T, fmin(q, q2), fmax(q, q2))) < 0) return 0;
  double tg = (q < T->v[*j].lo) ? T->v[*j].lo : T->v[*j].hi;
  if (q >= T->v[*j].lo && q <= T->v[*j].hi) tg = q;
  *w = q2 != q ? fmin(fmax((tg - q) / (q2 - q), 0.0), 1.0) : 0.5;
  return 1;
}

static int project_line(worker_t *wk, size_t i, const ivset *T, int f, ivset *out) {
  engine_t *E = wk->E;
  const double *box = &E->box[i * 4];
  int M = f == 0 ? E->M0 : E->M1;
  size_t base = i * (size_t)E->M0 * E->M1;
  out->n = 0;
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  int npos = 2 * M - 1;
  prob_t P = {.wk = wk, .nvar = 2, .s = E->s[i], .ncon = E->m->def->ncon};
  P.lb[f ^ 1] = P.ub[f ^ 1] = box[2 * (f ^ 1)];
  for (int pos = 0; pos < npos;) {
    int j1 = -1;
    double w1 = 0.0;
    if (!line_hit(E, T, base, pos, &j1, &w1)) { ++pos; continue; }
    int p1 = pos, p2 = pos, j2 = j1;
    double w2 = w1;
    for (;;) {
      int jn = -1;
      double wn = 0.0;
      if (p2 + 1 < npos && line_hit(E, T, base, p2 + 1, &jn, &wn)) { ++p2; j2 = jn; w2 = wn; } else break;
    }
    double ends[2];
    for (int side = 0; side < 2; ++side) {
      int pe = side ? p2 : p1, j = side ? j2 : j1, t = pe / 2;
      double w = side ? w2 : w1;
      double lo_b, hi_b, start_f;
      if (pe % 2 == 0) { /* a sample: the boundary is beyond it, unless it is the box edge */
        if ((side && t == M - 1) || (!side && t == 0)) { ends[side] = col_value(box, t, M, f); continue; }
        int tn = side ? t + 1 : t - 1;
        lo_b = fmin(col_value(box, t, M, f), col_value(box, tn, M, f));
        hi_b = fmax(col_value(box, t, M, f), col_value(box, tn, M, f));
        start_f = col_value(box, t, M, f);
      } else { /* a segment: the boundary is inside it */
        lo_b = col_value(box, t, M, f);
        hi_b = col_value(box, t + 1, M, f);
        start_f = lo_b + w * (hi_b - lo_b);
      }
      P.a = T->v[j].lo;
      P.b = T->v[j].hi;
      P.lb[f] = lo_b;
      P.ub[f] = hi_b;
      double start[2], best[2];
      start[f] = start_f;
      start[f ^ 1] = box[2 * (f ^ 1)];
      const double *starts[1] = {start};
      if (solve_endpoint(&P, f, side, starts, 1, best) < 0) return wk->status;
      ends[side] = best[f];
    }
    if (ends[1] < ends[0]) ends[1] = ends[0];
    if (ivs_push(out, ends[0], ends[1])) return fail_w(wk, SR_ENOMEM);
    pos = p2 + 1;
  }
  return 0;
}

/* -------- the neighbour repair --------
 * The scan brackets what its samples resolve; a piece thinner than its spacing (a state next
 * to the edge of C_n) or a thin tip beyond the outermost scan line can be missed at one grid
 * state and found at its neighbour (measured: largest push-offs 1e-3..1e-2 short at a few
 * states). Such a state stands out against its neighbours: another number of pieces, or an
 * end that bends out of the smooth run of its neighbours' ends. There each
 * neighbour end is solved again, from the neighbour's confirmed controls, over the state's
 * whole box; a confirmed result extends the piece it starts from or adds a piece. Passes go on
 * from the neighbours of the states that changed, so a run of missed states is repaired from
 * its ends inward. Every pass reads the previous results only: the outcome does not depend on
 * the threads. */
static int needs_repair(const point_out_t *o, const ivset *prev, size_t i, size_t N, int c,
                        double tol) {
  const ivset *X = &o[i].X[c];
  if ((i > 0 && o[i - 1].X[c].n != X->n) || (i + 1 < N && o[i + 1].X[c].n != X->n)) return 1;
  if (i == 0 || i + 1 == N) return 0;
  for (int k = 0; k < X->n; ++k)
    for (int side = 0; side < 2; ++side) {
      double v0 = side ? o[i - 1].X[c].v[k].hi : o[i - 1].X[c].v[k].lo;
      double v1 = side ? X->v[k].hi : X->v[k].lo;
      double v2 = side ? o[i + 1].X[c].v[k].hi : o[i + 1].X[c].v[k].lo;
      /* a smooth run of ends bends by about h f'' / f' of its steps; a state where it bends
       * more is retried: a miss there (an upper end dipping below its neighbours' run) or a
       * strongly curved run, where a miss can hide in the curvature (measured: the largest
       * push-off next to theta0 = 1 1.5e-3 short at N = 2000 on a concave run) */
      double d1 = v1 - v0, d2 = v2 - v1;
      if (fabs(d2 - d1) > fmax(100.0 * tol, 0.03 * (fabs(d1) + fabs(d2)))) return 1;
      /* or it stays where it was for the previous target while both neighbours' ends move
       * outward (a local extreme of the old set that the grown set goes beyond) */
      if (!prev) continue;
      const ivset *P0 = &prev[c * N + i - 1], *P1 = &prev[c * N + i], *P2 = &prev[c * N + i + 1];
      if (P0->n != X->n || P1->n != X->n || P2->n != X->n) continue;
      double w0 = side ? P0->v[k].hi : P0->v[k].lo, w1 = side ? P1->v[k].hi : P1->v[k].lo;
      double w2 = side ? P2->v[k].hi : P2->v[k].lo, sg = side ? 1.0 : -1.0;
      if (fabs(v1 - w1) <= tol && sg * (v0 - w0) > 100.0 * tol && sg * (v2 - w2) > 100.0 * tol)
        return 1;
    }
  return 0;
}

/* The extreme (side 1: largest) of control c at grid state i over its whole box from u0 in
 * target interval j: 1 with best if confirmed, 0 if not, -1 on an error. A failed retry is
 * not an unconfirmed endpoint of the result. */
static int retry_end(worker_t *wk, size_t i, const ivset *T, int c, int side, const double *u0,
                     int j, double *best) {
  engine_t *E = wk->E;
  const double *box = &E->box[i * 4];
  if (j < 0 || j >= T->n || !(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  prob_t P = {.wk = wk, .nvar = 2, .s = E->s[i], .ncon = E->m->def->ncon, .slsqp_only = 1};
  double st[2];
  for (int q = 0; q < 2; ++q) {
    P.lb[q] = box[2 * q];
    P.ub[q] = box[2 * q + 1];
    st[q] = fmin(fmax(u0[q], P.lb[q]), P.ub[q]);
  }
  P.a = T->v[j].lo;
  P.b = T->v[j].hi;
  const double *sp[1] = {st};
  long unconf = wk->unconfirmed;
  int ok = solve_endpoint(&P, c, side, sp, 1, best);
  wk->unconfirmed = unconf;
  return ok;
}

typedef struct { double lo, hi, u[4]; int j[2]; } piece_t;

static int cmp_piece(const void *a, const void *b) {
  double x = ((const piece_t *)a)->lo, y = ((const piece_t *)b)->lo;
  return x < y ? -1 : (x > y);
}

/* The pieces of control c of o, with their end controls, into pc; returns their number. */
static int po_pieces(const point_out_t *o, int c, piece_t *pc) {
  for (int k = 0; k < o->X[c].n; ++k) {
    pc[k].lo = o->X[c].v[k].lo;
    pc[k].hi = o->X[c].v[k].hi;
    memcpy(pc[k].u, &o->eu[c][4 * k], sizeof pc[k].u);
    pc[k].j[0] = o->ej[c][2 * k];
    pc[k].j[1] = o->ej[c][2 * k + 1];
  }
  return o->X[c].n;
}

/* Control c of o becomes the union of the np pieces pc (sorted here, meeting ones merged). */
static int po_set(point_out_t *o, int c, piece_t *pc, int np) {
  qsort(pc, np, sizeof pc[0], cmp_piece);
  o->X[c].n = 0;
  for (int r = 0; r < np; ++r)
    if (po_push(o, c, pc[r].lo, pc[r].hi, pc[r].u, &pc[r].u[2], pc[r].j[0], pc[r].j[1])) return -1;
  return 0;
}

#define REPAIR_MAX 64
static int repair_control(worker_t *wk, size_t i, const ivset *T, int c, const point_out_t *snap,
                          point_out_t *o, int *changed) {
  engine_t *E = wk->E;
  piece_t pc[REPAIR_MAX];
  int np = 0;
  if (o->X[c].n > REPAIR_MAX / 2) return 0; /* no room for new pieces: left as it is */
  np = po_pieces(o, c, pc);
  int any = 0;
  for (int d = -1; d <= 1; d += 2) {
    if ((d < 0 && i == 0) || (d > 0 && i + 1 == E->N)) continue;
    const point_out_t *nb = &snap[i + d];
    for (int k = 0; k < nb->X[c].n; ++k)
      for (int side = 0; side < 2; ++side) {
        double b[2];
        int j = nb->ej[c][2 * k + side];
        int ok = retry_end(wk, i, T, c, side, &nb->eu[c][4 * k + 2 * side], j, b);
        if (ok < 0) return -1;
        if (!ok) continue;
        double v = b[c], nlo = nb->X[c].v[k].lo, nhi = nb->X[c].v[k].hi;
        if (c == 0 && !o->wit.ok) { o->wit.u[0] = b[0]; o->wit.u[1] = b[1]; o->wit.j = j; o->wit.ok = 1; }
        int q = -1, inside = 0;
        for (int r = 0; r < np; ++r) {
          if (v >= pc[r].lo && v <= pc[r].hi) inside = 1;
          if (q < 0 && pc[r].lo <= nhi && pc[r].hi >= nlo) q = r; /* the piece it continues */
        }
        if (inside) continue;
        if (q >= 0) {
          if (side && v > pc[q].hi + E->tol) {
            pc[q].hi = v; memcpy(&pc[q].u[2], b, sizeof b); pc[q].j[1] = j; any = 1;
          } else if (!side && v < pc[q].lo - E->tol) {
            pc[q].lo = v; memcpy(pc[q].u, b, sizeof b); pc[q].j[0] = j; any = 1;
          }
          continue;
        }
        if (np == REPAIR_MAX) continue;
        /* a piece of its own: its other end from the same point */
        double b2[2];
        int ok2 = retry_end(wk, i, T, c, !side, b, j, b2);
        if (ok2 < 0) return -1;
        piece_t *n = &pc[np++];
        const double *ulo = side ? (ok2 ? b2 : b) : b, *uhi = side ? b : (ok2 ? b2 : b);
        n->lo = ulo[c];
        n->hi = uhi[c];
        if (n->hi < n->lo) { double t = n->lo; n->lo = n->hi; n->hi = t; const double *tu = ulo; ulo = uhi; uhi = tu; }
        memcpy(n->u, ulo, sizeof(double) * 2);
        memcpy(&n->u[2], uhi, sizeof(double) * 2);
        n->j[0] = n->j[1] = j;
        any = 1;
      }
  }
  if (!any) return 0;
  if (po_set(o, c, pc, np)) return -1;
  *changed = 1;
  return 0;
}

/* C_{n-1} contains C_{n-2}, so every control confirmed for the previous target is feasible for
 * this one: the extended regions are joined with the previous step's (a local search can stop
 * at the old set's extreme once the set has grown; measured: 6e-3 short near theta0 = 1).
 * Target interval indices of the old ends are mapped to the new target Tn. */
static int po_union_prev(point_out_t *o, const point_out_t *pv, const ivset *Tp, const ivset *Tn) {
  for (int c = 0; c < 2; ++c) {
    if (pv->X[c].n == 0) continue;
    piece_t *pc = malloc(sizeof(piece_t) * (size_t)(o->X[c].n + pv->X[c].n));
    if (!pc) return -1;
    int np = po_pieces(o, c, pc), n0 = np;
    np += po_pieces(pv, c, pc + n0);
    for (int r = n0; r < np; ++r)
      for (int e = 0; e < 2; ++e) pc[r].j[e] = remap_target(pc[r].j[e], Tp, Tn);
    int st = po_set(o, c, pc, np);
    free(pc);
    if (st) return -1;
  }
  if (!o->wit.ok && pv->wit.ok) {
    o->wit = pv->wit;
    o->wit.j = remap_target(pv->wit.j, Tp, Tn);
    if (o->wit.j < 0) o->wit.ok = 0;
  }
  return 0;
}

static int repair_point(worker_t *wk, size_t i, const ivset *T, const point_out_t *snap,
                        int need_p) {
  const ivset *prev = wk->E->prev;
  engine_t *E = wk->E;
  point_out_t *o = &E->rep[i];
  int changed = 0;
  if (po_copy(&snap[i], o)) return fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  for (int c = 0; c < (need_p ? 2 : 1); ++c)
    if (needs_repair(snap, prev, i, E->N, c, E->tol) &&
        repair_control(wk, i, T, c, snap, o, &changed))
      return wk->status ? wk->status : fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  E->chg[i] = (unsigned char)changed;
  return 0;
}

/* Membership of grid state i in pre(K), for the viability kernel: a witness (one confirmed
 * step landing in K) is all it needs, not the extended sets. The previous iteration's witness
 * if it still lands in K; else the viable scan sample landing deepest inside K, confirmed by
 * the step map; else the projection onto K. o->X[0] holds the witness's step length as a
 * point (a member), or nothing. */
static int kernel_point(worker_t *wk, size_t i, const ivset *K, point_out_t *o) {
  engine_t *E = wk->E;
  const sr_model_def *d = E->m->def;
  witness_t *w = &o->wit;
  o->X[0].n = o->X[1].n = 0;
  const double *box = &E->box[i * 4];
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) { w->ok = 0; return 0; }
  int j = w->ok && w->kq ? ivs_meets(K, w->q1, w->q1) : -1;
  if (j < 0) {
    w->ok = 0;
    size_t base = i * (size_t)E->M0 * E->M1;
    double depth = -1.0;
    int kb = -1;
    for (int k = 0; k < E->M0 * E->M1; ++k) {
      double q = E->q1[base + k];
      int jj;
      if (!E->viable[base + k] || (jj = ivs_meets(K, q, q)) < 0) continue;
      double dq = fmin(q - K->v[jj].lo, K->v[jj].hi - q);
      if (dq > depth) { depth = dq; kb = k; }
    }
    if (kb >= 0) {
      double u[2] = {col_value(box, kb / E->M1, E->M0, 0), col_value(box, kb % E->M1, E->M1, 1)};
      double q1, mg[SR_MAX_CON];
      int32_t f;
      if (eval_full(wk, E->s[i], u[0], u[1], &q1, mg, &f)) return wk->status;
      int ok = 1;
      for (int k = 0; k < d->ncon && ok; ++k)
        if (!((d->margin_box && d->margin_box[k]) || (d->margin_landing && d->margin_landing[k])))
          ok = -clampm(mg[k]) <= E->ctol;
      if (ok && (j = ivs_meets(K, q1, q1)) >= 0) {
        w->u[0] = u[0]; w->u[1] = u[1]; w->q1 = q1; w->kq = 1; w->ok = 1;
      }
    }
    if (!w->ok) {
      w->kq = 0;
      if (project(wk, i, K, 0, o, w)) return wk->status;
      o->X[0].n = 0;
      j = w->ok ? w->j : -1;
    }
  }
  if (!w->ok) return 0;
  w->j = j;
  if (po_push(o, 0, w->u[0], w->u[0], w->u, w->u, j, j)) return fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  return 0;
}

/* -------- threads over grid states -------- */
typedef struct {
  engine_t *E;
  int stage;          /* 0 scan, 1 projections */
  const ivset *T;
  point_out_t *outs;  /* [N] */
  int need_p;
  atomic_size_t *next; /* shared: the next grid state to take (states differ widely in cost) */
  atomic_long *done;    /* shared: grid states done */
  pthread_mutex_t *mx;  /* guards the progress record's writes */
  worker_t wk;
} chunk_t;

/* One more grid state done: the count is shared by the threads, the caller reads it. */
static void progress_done(chunk_t *ch) {
  if (!ch->E->prog) return;
  long d = (long)atomic_fetch_add(ch->done, 1) + 1;
  pthread_mutex_lock(ch->mx);
  if (d > ch->E->prog->done) ch->E->prog->done = d;
  pthread_mutex_unlock(ch->mx);
}

static void *run_chunk(void *arg) {
  chunk_t *ch = arg;
  engine_t *E = ch->E;
  for (;;) {
    size_t i = atomic_fetch_add(ch->next, 1);
    if (i >= E->N || ch->wk.status) break;
    if (E->prog && E->prog->cancel) {
      ch->wk.status = sr_set_error(SR_EINTERRUPTED, "cancelled");
      snprintf(ch->wk.msg, sizeof ch->wk.msg, "cancelled");
      break;
    }
    ch->wk.cur = E->se_on && ch->stage != 0 && E->rec[i].n > 0 ? &E->rec[i] : NULL;
    if (ch->stage == 0) scan_point(&ch->wk, i);
    else if (ch->stage == 2) {
      if (E->todo[i]) repair_point(&ch->wk, i, ch->T, ch->outs, ch->need_p);
    } else {
      point_out_t *o = &ch->outs[i];
      if (ch->stage == 4) {
        kernel_point(&ch->wk, i, ch->T, o);
        progress_done(ch);
        continue;
      }
      o->wit.ok = o->wit.kq = 0;
      if (E->dnew && !scan_meets(E, i, E->dnew)) { /* nothing lands in the new part: the */
        o->X[0].n = o->X[1].n = 0;                  /* previous step's result stands */
        progress_done(ch);
        continue;
      }
      if (E->fixed_c >= 0)
        project_line(&ch->wk, i, ch->T, E->fixed_c ^ 1, &o->X[E->fixed_c ^ 1]);
      else if (!project(&ch->wk, i, ch->T, 0, o, &o->wit) && ch->need_p)
        project(&ch->wk, i, ch->T, 1, o, NULL);
    }
    progress_done(ch);
  }
  return NULL;
}

static int run_grid(engine_t *E, int stage, const ivset *T, point_out_t *outs, int need_p,
                    long *evals, long *endpoints, long *unconfirmed) {
  int nt = E->o->threads;
  if ((size_t)nt > E->N) nt = (int)E->N;
  chunk_t ch[256];
  pthread_t tid[256];
  int started[256] = {0};
  atomic_size_t next = 0;
  atomic_long done = 0;
  pthread_mutex_t mx = PTHREAD_MUTEX_INITIALIZER;
  if (E->prog) { E->prog->done = 0; E->prog->total = (long)E->N; }
  for (int k = 0; k < nt; ++k) {
    memset(&ch[k], 0, sizeof ch[k]);
    ch[k].E = E;
    ch[k].next = &next;
    ch[k].done = &done;
    ch[k].mx = &mx;
    ch[k].stage = stage;
    ch[k].T = T;
    ch[k].outs = outs;
    ch[k].need_p = need_p;
    ch[k].wk.E = E;
    ch[k].wk.scan = stage == 0;
    int st = sr_work_create(stage == 0 ? &E->scan_m : E->m, &ch[k].wk.w);
    if (!st && stage == 0 && (st = sr_work_create(E->m, &ch[k].wk.wb))) sr_work_free(ch[k].wk.w);
    if (!st && !(ch[k].wk.cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1)))) {
      sr_work_free(ch[k].wk.w);
      sr_work_free(ch[k].wk.wb);
      st = sr_set_error(SR_ENOMEM, "out of memory");
    }
    if (st) {
      for (int q = 0; q < k; ++q) { sr_work_free(ch[q].wk.w); sr_work_free(ch[q].wk.wb); free(ch[q].wk.cache); }
      return st;
    }
    ch[k].wk.cache[0] = NAN;
  }
  if (nt == 1) run_chunk(&ch[0]);
  else {
    for (int k = 0; k < nt; ++k) started[k] = pthread_create(&tid[k], NULL, run_chunk, &ch[k]) == 0;
    for (int k = 0; k < nt; ++k) {
      if (started[k]) pthread_join(tid[k], NULL);
      else run_chunk(&ch[k]);
    }
  }
  int status = 0;
  char msg[SR_MSG] = "";
  for (int k = 0; k < nt; ++k) {
    *evals += ch[k].wk.evals;
    *endpoints += ch[k].wk.endpoints;
    *unconfirmed += ch[k].wk.unconfirmed;
    E->se_evals += ch[k].wk.se_evals;
    free(ch[k].wk.cache);
    if (ch[k].wk.status && !status) {
      status = ch[k].wk.status;
      snprintf(msg, sizeof msg, "%s", ch[k].wk.msg);
    }
    sr_work_free(ch[k].wk.w);
    sr_work_free(ch[k].wk.wb);
  }
  if (E->prog) E->prog->evals = *evals;
  return status ? sr_set_error(status, "%s", msg) : 0;
}

/* The neighbour repair passes after a projection stage (see needs_repair). */
/* 1 if the projections of a and b differ. */
static int po_differ(const point_out_t *a, const point_out_t *b) {
  for (int c = 0; c < 2; ++c) {
    if (a->X[c].n != b->X[c].n) return 1;
    for (int k = 0; k < a->X[c].n; ++k)
      if (a->X[c].v[k].lo != b->X[c].v[k].lo || a->X[c].v[k].hi != b->X[c].v[k].hi) return 1;
  }
  return 0;
}

/* 'pouts' (or NULL): the previous step's repaired results, of which outs holds the union with
 * this step's; a state is retried only if it or a neighbour changed since (the retries start
 * from the neighbours' ends, and the previous step's retries from the same ends are in it). */
static int repair_grid(engine_t *E, const ivset *T, point_out_t *outs, int need_p,
                       const ivset *prev, const point_out_t *pouts, long *evals,
                       long *endpoints, long *unconfirmed) {
  size_t N = E->N;
  if (E->fixed_c >= 0 || N < 2) return 0;
  unsigned char *todo = calloc(N, 1), *chg = calloc(N, 1);
  point_out_t *rep = calloc(N, sizeof *rep);
  int status = 0;
  if (!todo || !chg || !rep) status = sr_set_error(SR_ENOMEM, "out of memory");
  for (size_t i = 0; !status && i < N; ++i) chg[i] = !pouts || po_differ(&outs[i], &pouts[i]);
  for (size_t i = 0; !status && i < N; ++i) {
    if (!chg[i] && !(i > 0 && chg[i - 1]) && !(i + 1 < N && chg[i + 1])) continue;
    for (int c = 0; c < (need_p ? 2 : 1); ++c)
      if (needs_repair(outs, prev, i, N, c, E->tol)) todo[i] = 1;
  }
  for (size_t pass = 0; !status && pass < N; ++pass) {
    size_t n = 0;
    for (size_t i = 0; i < N; ++i) n += todo[i];
    if (!n) break;
    memset(chg, 0, N);
    E->todo = todo;
    E->rep = rep;
    E->chg = chg;
    E->prev = prev;
    status = run_grid(E, 2, T, outs, need_p, evals, endpoints, unconfirmed);
    if (status) break;
    for (size_t i = 0; i < N; ++i)
      if (chg[i]) { point_out_t t = outs[i]; outs[i] = rep[i]; rep[i] = t; }
    memset(todo, 0, N);
    for (size_t i = 0; i < N; ++i) {
      if (!chg[i]) continue;
      for (size_t q = i > 0 ? i - 1 : 0; q <= i + 1 && q < N; ++q)
        for (int c = 0; c < (need_p ? 2 : 1); ++c)
          if (needs_repair(outs, prev, q, N, c, E->tol)) todo[q] = 1;
    }
  }
  for (size_t i = 0; rep && i < N; ++i) po_free(&rep[i]);
  free(rep);
  free(todo);
  free(chg);
  E->todo = NULL;
  E->rep = NULL;
  E->chg = NULL;
  E->prev = NULL;
  return status;
}

/* Whether state s (between grid states) is in pre(T): the scan and the projection of a grid
 * state, at the probe slot (index N). 1 with a confirmed witness, 0 if none, < 0 on error.
 * The slot's box is E->box[4 N]. */
static int probe_state(worker_t *wk, double s, const ivset *T, witness_t *wit) {
  engine_t *E = wk->E;
  size_t i = E->N;
  if (!wk->ws && sr_work_create(&E->scan_m, &wk->ws)) return fail_w(wk, SR_ENOMEM);
  E->s[i] = s;
  sr_work *w = wk->w;
  wk->wb = w;
  wk->w = wk->ws;
  wk->scan = 1;
  int st = scan_point(wk, i);
  wk->w = w;
  wk->wb = NULL;
  wk->scan = 0;
  if (st) return st;
  wk->cur = E->se_on && E->rec[i].n > 0 ? &E->rec[i] : NULL;
  wk->cache[0] = NAN;
  point_out_t po = {0};
  po.wit.ok = 0;
  st = project(wk, i, T, 0, &po, &po.wit);
  wk->cur = NULL;
  *wit = po.wit;
  po_free(&po);
  if (st) return st;
  return wit->ok && wit->j >= 0 && wit->j < T->n;
}

/* The extreme state (side 1: largest) of pre(T) within [lo, hi], from state s0 with controls
 * u0 landing in T's interval j0; the controls range over the union of the boxes bl, bh. 1 with
 * *e, its controls ub and interval *jb if confirmed, 0 if not, < 0 on error. */
static int refine_state(worker_t *wk, const ivset *T, int side, double lo, double hi,
                        const double *bl, const double *bh, double s0, const double *u0, int j0,
                        double *e, double *ub, int *jb) {
  engine_t *E = wk->E;
  prob_t P = {.wk = wk, .nvar = 3, .ncon = E->m->def->ncon, .a = T->v[j0].lo, .b = T->v[j0].hi,
              .j = j0};
  P.lb[0] = lo;
  P.ub[0] = hi;
  for (int c = 0; c < 2; ++c) {
    double l1 = bl[2 * c], h1 = bl[2 * c + 1], l2 = bh[2 * c], h2 = bh[2 * c + 1];
    int e1 = l1 <= h1, e2 = l2 <= h2;
    P.lb[1 + c] = e1 && e2 ? fmin(l1, l2) : (e1 ? l1 : l2);
    P.ub[1 + c] = e1 && e2 ? fmax(h1, h2) : (e1 ? h1 : h2);
  }
  double start[3] = {s0, u0[0], u0[1]}, far[3] = {side ? hi - 0.5 * E->tol : lo + 0.5 * E->tol, u0[0], u0[1]}, b3[3];
  const double *starts[2] = {start, far};
  long unconf = wk->unconfirmed;
  int ok = solve_endpoint(&P, 0, side, starts, 2, b3);
  wk->unconfirmed = unconf;
  if (ok <= 0) return ok;
  *e = b3[0];
  ub[0] = b3[1];
  ub[1] = b3[2];
  *jb = P.j;
  return 1;
}

/* A refined end e of pre(T) with the next grid state g beyond it outside: the state halfway is
 * probed, and while it is in pre(T) the end is refined again from there (a search with the
 * state as a variable can stop short of the end at a local extreme; measured on the LIP with
 * x_min = 0.3, where C_1's lower end stayed at the first grid state above 0). */
/* probes per end (a probe is cheap on the structured path, a scan of integrated steps on the
 * generic one); an end still open after them counts as unconfirmed */
#define PROBE_MAX(E) ((E)->se_on ? 40 : 6)
static int probe_beyond(worker_t *wk, const ivset *T, int side, size_t ig, double *e) {
  engine_t *E = wk->E;
  double g = E->s[ig];
  int refine = 1;
  for (int it = 0; fabs(g - *e) > E->tol; ++it) {
    if (it == PROBE_MAX(E)) { wk->unconfirmed++; break; }
    double m = 0.5 * (*e + g), e2, u2[2];
    witness_t pw = {.ok = 0};
    int mem = probe_state(wk, m, T, &pw);
    if (mem < 0) return wk->status;
    if (!mem) break;
    *e = m;
    if (!refine) continue;
    int j2, ok = refine_state(wk, T, side, fmin(m, g), fmax(m, g), &E->box[4 * E->N],
                              &E->box[4 * ig], m, pw.u, pw.j, &e2, u2, &j2);
    if (ok < 0) return wk->status;
    /* a refinement that gets no further than tol beyond the probe is not tried again: the
     * probes go on alone (measured: the LIP with a point target, whose C_1 reaches down to
     * state 0 only as T grows without bound; each refinement cost about 2000 step maps and
     * stopped at the probe itself) */
    if (ok && (side ? e2 > m + E->tol : e2 < m - E->tol)) *e = e2;
    else refine = 0;
  }
  return 0;
}

#define PRE_STARTS 4 /* pieces per projection whose ends start a boundary refinement */
/* pre(T) as intervals from the grid membership, boundaries refined between grid states.
 * The result is joined with T (keep 1: C_n = C_{n-1} u pre) or intersected with it (keep 0:
 * the kernel), so a bracket that lies inside T (keep 1) or whose inside misses T (keep 0)
 * cannot change it by more than tol and is not refined. */
static int pre_intervals(engine_t *E, worker_t *wk, const ivset *T, point_out_t *outs,
                         int keep, ivset *out) {
  size_t N = E->N;
  out->n = 0;
  prob_t P = {.wk = wk, .nvar = 3, .ncon = E->m->def->ncon};
  for (size_t i = 0; i < N;) {
    if (outs[i].X[0].n == 0) { ++i; continue; }
    size_t i1 = i, i2 = i;
    while (i2 + 1 < N && outs[i2 + 1].X[0].n > 0) ++i2;
    double ends[2];
    for (int side = 0; side < 2; ++side) {
      size_t ie = side ? i2 : i1;
      int edge = side ? (ie == N - 1) : (ie == 0);
      ends[side] = E->s[ie];
      if (edge || !outs[ie].wit.ok) continue;
      /* starts: the witness and every confirmed end of both projections at state ie (a
       * start can stop at a local extreme of the state; measured on the LIP at grid 20:
       * C_6 stuck at C_5's end, 4.9e-2 short, from the witness alone) */
      const witness_t *wt = &outs[ie].wit;
      double cu[1 + 4 * PRE_STARTS][2];
      int cj[1 + 4 * PRE_STARTS], nc = 0;
      cu[nc][0] = wt->u[0]; cu[nc][1] = wt->u[1]; cj[nc++] = wt->j;
      for (int c = 0; c < 2; ++c)
        for (int k = 0; k < outs[ie].X[c].n && k < PRE_STARTS; ++k)
          for (int e = 0; e < 2; ++e) {
            cu[nc][0] = outs[ie].eu[c][4 * k + 2 * e];
            cu[nc][1] = outs[ie].eu[c][4 * k + 2 * e + 1];
            cj[nc++] = outs[ie].ej[c][2 * k + e];
          }
      size_t gin = 0;
      int probe = 0;
      for (;;) { /* bracket [s_ie, its outer neighbour], moved outward if the optimum is on it */
        size_t in = side ? ie + 1 : ie - 1;
        P.lb[0] = fmin(E->s[ie], E->s[in]);
        P.ub[0] = fmax(E->s[ie], E->s[in]);
        if (keep ? ivs_covers(T, P.lb[0], P.ub[0], E->tol)
                 : !ivs_meets_open(T, P.lb[0], P.ub[0], E->tol)) {
          ends[side] = E->s[ie];
          break;
        }
        gin = in;
        probe = 1;
        const double *b1 = &E->box[ie * 4], *b2 = &E->box[in * 4];
        for (int c = 0; c < 2; ++c) {
          double l1 = b1[2 * c], h1 = b1[2 * c + 1], l2 = b2[2 * c], h2 = b2[2 * c + 1];
          P.lb[1 + c] = (l2 <= h2) ? fmin(l1, l2) : l1;
          P.ub[1 + c] = (l2 <= h2) ? fmax(h1, h2) : h1;
        }
        double best[3] = {0.0, 0.0, 0.0};
        int have = 0, jb = cj[0];
        cand_t pool[NPOOL];
        int npool = 0;
        P.pool = pool; /* every start's points pooled, the most extreme one confirmed */
        P.npool = &npool;
        for (int q = 0; q < nc; ++q) {
          if (cj[q] < 0 || cj[q] >= T->n) continue;
          P.a = T->v[cj[q]].lo;
          P.b = T->v[cj[q]].hi;
          P.j = cj[q];
          double start[3] = {E->s[ie], cu[q][0], cu[q][1]}, b3[3];
          /* second start: the same controls just inside the far end of the bracket */
          double far[3] = {side ? P.ub[0] - 0.5 * E->tol : P.lb[0] + 0.5 * E->tol, start[1], start[2]};
          const double *starts[2] = {start, far};
          int dup = 0; /* piece ends often repeat the witness */
          for (int r = 0; r < q && !dup; ++r)
            dup = cj[r] == cj[q] && cu[r][0] == cu[q][0] && cu[r][1] == cu[q][1];
          if (dup) continue;
          P.slsqp_only = q > 0; /* the extra starts: SLSQP only, fewer evaluations */
          int ok = solve_endpoint(&P, 0, side, starts, 2, b3);
          P.slsqp_only = 0;
          if (ok < 0) { P.pool = NULL; return wk->status; }
        }
        P.pool = NULL;
        P.npool = NULL;
        have = cand_pick(&P, pool, &npool, 0, side ? -1.0 : 1.0, best);
        if (have < 0) return wk->status;
        if (have) jb = P.j;
        if (!have) wk->unconfirmed++;
        ends[side] = have ? best[0] : E->s[ie];
        if (!have || fabs(best[0] - E->s[in]) > 1e-3 * E->tol || in == 0 || in == N - 1) break;
        ie = in;
        nc = 1; /* go on from the best point */
        cu[0][0] = best[1]; cu[0][1] = best[2]; cj[0] = jb;
      }
      if (probe && probe_beyond(wk, T, side, gin, &ends[side])) return wk->status;
    }
    if (ivs_push(out, ends[0], ends[1])) return fail_w(wk, SR_ENOMEM);
    i = i2 + 1;
  }
  if (!keep) return 0;
  /* Next to an end of T, outside it (10 tol away), where neither grid state around is in
   * pre(T): that state is probed, and from its witness the piece of pre(T) there is refined
   * out to the grid state beyond (a piece of C_n thinner than the grid; measured: C_1 = {0.3}
   * at N = 2, and C_1 = {0} for the LIP with t_min = 5, whose C_1 is [0, e^-5], at N = 60;
   * the LIP at rest is in C_1 only with X = 0, outside the shrunk box). */
  ivset extra = {0}, merged = {0};
  double dl = 10.0 * E->tol;
  for (int k = 0; k < T->n && !wk->status; ++k)
    for (int sd = 0; sd < 2; ++sd) {
      double v = sd ? T->v[k].hi + dl : T->v[k].lo - dl;
      if (!(v > E->s[0] && v < E->s[N - 1]) || ivs_contains(T, v)) continue;
      size_t a = 0;
      while (a + 2 < N && E->s[a + 1] <= v) ++a;
      if (outs[a].X[0].n > 0 || outs[a + 1].X[0].n > 0) continue;
      witness_t pw = {.ok = 0};
      int mem = probe_state(wk, v, T, &pw);
      if (mem < 0) break;
      if (!mem) continue;
      double lim[2] = {v, v}, bx[4], e2, u2[2];
      memcpy(bx, &E->box[4 * N], sizeof bx); /* the probe's box, before the slot is reused */
      size_t g = sd ? a + 1 : a;
      int j2, ok = refine_state(wk, T, sd, fmin(v, E->s[g]), fmax(v, E->s[g]), bx, &E->box[4 * g],
                                v, pw.u, pw.j, &e2, u2, &j2);
      if (ok < 0) break;
      if (ok && (sd ? e2 > v : e2 < v)) lim[sd] = e2;
      if (probe_beyond(wk, T, sd, g, &lim[sd])) break;
      lim[!sd] = sd ? T->v[k].hi : T->v[k].lo; /* joined with T */
      ivset one = {0};
      if (ivs_push(&one, lim[0], lim[1]) || ivs_union(&extra, &one, &merged) || ivs_copy(&merged, &extra)) {
        ivs_free(&one);
        fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory"));
        break;
      }
      ivs_free(&one);
    }
  int st = wk->status;
  if (!st && extra.n && (ivs_union(out, &extra, &merged) || ivs_copy(&merged, out)))
    st = fail_w(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  ivs_free(&extra);
  ivs_free(&merged);
  return st;
}

/* The scan only brackets pieces; every endpoint is refined and confirmed with the model's
 * own tolerances (and the box comes from them too), so the scan may integrate more loosely:
 * rtol 1e-7 takes about 3x fewer CVODE steps than the default 1e-13. Measured on the paper's
 * Fig. 2 + 3 at N = 100: the same regions (every extended interval within 1e-8 of the closed
 * form) at rtol 1e-9, 1e-7 and 1e-6; Fig. 3 6.5 -> 5.2 s from 1e-9 to 1e-7. */
static void init_scan_model(engine_t *E) {
  E->scan_m = *E->m;
  E->scan_m.tol.rtol = fmax(E->m->tol.rtol, 1e-7);
  E->scan_m.tol.atol = fmax(E->m->tol.atol, 1e-9);
}

static int check_opts(const sr_model *m, const double *target, size_t nt, const sr_region_opts *o,
                      char *msg) {
  if (m->def->nq != 1 || m->def->nu != 2) {
    snprintf(msg, SR_MSG, "the region engine needs a 1-D state and 2 controls; model '%s' has "
             "%d and %d", m->def->name, m->def->nq, m->def->nu);
    return SR_EINVAL;
  }
  if (o->grid < 2 || o->grid > 1000000) {
    snprintf(msg, SR_MSG, "grid must be in [2, 1000000], got %zu", o->grid);
    return SR_EINVAL;
  }
  if (sr_check_finite_range("state_lo", o->state_lo, -1e6, 1e6, 0, 0, msg) ||
      sr_check_finite_range("state_hi", o->state_hi, o->state_lo, 1e6, 1, 0, msg))
    return SR_EINVAL;
  if (m->def->margin_landing) { /* landing sets must lie in q1 >= 0 (sr_model.h) */
    if (o->state_lo < 0.0) {
      snprintf(msg, SR_MSG, "state_lo must be >= 0 for model '%s' (its states are >= 0), got "
               "%.17g", m->def->name, o->state_lo);
      return SR_EINVAL;
    }
    for (size_t k = 0; target && k < 2 * nt; ++k)
      if (target[k] < 0.0) {
        snprintf(msg, SR_MSG, "target values must be >= 0 for model '%s' (its states are "
                 ">= 0), got %.17g", m->def->name, target[k]);
        return SR_EINVAL;
      }
  }
  if (o->max_steps < 1 || o->max_steps > 1000) {
    snprintf(msg, SR_MSG, "max_steps must be in [1, 1000], got %d", o->max_steps);
    return SR_EINVAL;
  }
  if (sr_check_finite_range("tol", o->tol, 1e-11, 1e-2, 0, 0, msg)) return SR_EINVAL;
  if (o->threads < 1 || o->threads > 256) {
    snprintf(msg, SR_MSG, "threads must be in [1, 256], got %d", o->threads);
    return SR_EINVAL;
  }
  for (int c = 0; c < 2; ++c)
    if (o->scan[c] < 3 || o->scan[c] > 1000) {
      snprintf(msg, SR_MSG, "scan[%d] must be in [3, 1000], got %d", c, o->scan[c]);
      return SR_EINVAL;
    }
  if ((double)o->grid * o->scan[0] * o->scan[1] > MAX_SCAN_CELLS) {
    snprintf(msg, SR_MSG, "grid * scan[0] * scan[1] must be <= %.0f (memory), got %.0f",
             MAX_SCAN_CELLS, (double)o->grid * o->scan[0] * o->scan[1]);
    return SR_EINVAL;
  }
  if (o->path < 0 || o->path > 1) {
    snprintf(msg, SR_MSG, "path must be 0 (structured where the model has it) or 1 (generic), "
             "got %d", o->path);
    return SR_EINVAL;
  }
  if (o->kernel && (o->kernel_max_steps < 1 || o->kernel_max_steps > 1000)) {
    snprintf(msg, SR_MSG, "kernel_max_steps must be in [1, 1000], got %d", o->kernel_max_steps);
    return SR_EINVAL;
  }
  if (nt < 1 || nt > 10000 || !target) {
    snprintf(msg, SR_MSG, "the target needs 1 to 10000 intervals, got %zu", nt);
    return SR_EINVAL;
  }
  for (size_t k = 0; k < nt; ++k) {
    double a = target[2 * k], b = target[2 * k + 1];
    if (!isfinite(a) || !isfinite(b) || a > b || a < o->state_lo || b > o->state_hi) {
      snprintf(msg, SR_MSG, "target interval %zu must be finite with lo <= hi inside the state "
               "interval [%.17g, %.17g], got [%.17g, %.17g]", k, o->state_lo, o->state_hi, a, b);
      return SR_EINVAL;
    }
  }
  return SR_OK;
}

static int sort_target(const double *t, size_t nt, ivset *T) {
  iv_t *v = malloc(sizeof(iv_t) * nt);
  if (!v) return -1;
  for (size_t k = 0; k < nt; ++k) { v[k].lo = t[2 * k]; v[k].hi = t[2 * k + 1]; }
  for (size_t a = 1; a < nt; ++a) /* insertion sort: targets are short lists */
    for (size_t b = a; b > 0 && v[b].lo < v[b - 1].lo; --b) { iv_t x = v[b]; v[b] = v[b - 1]; v[b - 1] = x; }
  T->n = 0;
  for (size_t k = 0; k < nt; ++k)
    if (ivs_push(T, v[k].lo, v[k].hi)) { free(v); return -1; }
  free(v);
  return 0;
}

/* Build with -DSR_PROFILE_STAGES to print each stage's time and step maps to stderr. */
#ifdef SR_PROFILE_STAGES
#include <time.h>
static double prof_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}
#define PROF(n, name, stmt)                                                                 \
  do {                                                                                      \
    double t0_ = prof_now();                                                                \
    long e0_ = R->evals;                                                                    \
    stmt;                                                                                   \
    fprintf(stderr, "step %d %-8s %8.3f s %8ld maps\n", n, name, prof_now() - t0_,          \
            R->evals - e0_);                                                                \
  } while (0)
#else
#define PROF(n, name, stmt) stmt
#endif

int sr_regions_compute(const sr_model *m, const double *target, size_t ntarget,
                       const sr_region_opts *opts, sr_progress *prog, sr_regions **out) {
  char msg[SR_MSG];
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  sr_region_opts o;
  if (opts) o = *opts; else sr_region_opts_default(&o);
  if (check_opts(m, target, ntarget, &o, msg)) return sr_set_error(SR_EINVAL, "%s", msg);

  engine_t E = {.m = m, .o = &o, .prog = prog, .N = o.grid, .M0 = o.scan[0], .M1 = o.scan[1],
                .tol = o.tol, .ctol = fmax(0.1 * o.tol, 1e-11), .fixed_c = -1};
  init_scan_model(&E);
  /* per-state arrays hold one more state: the probe slot (probe_state) */
  size_t N = o.grid, cells = (N + 1) * (size_t)E.M0 * E.M1;
  sr_regions *R = calloc(1, sizeof *R);
  E.s = malloc(sizeof(double) * (N + 1));
  E.box = malloc(sizeof(double) * 4 * (N + 1));
  E.viable = malloc(cells);
  E.q1 = malloc(sizeof(double) * cells);
  point_out_t *outs = calloc(N, sizeof *outs), *pouts = calloc(N, sizeof *pouts);
  ivset pre = {0}, next = {0}, D = {0};
  int status = SR_OK;
  if (!R || !E.s || !E.box || !E.viable || !E.q1 || !outs || !pouts) {
    status = sr_set_error(SR_ENOMEM, "out of memory for a grid of %zu states", N);
    goto done;
  }
  R->N = N;
  R->M[0] = E.M0;
  R->M[1] = E.M1;
  for (size_t i = 0; i < N; ++i)
    E.s[i] = i + 1 == N ? o.state_hi : o.state_lo + (o.state_hi - o.state_lo) * (double)i / (double)(N - 1);
  R->s = E.s;
  E.s = NULL;
  E.s = R->s;
  R->conv[0] = R->conv[1] = R->conv[2] = -1;
  R->kernel_iters = -1;
  R->C = calloc((size_t)o.max_steps + 1, sizeof(ivset));
  R->ext = calloc((size_t)o.max_steps * 2 * N, sizeof(ivset));
  R->min_steps = malloc(sizeof(int32_t) * N);
  if (!R->C || !R->ext || !R->min_steps || sort_target(target, ntarget, &R->C[0])) {
    status = sr_set_error(SR_ENOMEM, "out of memory");
    goto done;
  }
  if (prog) { prog->stage = 0; prog->step = 0; prog->evals = 0; }
  if ((status = se_init(&E))) goto done;
  PROF(0, "scan", status = run_grid(&E, 0, NULL, NULL, 0, &R->evals, &R->endpoints, &R->unconfirmed));
  if (status) goto done;

  worker_t wk = {.E = &E};
  if ((status = sr_work_create(m, &wk.w))) goto done;
  if (!(wk.cache = malloc(sizeof(double) * (size_t)(E.cg.n + 1)))) {
    sr_work_free(wk.w);
    sr_work_free(wk.ws);
    status = sr_set_error(SR_ENOMEM, "out of memory");
    goto done;
  }
  wk.cache[0] = NAN;
  R->nsteps = 0;
  for (int n = 1; n <= o.max_steps; ++n) {
    if (prog) { prog->stage = 1; prog->step = n; }
    const ivset *Tn = &R->C[n - 1], *Tp = n >= 2 ? &R->C[n - 2] : NULL;
    /* Controls that land in C_{n-1} land in C_{n-2} (the previous step's result, joined in
     * below) or in the new part D of C_{n-1}. A state whose scan meets nothing of D keeps
     * the previous result; the others are projected onto C_{n-1} whole (onto D alone, a
     * new part thinner than the scan resolves is missed: measured 7.6e-3 short in p at
     * theta0 = 0.966, x_max = 0.6, target 0.5, N = 30), and an end that falls inside the
     * previous step's confirmed pieces is not confirmed again. */
    if (Tp && ivs_new_part(Tn, Tp, &D)) { status = sr_set_error(SR_ENOMEM, "out of memory"); break; }
    status = se_target(&E, Tn);
    E.cover = Tp ? &R->ext[(size_t)(n - 2) * 2 * N] : NULL;
    E.dnew = Tp ? &D : NULL;
    if (!status) PROF(n, "project", status = run_grid(&E, 1, Tn, outs, 1, &R->evals, &R->endpoints, &R->unconfirmed));
    E.cover = NULL;
    E.dnew = NULL;
    for (size_t i = 0; !status && Tp && i < N; ++i)
      if (po_union_prev(&outs[i], &pouts[i], Tp, Tn)) status = sr_set_error(SR_ENOMEM, "out of memory");
    if (!status)
      PROF(n, "repair", status = repair_grid(&E, Tn, outs, 1, n >= 2 ? &R->ext[(size_t)(n - 2) * 2 * N] : NULL,
                           n >= 2 ? pouts : NULL, &R->evals, &R->endpoints, &R->unconfirmed));
    for (size_t i = 0; !status && i < N; ++i)
      if (po_copy(&outs[i], &pouts[i])) status = sr_set_error(SR_ENOMEM, "out of memory");
    if (status) break;
    R->nsteps = n;
    for (size_t i = 0; i < N; ++i)
      for (int c = 0; c < 2; ++c)
        if (ivs_copy(&outs[i].X[c], &R->ext[(size_t)(n - 1) * 2 * N + c * N + i])) {
          status = sr_set_error(SR_ENOMEM, "out of memory");
          break;
        }
    if (status) break;
    PROF(n, "pre", status = pre_intervals(&E, &wk, Tn, outs, 1, &pre));
    if (status) { status = sr_set_error(status, "%s", wk.msg); break; }
    if (ivs_union(&R->C[n - 1], &pre, &R->C[n])) { status = sr_set_error(SR_ENOMEM, "out of memory"); break; }
    if (ivs_close(&R->C[n], &R->C[n - 1], o.tol)) {
      /* C_n = C_{n-1}: C converged at n-1, and the extended regions at n+1 equal those at n */
      R->conv[0] = n - 1;
      for (int c = 0; c < 2; ++c) {
        int same = n >= 2;
        for (size_t i = 0; i < N && same; ++i)
          same = ivs_close(&R->ext[(size_t)(n - 1) * 2 * N + c * N + i],
                           &R->ext[(size_t)(n - 2) * 2 * N + c * N + i], o.tol);
        R->conv[1 + c] = same ? n - 1 : n;
      }
      break;
    }
  }
  R->evals += wk.evals;
  R->endpoints += wk.endpoints;
  R->unconfirmed += wk.unconfirmed;
  if (status) {
    sr_work_free(wk.w);
    sr_work_free(wk.ws);
    free(wk.cache);
    goto done;
  }
  for (size_t i = 0; i < N; ++i) {
    R->min_steps[i] = -1;
    for (int n = 0; n <= R->nsteps; ++n)
      if (ivs_contains(&R->C[n], R->s[i])) { R->min_steps[i] = n; break; }
  }
  if (o.kernel) { /* K_0 = the state interval; K_n = K_{n-1} n pre(K_{n-1}) */
    ivset K = {0};
    if (ivs_push(&K, o.state_lo, o.state_hi)) status = sr_set_error(SR_ENOMEM, "out of memory");
    for (int n = 1; n <= o.kernel_max_steps && !status; ++n) {
      if (prog) { prog->stage = 2; prog->step = n; }
      status = se_target(&E, &K);
      if (!status) PROF(n, "K member", status = run_grid(&E, 4, &K, outs, 0, &R->evals, &R->endpoints, &R->unconfirmed));
      if (status) break;
      wk.evals = wk.endpoints = wk.unconfirmed = 0;
      PROF(n, "K pre", status = pre_intervals(&E, &wk, &K, outs, 0, &pre));
      if (status) { status = sr_set_error(status, "%s", wk.msg); break; }
      R->evals += wk.evals;
      R->endpoints += wk.endpoints;
      R->unconfirmed += wk.unconfirmed;
      if (ivs_intersect(&K, &pre, &next)) { status = sr_set_error(SR_ENOMEM, "out of memory"); break; }
      int same = ivs_close(&K, &next, o.tol);
      ivs_copy(&next, &K);
      if (same) { R->kernel_iters = n; break; }
    }
    R->kernel = K;
  }
  sr_work_free(wk.w);
  sr_work_free(wk.ws);
  free(wk.cache);

done:
  for (size_t i = 0; outs && i < N; ++i) po_free(&outs[i]);
  for (size_t i = 0; pouts && i < N; ++i) po_free(&pouts[i]);
  free(outs);
  free(pouts);
  free(E.box);
  free(E.viable);
  free(E.q1);
  se_free(&E);
  ivs_free(&pre);
  ivs_free(&next);
  ivs_free(&D);
  if (status) { sr_regions_free(R); return status; }
  *out = R;
  return SR_OK;
}

/* ---------------------------------------------------------------- queries */
int sr_regions_steps(const sr_regions *r, int *nsteps) {
  if (!r || !nsteps) return sr_set_error(SR_EINVAL, "regions and nsteps must not be NULL");
  *nsteps = r->nsteps;
  return SR_OK;
}

int sr_regions_grid(const sr_regions *r, const double **s, size_t *n) {
  if (!r || !s || !n) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  *s = r->s;
  *n = r->N;
  return SR_OK;
}

int sr_regions_C(const sr_regions *r, int n, const double **iv, size_t *count) {
  if (!r || !iv || !count) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  if (n < 0 || n > r->nsteps)
    return sr_set_error(SR_EINVAL, "n must be in [0, %d], got %d", r->nsteps, n);
  *iv = (const double *)r->C[n].v;
  *count = (size_t)r->C[n].n;
  return SR_OK;
}

int sr_regions_extended(const sr_regions *r, int n, int c, size_t i, const double **iv,
                        size_t *count) {
  if (!r || !iv || !count) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  if (n < 1 || n > r->nsteps)
    return sr_set_error(SR_EINVAL, "n must be in [1, %d], got %d", r->nsteps, n);
  if (c < 0 || c > 1) return sr_set_error(SR_EINVAL, "control must be 0 or 1, got %d", c);
  if (i >= r->N) return sr_set_error(SR_EINVAL, "grid index must be < %zu, got %zu", r->N, i);
  const ivset *s = &r->ext[(size_t)(n - 1) * 2 * r->N + (size_t)c * r->N + i];
  *iv = (const double *)s->v;
  *count = (size_t)s->n;
  return SR_OK;
}

int sr_regions_converged(const sr_regions *r, int converged[3]) {
  if (!r || !converged) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  memcpy(converged, r->conv, sizeof r->conv);
  return SR_OK;
}

int sr_regions_min_steps(const sr_regions *r, const int32_t **ms) {
  if (!r || !ms) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  *ms = r->min_steps;
  return SR_OK;
}

int sr_regions_kernel(const sr_regions *r, const double **iv, size_t *count, int *iterations) {
  if (!r || !iv || !count || !iterations) return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  *iv = (const double *)r->kernel.v;
  *count = (size_t)r->kernel.n;
  *iterations = r->kernel_iters;
  return SR_OK;
}

int sr_regions_stats(const sr_regions *r, long *evals, long *endpoints, long *unconfirmed) {
  if (!r || !evals || !endpoints || !unconfirmed)
    return sr_set_error(SR_EINVAL, "arguments must not be NULL");
  *evals = r->evals;
  *endpoints = r->endpoints;
  *unconfirmed = r->unconfirmed;
  return SR_OK;
}

/* ---------------------------------------------------------------- controls at given states */
int sr_controls_compute(const sr_model *m, size_t n, const double *states, int fixed_control,
                        const double *fixed, const double *target, size_t ntarget,
                        const sr_region_opts *opts, sr_regions **out) {
  char msg[SR_MSG];
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (n < 1 || n > 10000000 || !states)
    return sr_set_error(SR_EINVAL, "states must hold 1 to 10000000 values, got %zu", n);
  if (fixed_control < -1 || fixed_control > 1 || (fixed_control >= 0 && !fixed))
    return sr_set_error(SR_EINVAL, "fixed_control must be -1 (none), 0 or 1 with values, got %d",
                        fixed_control);
  sr_region_opts o;
  if (opts) o = *opts; else sr_region_opts_default(&o);
  o.grid = n < 2 ? 2 : n; /* checked like a grid */
  if (check_opts(m, target, ntarget, &o, msg)) return sr_set_error(SR_EINVAL, "%s", msg);
  for (size_t i = 0; i < n; ++i) {
    if (!isfinite(states[i]))
      return sr_set_error(SR_EINVAL, "states[%zu] must be finite, got %.17g", i, states[i]);
    if (fixed_control >= 0 && !isfinite(fixed[i]))
      return sr_set_error(SR_EINVAL, "fixed[%zu] must be finite, got %.17g", i, fixed[i]);
  }
  engine_t E = {.m = m, .o = &o, .N = n, .M0 = o.scan[0], .M1 = o.scan[1], .tol = o.tol,
                .ctol = fmax(0.1 * o.tol, 1e-11), .fixed_c = fixed_control, .fixed = fixed};
  init_scan_model(&E);
  if (fixed_control == 0) E.M0 = 1;
  if (fixed_control == 1) E.M1 = 1;
  size_t cells = n * (size_t)E.M0 * E.M1;
  sr_regions *R = calloc(1, sizeof *R);
  double *s = malloc(sizeof(double) * n);
  E.box = malloc(sizeof(double) * 4 * n);
  E.viable = malloc(cells);
  E.q1 = malloc(sizeof(double) * cells);
  point_out_t *outs = calloc(n, sizeof *outs);
  int status = SR_OK;
  if (R) {
    R->N = n;
    R->s = s;
    R->nsteps = 1;
    R->conv[0] = R->conv[1] = R->conv[2] = -1;
    R->kernel_iters = -1;
    R->C = calloc(2, sizeof(ivset));
    R->ext = calloc(2 * n, sizeof(ivset));
    R->min_steps = calloc(n, sizeof(int32_t));
  }
  if (!R || !s || !E.box || !E.viable || !E.q1 || !outs || !R->C || !R->ext || !R->min_steps ||
      sort_target(target, ntarget, &R->C[0])) {
    status = sr_set_error(SR_ENOMEM, "out of memory for %zu states", n);
    goto done;
  }
  memcpy(s, states, sizeof(double) * n);
  E.s = s;
  status = se_init(&E);
  if (!status) status = run_grid(&E, 0, NULL, NULL, 0, &R->evals, &R->endpoints, &R->unconfirmed);
  if (!status) status = se_target(&E, &R->C[0]);
  if (!status)
    status = run_grid(&E, 1, &R->C[0], outs, 1, &R->evals, &R->endpoints, &R->unconfirmed);
  for (size_t i = 0; !status && i < n; ++i)
    for (int c = 0; c < 2; ++c)
      if (ivs_copy(&outs[i].X[c], &R->ext[c * n + i])) status = sr_set_error(SR_ENOMEM, "out of memory");
done:
  for (size_t i = 0; outs && i < n; ++i) po_free(&outs[i]);
  free(outs);
  se_free(&E);
  free(E.box);
  free(E.viable);
  free(E.q1);
  if (status) {
    if (R) sr_regions_free(R); else free(s);
    return status;
  }
  *out = R;
  return SR_OK;
}
