/* The endpoint problem: the extreme of one variable (a control, or the state) over the
 * feasible set of a step that lands in one target interval, solved by NLopt and confirmed by
 * the step map. */
#include <math.h>
#include <nlopt.h>
#include <string.h>

#include "sr_endpoint.h"
#include "sr_structpath.h"

static double sq(double q) {
  return q * fabs(q);
}

/* Below speeds of 0.05 the landing and the finite differences scale with the step's speeds
 * L: the state's, the target end's and the step length's (control 0 of the models, a length
 * per unit time in these units): r = min(1, L / 0.05) (docs/regions.md, "Rules": "The landing
 * at small speeds"). */
#define SRE_SMALL_SPEED 0.05
static double speed_ratio(double L) {
  return fmin(1.0, L / SRE_SMALL_SPEED);
}

/* The landing pair's scale for the target end e, Ls the larger of the state and the step
 * length: q|q| - e|e| is a difference of kinetic energies, about L^2 in size, so it is held
 * to ctol r^2 (ctol above speeds of 0.05, as q|q| itself), the same relative accuracy at any
 * scale, but not below what the step map resolves: q|q| is off by about 2 L atol. */
static double land_scale_of(const sr_model *m, double ctol, double e, double Ls) {
  double L = fmax(fabs(e), Ls), r = speed_ratio(L);
  return fmin(1.0, fmax(r * r, fmax(200.0 * L * m->tol.atol / ctol, 1e-12)));
}
static double land_scale(const engine_t *E, double e, double Ls) {
  return land_scale_of(E->m, E->ctol, e, Ls);
}

void sre_step_values(const sr_model *m, double ctol, double s, double x, double q1,
                     const double *mg, double a, double b, double *c) {
  const unsigned char *box = m->def->margin_box;
  const unsigned char *land = m->def->margin_landing;
  int ncon = m->def->ncon;
  for (int k = 0; k < ncon; ++k)
    c[k] = ((box && box[k]) || (land && land[k])) ? -1.0 : -sre_clampm(mg[k]);
  /* landing in [a, b] through the monotone q|q|: the same set, smoother near q = 0 */
  double L = fmax(fabs(s), fabs(x));
  c[ncon] = (sq(a) - sq(q1)) / land_scale_of(m, ctol, a, L);
  c[ncon + 1] = (sq(q1) - sq(b)) / land_scale_of(m, ctol, b, L);
}

/* The constraint vector of a step map's result (q1, margins mg) from state s with step length
 * x, as below. */
static void map_values(const prob_t *P, double s, double x, double q1, const double *mg,
                       double *c) {
  sre_step_values(P->wk->E->m, P->wk->E->ctol, s, x, q1, mg, P->a, P->b, c);
}

/* Constraint vector at vars in NLopt's c <= 0 form: -margins, then the landing pair. With
 * full = 0 the structured path answers when it can: the landing pair then compares the
 * post-impact rate with the backward curves from a and b (2 rate (R - rate): to first order
 * the same values as q|q| below). */
static int prob_values_at(prob_t *P, const double *v, double *c, int full, int pk) {
  double s = P->nvar == 3 ? v[0] : P->s;
  const double *u = P->nvar == 3 ? v + 1 : v;
  double q1, mg[SR_MAX_CON];
  const unsigned char *box = P->wk->E->m->def->margin_box;
  const unsigned char *land = P->wk->E->m->def->margin_landing;
  if (!full && P->nvar == 2) {
    sr_se_out o = {.landed = 0};
    int st = sre_eval_se(P->wk, s, u[0], u[1], 0, &o);
    if (st < 0) {
      P->err = 1;
      return -1;
    }
    double Ra = NAN, Rb = NAN;
    if (st == 0 && o.landed) sre_target_rates(P->wk, P->a, P->b, o.config, &Ra, &Rb);
    if (st == 0 && (!o.landed || (!isnan(Ra) && !isnan(Rb)))) {
      for (int k = 0; k < P->ncon; ++k)
        c[k] = ((box && box[k]) || (land && land[k])) ? -1.0 : -sre_clampm(o.mg[k]);
      double L = fmax(fabs(s), fabs(u[0]));
      double wa = land_scale(P->wk->E, P->a, L), wb = land_scale(P->wk->E, P->b, L);
      if (o.landed) {
        c[P->ncon] = 2.0 * o.rate * (Ra - o.rate) / wa;
        c[P->ncon + 1] = 2.0 * o.rate * (o.rate - Rb) / wb;
      } else {
        c[P->ncon] = (sq(P->a) - sq(o.q1)) / wa;
        c[P->ncon + 1] = (sq(o.q1) - sq(P->b)) / wb;
      }
      return 0;
    }
  }
  int32_t f;
  if (sre_eval_full(P->wk, pk, s, u[0], u[1], &q1, mg, &f)) {
    P->err = 1;
    return -1;
  }
  map_values(P, s, u[0], q1, mg, c);
  return 0;
}

/* pk: what asks (SRE_PK_*): a search's evaluation, or its finite difference along a variable */
static int prob_values(prob_t *P, const double *v, double *c, int pk) {
  int st = prob_values_at(P, v, c, 0, pk);
  if (!st) P->land_max = fmax(P->land_max, fmax(c[P->ncon], c[P->ncon + 1]));
  return st;
}

/* Whether v is the point of the kept values P->c (within one sre_solve_endpoint call). */
static int prob_kept(const prob_t *P, const double *v) {
  int same = P->have;
  for (int j = 0; j < P->nvar && same; ++j) same = P->last[j] == v[j];
  return same;
}

/* prob_values at v, kept in P: an evaluation at the same point again (NLopt's first call at
 * a start just checked, its answer checked after it returns) gives the same bits without a
 * second step map. */
static int prob_values_kept(prob_t *P, const double *v) {
  if (prob_kept(P, v)) return 0;
  long fc = P->wk->full_calls;
  P->have = 0;
  if (prob_values(P, v, P->c, SRE_PK_SEARCH)) return -1;
  memcpy(P->last, v, sizeof(double) * P->nvar);
  P->have = 1;
  P->have_grad = 0;
  P->last_full = P->wk->full_calls != fc;
  if (P->trk_on && (!P->trk_have || P->trk_sign * v[P->trk_j] < P->trk_sign * P->trk_v[P->trk_j])) {
    int ok = 1;
    for (int k = 0; k < P->ncon + 2 && ok; ++k) ok = P->c[k] <= P->wk->E->ctol;
    if (ok) {
      memcpy(P->trk_v, v, sizeof(double) * P->nvar);
      P->trk_have = 1;
    }
  }
  return 0;
}

void sre_prob_take_evals(prob_t *P, const prob_t *Q) {
  P->a = Q->a;
  P->b = Q->b;
  P->j = Q->j;
  memcpy(P->last, Q->last, sizeof P->last);
  P->have = Q->have;
  P->have_grad = 0; /* the difference steps depend on the bounds */
  P->last_full = Q->last_full;
  memcpy(P->c, Q->c, sizeof P->c);
  P->err = Q->err;
  P->land_max = fmax(P->land_max, Q->land_max);
  P->trk_on = Q->trk_on;
  P->trk_have = Q->trk_have;
  P->trk_j = Q->trk_j;
  P->trk_sign = Q->trk_sign;
  memcpy(P->trk_v, Q->trk_v, sizeof P->trk_v);
}

static int prob_eval(prob_t *P, const double *v, int grad) {
  if (prob_values_kept(P, v)) return -1;
  if (grad && !P->have_grad) {
    int m = P->ncon + 2;
    double vv[3], cc[SR_MAX_CON + 2];
    double sv = P->nvar == 3 ? v[0] : P->s, xv = P->nvar == 3 ? v[1] : v[0];
    double r = speed_ratio(fmax(fmax(fabs(P->a), fabs(P->b)), fmax(fabs(sv), fabs(xv))));
    for (int j = 0; j < P->nvar; ++j) {
      memcpy(vv, v, sizeof(double) * P->nvar);
      double h = 1e-6 * fmax(fmax(r, 1e-6), fabs(v[j]));
      if (vv[j] + h > P->ub[j]) h = -h;
      if (vv[j] + h < P->lb[j] || P->lb[j] == P->ub[j]) { /* a fixed variable */
        for (int k = 0; k < m; ++k) P->g[k * 3 + j] = 0.0;
        continue;
      }
      vv[j] += h;
      int jc = P->nvar == 3 ? j - 1 : j; /* the control, or -1 for the state (nvar 3) */
      if (prob_values(P, vv, cc, jc < 0 ? SRE_PK_DIFFS : (jc ? SRE_PK_DIFF1 : SRE_PK_DIFF0)))
        return -1;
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
  if (prob_eval(P, x, grad != NULL)) {
    res[0] = 1e3;
    return;
  }
  res[0] = -P->c[P->ncon]; /* q1 - a */
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = -P->g[P->ncon * 3 + j];
}

typedef struct {
  int j;
  double sign;
} obj_t;
static double nl_obj(unsigned n, const double *x, double *grad, void *d) {
  const obj_t *o = d;
  if (grad) {
    for (unsigned j = 0; j < n; ++j) grad[j] = 0.0;
    grad[o->j] = o->sign;
  }
  return o->sign * x[o->j];
}

/* Whether v is feasible to ctol (every constraint within it); the constraint values go to
 * cout when it is given (for bound_or_active, without a second evaluation). With full = 0 the
 * structured path may answer (*se = 1 then, when se is given; a search's evaluation);
 * full = 1: the step map (a confirmation). */
static int prob_check(prob_t *P, const double *v, double ctol, double *cout, int full, int *se) {
  double cl[SR_MAX_CON + 2], *c = cout ? cout : cl;
  if (full) {
    long fc = P->wk->full_calls;
    if (prob_values_at(P, v, c, 1, SRE_PK_CONFIRM)) return 0;
    if (se) *se = P->wk->full_calls == fc;
  } else {
    if (prob_values_kept(P, v)) return 0;
    memcpy(c, P->c, sizeof(double) * (P->ncon + 2));
    if (se) *se = !P->last_full;
  }
  for (int k = 0; k < P->ncon + 2; ++k)
    if (c[k] > ctol) return 0;
  return 1;
}

static int prob_confirm(prob_t *P, const double *v, double ctol, double *cout) {
  return prob_check(P, v, ctol, cout, 1, NULL);
}

int sre_prob_confirm(prob_t *P, const double *v, double ctol) {
  return prob_confirm(P, v, ctol, NULL);
}

/* Whether variable jobj is at a bound or some constraint is (within 1e-10) active at v, given
 * its constraint values c: a point where neither holds cannot be the extreme of a linear
 * objective (docs/regions.md, "Rules": "Active within 1e-10"). */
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

/* NLopt's feasibility tolerance: it returns the most extreme point within it, an overshoot of
 * the constraints: ctol / 100 at a fixed state, ctol / 10 with the state a variable
 * (docs/regions.md, "Rules": "NLopt's feasibility tolerance") */
static double nlopt_ctol(const prob_t *P) {
  return sr_region_search_ctol(P->wk->E->tol, P->nvar == 3); /* the state a variable: nvar 3 */
}

/* From w, feasible to ctol but not to NLopt's tolerance ct, a step back in variable jobj
 * (against the objective, direction sign) on the linearisation of the constraints beyond
 * ct, twice at most, by no more than 0.1 tol in all: 1 with w feasible to ct, 0 if that
 * fails, -1 on an error (docs/regions.md, "Rules": "Back inside after a zigzag"). */
static int back_inside(prob_t *P, int jobj, double sign, double ct, double *w) {
  double most = 0.1 * P->wk->E->tol, moved = 0.0;
  for (int it = 0; it < 3; ++it) {
    if (prob_values_kept(P, w)) return -1;
    int beyond = 0;
    for (int k = 0; k < P->ncon + 2; ++k) beyond |= P->c[k] > ct;
    if (!beyond) return 1;
    if (it == 2) return 0;
    if (prob_eval(P, w, 1)) return -1;
    double t = 0.0;
    for (int k = 0; k < P->ncon + 2; ++k) {
      if (!(P->c[k] > ct)) continue;
      double r = P->g[k * 3 + jobj] * sign; /* rate of c_k along the step back */
      if (!(r < 0.0)) return 0;
      t = fmax(t, (P->c[k] + ct) / -r);
    }
    moved += t;
    if (!(moved <= most)) return 0;
    w[jobj] = fmin(fmax(w[jobj] + sign * t, P->lb[jobj]), P->ub[jobj]);
  }
  return 0;
}

static int run_nlopt(prob_t *P, nlopt_algorithm alg, const obj_t *obj, double *v, int maxeval) {
  nlopt_opt opt = nlopt_create(alg, P->nvar);
  if (!opt) return -1;
  nlopt_set_lower_bounds(opt, P->lb);
  nlopt_set_upper_bounds(opt, P->ub);
  nlopt_set_min_objective(opt, nl_obj, (void *)obj); /* read only (nl_obj) */
  double tolv[SR_MAX_CON + 2];
  double ct = nlopt_ctol(P);
  for (int k = 0; k < SR_MAX_CON + 2; ++k) tolv[k] = ct;
  int pair = P->a < P->b;
  nlopt_add_inequality_mconstraint(opt, P->ncon + (pair ? 2 : 0), nl_ineq, P, tolv);
  if (!pair) nlopt_add_equality_mconstraint(opt, 1, nl_eq, P, tolv);
  /* no ftol: a linear objective can stall at a bound while the landing is still violated */
  nlopt_set_xtol_abs1(opt, P->wk->E->tol * 0.01);
  nlopt_set_maxeval(opt, maxeval);
  for (int j = 0; j < P->nvar; ++j) v[j] = fmin(fmax(v[j], P->lb[j]), P->ub[j]);
  double f;
#ifdef SR_PROFILE_STAGES
  long e0 = P->wk->evals;
#endif
  nlopt_result res = nlopt_optimize(opt, v, &f);
  nlopt_destroy(opt);
#ifdef SR_PROFILE_STAGES
  int a = alg == NLOPT_LN_COBYLA;
  P->wk->prof.runs[a]++;
  P->wk->prof.run_maps[a] += P->wk->evals - e0;
#endif
  return res < 0 ? -1 : 0; /* failure, roundoff-limited, ...: the caller tries another way */
}

/* Candidates of sre_solve_endpoint: points feasible to ctol, by the step map (full) or by the
 * structured path (then confirmed by the step map before one is returned). */
#define NCAND 16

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

/* A point that a kept step map of the grid state at hand shows feasible for P, with
 * variable jobj at candidate v's or beyond it by at most NLopt's xtol (0.01 tol), the most
 * extreme such: 1 with it in best, else 0 (docs/regions.md, "Rules": "Kept step maps"). */
static int kept_point(const prob_t *P, const double *v, int jobj, double sign, double *best) {
  const worker_t *wk = P->wk;
  const maps_t *K = wk->maps;
  if (P->nvar != 2 || !K || memcmp(&P->s, &wk->maps_s, sizeof P->s)) return 0;
  int w = sre_map_stride(wk->E), kb = -1;
  double dx = sre_kept_window(wk->E), ctol = wk->E->ctol, c[SR_MAX_CON + 2];
  for (int k = 0; k < K->n; ++k) {
    const double *e = &K->v[(size_t)k * w];
    double out = sign * (v[jobj] - e[jobj]); /* how far e lies beyond v */
    if (!(out >= 0.0 && out <= dx) || e[0] < P->lb[0] || e[0] > P->ub[0] || e[1] < P->lb[1] ||
        e[1] > P->ub[1])
      continue;
    map_values(P, P->s, e[0], e[2], e + 4, c);
    int ok = 1;
    for (int q = 0; q < P->ncon + 2 && ok; ++q) ok = c[q] <= ctol;
    if (ok && (kb < 0 || sign * e[jobj] < sign * K->v[(size_t)kb * w + jobj])) kb = k;
  }
  if (kb < 0) return 0;
  memcpy(best, &K->v[(size_t)kb * w], sizeof(double) * 2);
  return 1;
}

/* The most extreme candidate that the step map confirms (each structured one is integrated
 * once): 1 with best, 0 if none, -1 on an error. Candidates that fail are dropped. */
int sre_cand_pick(prob_t *P, cand_t *cs, int *n, int jobj, double sign, double *best) {
  double ctol = P->wk->E->ctol;
  while (*n > 0) {
    int b = 0;
    for (int k = 1; k < *n; ++k)
      if (sign * cs[k].v[jobj] < sign * cs[b].v[jobj]) b = k;
    P->a = cs[b].a;
    P->b = cs[b].b;
    P->j = cs[b].j;
    if (P->cover && sr_ivs_contains(P->cover, cs[b].v[P->cover_v])) {
      memcpy(best, cs[b].v, sizeof(double) * P->nvar);
      return 1;
    }
    if (!cs[b].full && kept_point(P, cs[b].v, jobj, sign, best)) return 1;
    if (!cs[b].full) {
      int ok = prob_confirm(P, cs[b].v, ctol, NULL);
      if (P->err) return -1;
      if (!ok) {
        cs[b] = cs[--*n];
        continue;
      }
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
 * not (best is then starts[0]), -1 on a solver error. A search decides nothing: its caller
 * counts the endpoint it decides (sre_decided). */
static int solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts,
                          int nstarts, cand_pool_t *pool, double *best);

prob_t sre_prob_in_box(worker_t *wk, double s, const double *box, const ivset *T, int j,
                       int slsqp_only, const double *u0, double *st) {
  prob_t P = {.wk = wk,
              .nvar = 2,
              .s = s,
              .ncon = wk->E->m->def->ncon,
              .slsqp_only = slsqp_only,
              .a = T->v[j].lo,
              .b = T->v[j].hi,
              .j = j};
  for (int q = 0; q < 2; ++q) {
    P.lb[q] = box[2 * q];
    P.ub[q] = box[2 * q + 1];
    st[q] = fmin(fmax(u0[q], P.lb[q]), P.ub[q]);
  }
  return P;
}

int sre_prob_grad(prob_t *P, const double *v, double *c, double *g) {
  P->have = 0;
  if (prob_eval(P, v, 1)) return -1;
  memcpy(c, P->c, sizeof(double) * (P->ncon + 2));
  memcpy(g, P->g, sizeof(double) * 3 * (P->ncon + 2));
  return 0;
}

/* An end the secant method reached on slopes inherited from the state before only: a stale
 * slope could make it look converged short of the end, so the step tol beyond it (inside the
 * box) must not be feasible to NLopt's tolerance. 1 if so (the end stands), 0 if not (the
 * caller searches), -1 on an error. */
static int secant_end_beyond(prob_t *P, int jv, double dir, const double *end) {
  double w[3] = {end[0], end[1], 0.0};
  w[jv] += dir * P->wk->E->tol;
  if (!(w[jv] > P->lb[jv] && w[jv] < P->ub[jv])) return 1; /* beyond is off the box */
  int ok = prob_check(P, w, nlopt_ctol(P), NULL, 0, NULL);
  if (P->err) return -1;
  return !ok;
}

int sre_secant_end(prob_t *P, int jv, int side, int point, const double *start, const double *g0,
                   double *best, double *gv) {
  double xtol = 0.01 * P->wk->E->tol, ct = nlopt_ctol(P), v[3], dir = side ? 1.0 : -1.0;
  int m = P->ncon + 2, jf = jv ^ 1;
  if (P->nvar != 2 || P->lb[jf] != P->ub[jf] || !(P->lb[jv] < P->ub[jv])) return 0;
  memcpy(v, start, sizeof(double) * 2);
  v[jv] = fmin(fmax(v[jv], P->lb[jv]), P->ub[jv]);
  v[jf] = P->lb[jf];
  P->have = 0;
  if (prob_eval(P, v, !g0)) return -1;
  for (int k = 0; k < m; ++k) gv[k] = g0 ? g0[k] : P->g[3 * k + jv];
  double cp[SR_MAX_CON + 2], vp = v[jv];
  int measured = !g0; /* a slope measured at this state (g0: inherited from the state before) */
  for (int it = 0; it < 8; ++it) {
    /* the slopes from the last two points (secant) where the step was long enough to resolve
     * them, else the difference's */
    if (it > 0 && fabs(v[jv] - vp) > 1e3 * xtol) {
      for (int k = 0; k < m; ++k) gv[k] = (P->c[k] - cp[k]) / (v[jv] - vp);
      measured = 1;
    }
    /* the first root along the objective's direction of the constraints that hold it back
     * (the point target's landing: its root, either way), on the slopes gv */
    double t = INFINITY, need = -INFINITY;
    for (int k = 0; k < m; ++k) {
      if (point && k == m - 1) continue;
      double a = gv[k] * dir, r = a != 0.0 ? -P->c[k] / gv[k] * dir : 0.0; /* r: along dir */
      if (point && k == m - 2) {
        if (a == 0.0) return 0;
        t = fmin(t, r);
        need = fmax(need, r);
      } else if (a > 0.0)
        t = fmin(t, r);
      else if (a < 0.0)
        need = fmax(need, r);
      else if (P->c[k] > ct)
        return 0; /* violated and flat along the line */
    }
    if (!isfinite(t) || t < need - xtol) return 0; /* nothing holds it back, or no room */
    int feas = 1;
    for (int k = 0; k < m && feas; ++k) feas = P->c[k] <= ct;
    if (fabs(t) <= xtol && feas) { /* converged at v */
      memcpy(best, v, sizeof(double) * 2);
      return measured ? 1 : secant_end_beyond(P, jv, dir, best);
    }
    double w = v[jv] + dir * t;
    if (!(w > P->lb[jv] && w < P->ub[jv])) return 0; /* at the box edge: not this way */
    memcpy(cp, P->c, sizeof(double) * m);
    vp = v[jv];
    v[jv] = w;
    if (prob_values_kept(P, v)) return -1;
  }
  return 0;
}

int sre_solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts, int nstarts,
                       cand_pool_t *pool, double *best) {
  return solve_endpoint(P, jobj, maximize, starts, nstarts, pool, best);
}

/* ---- the rules of one search, each a function (docs/regions.md, "Rules") ---- */
/* Back inside after a zigzag: SLSQP can zigzag next to the optimum, its iterates within ctol
 * but just beyond its own tolerance, and stop with no better point than its start: the most
 * extreme of them (tracked while P->trk_on), stepped back inside on the linearisation (by at
 * most 0.1 tol), is its answer (*v, *rc = 0). -1 on an error. */
static int zigzag_back_inside(prob_t *P, const obj_t *obj, double *v, int *rc) {
  int jobj = obj->j;
  if (!(P->trk_have && obj->sign * P->trk_v[jobj] < obj->sign * v[jobj] - 1e-3 * P->wk->E->tol))
    return 0;
  double w[3];
  memcpy(w, P->trk_v, sizeof w);
  int bi = back_inside(P, jobj, obj->sign, nlopt_ctol(P), w);
  if (bi < 0) return -1;
  if (bi && obj->sign * w[jobj] < obj->sign * v[jobj]) {
    memcpy(v, w, sizeof w);
    *rc = 0;
  }
  return 0;
}

/* Restart while nothing is active: SLSQP can stop (XTOL_REACHED) short of the optimum after a
 * failed line search, and COBYLA after a few evaluations when its start has variables on
 * their bounds: a linear objective's optimum has an active constraint or bound, so a feasible
 * point v (constraints cv) with none active is restarted from with SLSQP (a few times, while
 * it improves). -1 on an error. */
static int restart_while_none_active(prob_t *P, const obj_t *obj, double *v, double *cv, int *se,
                                     int rc) {
  int jobj = obj->j;
  double ctol = P->wk->E->ctol;
  for (int r = 0; r < 4 && rc == 0 && !bound_or_active(P, v, cv, jobj); ++r) {
    double w[3], cw[SR_MAX_CON + 2];
    int se2 = 0;
    memcpy(w, v, sizeof w);
    int rc2 = run_nlopt(P, NLOPT_LD_SLSQP, obj, w, P->slsqp_only ? 50 : 200);
    if (P->err) return -1;
    if (rc2 || !prob_check(P, w, ctol, cw, 0, &se2) ||
        !(obj->sign * w[jobj] < obj->sign * v[jobj] - 1e-3 * P->wk->E->tol)) {
      if (P->err) return -1;
      break;
    }
    memcpy(v, w, sizeof w);
    memcpy(cv, cw, sizeof cw);
    *se = se2;
  }
  return 0;
}

/* A bound and a constraint active together: from a point v on another variable's bound the
 * search goes on along it, that variable held (a problem with bounds of its own); a better
 * feasible point is a candidate. -1 on an error. */
static int search_along_bounds(prob_t *P, const obj_t *obj, const double *v, cand_t *cs,
                               int *ncand) {
  int jobj = obj->j;
  double ctol = P->wk->E->ctol;
  for (int q = 0; q < P->nvar; ++q) {
    double tq = 10.0 * P->wk->E->tol;
    if (q == jobj || P->lb[q] == P->ub[q]) continue;
    int at = v[q] - P->lb[q] < tq ? 0 : (P->ub[q] - v[q] < tq ? 1 : -1);
    if (at < 0) continue;
    double w[3], cw[SR_MAX_CON + 2];
    int se2 = 0;
    memcpy(w, v, sizeof w);
    prob_t H = *P; /* the search with variable q held */
    w[q] = H.lb[q] = H.ub[q] = at ? P->ub[q] : P->lb[q];
    H.have_grad = 0; /* the difference steps depend on the bounds */
    int rc2 = run_nlopt(&H, NLOPT_LD_SLSQP, obj, w, H.slsqp_only ? 50 : 200);
    sre_prob_take_evals(P, &H);
    if (P->err) return -1;
    if (!rc2 && prob_check(P, w, ctol, cw, 0, &se2) && obj->sign * w[jobj] < obj->sign * v[jobj])
      cand_add(P, cs, ncand, w, se2);
    if (P->err) return -1;
  }
  return 0;
}

/* Active within 1e-10: a run that converged (NLopt's code 0) at v needs no COBYLA, unless
 * SLSQP stopped where it started (start), away from the variable's bounds (it can stall on
 * its first line search), or where its restarts left no constraint or bound active. */
static int converged(const prob_t *P, const obj_t *obj, const double *v, const double *cv,
                     const double *start) {
  int jobj = obj->j;
  double tb = 10.0 * P->wk->E->tol;
  int maximize = obj->sign < 0;
  int moved = fabs(v[jobj] - start[jobj]) > 1e-3 * P->wk->E->tol ||
              (maximize ? P->ub[jobj] - v[jobj] : v[jobj] - P->lb[jobj]) < tb;
  return moved && bound_or_active(P, v, cv, jobj);
}

static int solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts,
                          int nstarts, cand_pool_t *pool, double *best) {
  worker_t *wk = P->wk;
  double ctol = wk->E->ctol;
  obj_t obj = {jobj, maximize ? -1.0 : 1.0};
  double v[3];
  cand_t cs[NCAND];
  int ncand = 0, se = 0;
  P->have = 0; /* the kept values belong to this problem (its target interval and state) */
  for (int k = 0; k < nstarts; ++k) {
    int start_ok = prob_check(P, starts[k], ctol, NULL, 0, &se);
    if (P->err) return -1;
    if (start_ok) cand_add(P, cs, &ncand, starts[k], se);
    int found = 0;
    for (int attempt = 0; attempt < (P->slsqp_only ? 1 : 2) && !found; ++attempt) {
      memcpy(v, starts[k], sizeof(double) * P->nvar);
      P->trk_on = attempt == 0;
      P->trk_have = 0;
      P->trk_j = jobj;
      P->trk_sign = obj.sign;
      int rc = run_nlopt(P, attempt == 0 ? NLOPT_LD_SLSQP : NLOPT_LN_COBYLA, &obj, v,
                         attempt == 0 ? (P->slsqp_only ? 50 : 200) : 600);
      P->trk_on = 0;
      if (P->err) return -1;
      if (attempt == 0 && zigzag_back_inside(P, &obj, v, &rc)) return -1;
      /* feasibility decides, whatever NLopt's return code says */
      double cv[SR_MAX_CON + 2];
      if (!prob_check(P, v, ctol, cv, 0, &se)) {
        if (P->err) return -1;
        continue;
      }
      if (restart_while_none_active(P, &obj, v, cv, &se, rc)) return -1;
      cand_add(P, cs, &ncand, v, se);
      /* From a point on another variable's bound the search goes on along it, that variable
       * held (docs/regions.md, "Rules": "A bound and a constraint active together"); at a
       * fixed state after COBYLA too: a constraint that is 0 along the whole bound (the IP's
       * compression at the longest step length) is active at every point there, so
       * bound_or_active cannot tell a COBYLA point short of the extreme. */
      if (rc == 0 && (attempt == 0 || P->nvar == 2) && search_along_bounds(P, &obj, v, cs, &ncand))
        return -1;
      found = rc == 0 && converged(P, &obj, v, cv, starts[k]);
    }
    if (found && !pool) {
      int ok = sre_cand_pick(P, cs, &ncand, jobj, obj.sign, best);
      if (ok) return ok;
    }
    if (found && pool) break;
  }
  if (pool) { /* the caller confirms the most extreme candidate of all its searches */
    int kb = -1;
    for (int k = 0; k < ncand; ++k) {
      if (kb < 0 || obj.sign * cs[k].v[jobj] < obj.sign * cs[kb].v[jobj]) kb = k;
      if (pool->n < NPOOL) pool->v[pool->n++] = cs[k];
    }
    memcpy(best, kb >= 0 ? cs[kb].v : starts[0], sizeof(double) * P->nvar);
    return kb >= 0 ? 2 : 0;
  }
  int ok = sre_cand_pick(P, cs, &ncand, jobj, obj.sign, best);
  if (ok) return ok;
  memcpy(best, starts[0], sizeof(double) * P->nvar);
  return 0;
}

/* The most extreme confirmed endpoint over several starts (each with its target interval).
 * Returns 1 with best/jbest if any start gave a confirmed point, 0 if none, -1 on error.
 * The searches of all starts pool their feasible points and only the most extreme of them
 * is confirmed by the step map (the next one if it fails). With 'all' (room for nst points),
 * each start's most extreme point goes there too (*nall of them, jall their target intervals;
 * starts for what follows, not results). */
int sre_best_endpoint(prob_t *P, const ivset *T, int jobj, int side, int nst, const double *starts,
                      const int *js, double *best, int *jbest, double *all, int *jall, int *nall) {
  double cand[3];
  cand_pool_t pool;
  pool.n = 0;
  if (nall) *nall = 0;
  for (int k = 0; k < nst; ++k) {
    P->a = T->v[js[k]].lo;
    P->b = T->v[js[k]].hi;
    P->j = js[k];
    const double *sp[1] = {&starts[P->nvar * k]};
    int ok = sre_solve_endpoint(P, jobj, side, sp, 1, &pool, cand);
    if (ok < 0) return -1;
    if (ok && all) {
      memcpy(&all[P->nvar * *nall], cand, sizeof(double) * P->nvar);
      jall[(*nall)++] = js[k];
    }
  }
  int have = sre_cand_pick(P, pool.v, &pool.n, jobj, side ? -1.0 : 1.0, best);
  if (have < 0) return -1;
  if (have) *jbest = P->j;
  return have;
}
