/* Internal: the endpoint problem (sr_endpoint.c): the extreme of one variable over
 * the feasible set of a step that lands in one target interval. */
#ifndef SR_ENDPOINT_H
#define SR_ENDPOINT_H

#include "sr_engine.h"

typedef struct {
  worker_t *wk;
  int nvar; /* 2: (x, p) at fixed s; 3: (s, x, p) */
  double s;
  double a, b; /* target interval */
  int ncon;
  double last[3]; /* the last point evaluated by prob_values (the searches' evaluation) */
  int have, have_grad, last_full; /* last_full: that evaluation was a step map */
  double c[SR_MAX_CON + 2];
  double g[(SR_MAX_CON + 2) * 3];
  double lb[3], ub[3];
  int err;
  int slsqp_only;     /* no COBYLA fallback and fewer SLSQP evaluations (the repair's retries) */
  const ivset *cover; /* (or NULL) confirmed values of variable cover_v: a candidate whose */
  int cover_v;        /* value lies inside needs no step map (the union takes cover's end) */
  int j;              /* index of [a, b] in the caller's target */
  /* while trk_on: the most extreme point (in variable trk_j, direction trk_sign) that an NLopt
   * run evaluated with every constraint within ctol (sre_solve_endpoint) */
  int trk_on, trk_have, trk_j;
  double trk_sign, trk_v[3];
  /* the largest landing constraint value the searches evaluated (reuse across steps: a search
   * that never came near the landing's bounds gives the same end for a grown target); the
   * caller sets it to -INFINITY before the searches it watches */
  double land_max;
} prob_t;

#define NPOOL 128
typedef struct cand {
  double v[3], a, b;
  int full, j;
} cand_t; /* a, b: its target interval */
/* The candidates of several searches, of which the caller confirms the most extreme. */
typedef struct {
  cand_t v[NPOOL];
  int n;
} cand_pool_t;

/* P takes what Q evaluated (Q: a copy of P with bounds or settings of its own, for one search):
 * its kept values (whose difference quotients depend on Q's bounds: not kept), its error, its
 * target interval and its tracked point. P's bounds and settings stay its own. */
void sre_prob_take_evals(prob_t *P, const prob_t *Q);
int sre_cand_pick(prob_t *P, cand_t *cs, int *n, int jobj, double sign, double *best);
/* Whether the step map confirms v feasible to ctol (P->err set on an error). */
int sre_prob_confirm(prob_t *P, const double *v, double ctol);
/* The endpoint problem at state s over box (lo0, hi0, lo1, hi1), landing in interval j of T,
 * for worker wk (slsqp_only: no COBYLA fallback); st: u0 clipped into the box, the start. */
prob_t sre_prob_in_box(worker_t *wk, double s, const double *box, const ivset *T, int j,
                       int slsqp_only, const double *u0, double *st);
/* The constraint values at v (c[ncon + 2]) and their forward-difference gradients (g[k * 3 + j]:
 * constraint k, variable j; a difference that would leave a bound is taken inward, a variable
 * with equal bounds has none), as the searches see them; 0, or -1 on an error. */
int sre_prob_grad(prob_t *P, const double *v, double *c, double *g);
/* The end (side 1: largest) of variable jv of P along a line (the other control held by
 * equal bounds) by the secant method on the constraints that hold it back: from start, their
 * slopes along jv g0 (or NULL: by forward differences there), then from the last two points
 * (into gv, ncon + 2),
 * and steps to the first root along the objective's direction (point: the target is a point,
 * whose landing is an equality, its root either way), at most 8, until the step is within
 * NLopt's xtol (0.01 tol) and every constraint within NLopt's feasibility tolerance there. 1
 * with best (the last point evaluated, a step map on the generic path), 0 if it does not
 * converge so, leaves the box or no constraint holds it back (the caller searches), -1 on an
 * error. */
int sre_secant_end(prob_t *P, int jv, int side, int point, const double *start, const double *g0,
                   double *best, double *gv);
/* pool (or NULL): the candidates are left there, unconfirmed (returns 2 if there are some) */
int sre_solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts, int nstarts,
                       cand_pool_t *pool, double *best);
int sre_best_endpoint(prob_t *P, const ivset *T, int jobj, int side, int nst, const double *starts,
                      const int *js, double *best, int *jbest, double *all, int *jall, int *nall);

/* The constraint values (NLopt's c <= 0 form, c[ncon + 2]) of a step from state s with step
 * length x that lands at q1 with margins mg, for the target interval [a, b]: the margins but
 * the box and landing ones (-1: enforced otherwise), then the landing pair in q|q|, scaled as
 * the engine scales it (docs/regions.md, "The landing at small speeds"); ctol: the engine's. */
void sre_step_values(const sr_model *m, double ctol, double s, double x, double q1,
                     const double *mg, double a, double b, double *c);

#endif
