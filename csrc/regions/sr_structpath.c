/* The engine's structured path (docs/regions.md, "The structured path"): phase 0 recorded per
 * grid state, backward curves on a grid of section states and at the ends of the current
 * target, and the evaluations of a step on them (sr_struct.h holds the primitives). */
#include <math.h>
#include <stdlib.h>

#include "sr_structpath.h"

#define SE_GRID 65 /* backward curves on [0, state_hi] for the scan's brackets */

/* The structured path's shared data: records for N states and the grid of curves. */
int sre_se_init(engine_t *E) {
  const sr_model_def *d = E->m->def;
  if (!sr_model_structured(E->m) || E->o->path == 1 || d->nphases != 2 || d->ny != 2 || d->nu != 2)
    return 0;
  E->rec = calloc(E->N, sizeof(sr_rec));
  if (!E->rec) return sr_set_error(SR_ENOMEM, "out of memory");
  sr_work *w;
  int st = sr_work_create(E->m, &w);
  if (st) return st;
  double qhi = fmax(E->o->state_hi, 1e-3);
  for (int k = 0; k < SE_GRID && !st; ++k)
    st = sr_curves_add(&E->cg, E->m, w, qhi * k / (SE_GRID - 1.0));
  sr_work_free(w);
  if (!st) E->se_on = 1;
  return st;
}

/* Curves at the ends of target T (landing constraints of the searches). */
int sre_se_target(engine_t *E, const ivset *T) {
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

void sre_se_free(engine_t *E) {
  for (size_t i = 0; E->rec && i < E->N; ++i) sr_rec_free(&E->rec[i]);
  free(E->rec);
  E->rec = NULL;
  sr_curves_free(&E->cg);
  sr_curves_free(&E->ct);
}

/* A structured evaluation at the grid state at hand: 0 with *o, 1 if it cannot answer. */
int sre_eval_se(worker_t *wk, double s, double x, double p, int want_q1, sr_se_out *o) {
  if (!wk->cur) return 1;
  double u[2] = {x, p};
  int st = sr_se_step(wk->E->m, wk->cur, s, u, &wk->E->cg, wk->cache, &wk->memo, want_q1, o);
  if (st < 0) return sre_fail(wk, st);
  if (st == 0) wk->se_evals++;
  return st;
}

/* The rates of the backward curves from a and b at configuration x (NAN where there is no
 * curve or it does not reach x); the last answer is kept: a search's finite differences
 * along the other control meet the same configuration again. */
void sre_target_rates(worker_t *wk, double a, double b, double x, double *Ra, double *Rb) {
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
