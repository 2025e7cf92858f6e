/* Continuation in blocks on the generic path (sr_contin.h; docs/regions.md, "Continuation in
 * blocks"): the states between two anchors start their endpoint searches from their
 * neighbour's confirmed ends instead of a scan of their box. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_contin.h"
#include "sr_endpoint.h"
#include "sr_grid.h"
#include "sr_repair.h"
#include "sr_scan.h"

/* the profiling build's breakdown (docs/regions.md, "Profiling"): step maps of worker wk from
 * CP_BEGIN to CP_END, and a count, under kind k (SRE_CP_*) */
#ifdef SR_PROFILE_STAGES
#define CP_BEGIN(wk)     long cp0_ = (wk)->evals
#define CP_END(wk, k, n) ((wk)->prof.cp_maps[k] += (wk)->evals - cp0_, (wk)->prof.cp_n[k] += (n))
#else
#define CP_BEGIN(wk)
#define CP_END(wk, k, n) ((void)0)
#endif

int sre_contin_applies(const engine_t *E, int k) {
  return k >= 2 && !E->se_on && E->nu == 2 && E->fixed_c < 0 && E->N >= 2 * (size_t)k + 1;
}

int sre_contin_block(size_t N) {
  size_t k = N > 0 ? (N - 1) / SRE_CONTIN_SPAN : 0;
  return k < SRE_CONTIN_BLOCK ? (int)k : SRE_CONTIN_BLOCK;
}

int sre_contin_anchor(const engine_t *E, size_t i) {
  return i % (size_t)E->contin_k == 0 || i + 1 == E->N;
}

int sre_contin_bound_holds(const double *cv, const double *g, int ncon, int point, int c, int side,
                           int q, int at, double margin, double step, double rate) {
  /* a step of q off its bound by step, and the objective's gain t (the step of c along the
   * objective's direction) that each constraint near active, linearised with its slack,
   * allows: cv + a t + b step <= 0 */
  double dir = side ? 1.0 : -1.0, qin = at ? -1.0 : 1.0, lo = -INFINITY, hi = INFINITY;
  int any = 0;
  for (int m = 0; m < ncon + 2; ++m) {
    int eq = point && m == ncon; /* the point target's landing: one equality */
    if (point && m == ncon + 1) continue;
    if (!eq && !(cv[m] > -margin)) continue;
    double a = g[3 * m + c] * dir, r = -cv[m] - g[3 * m + q] * qin * step; /* a t <= r */
    if (!isfinite(a) || !isfinite(r)) return 0;
    any = 1;
    if (a > 0.0) hi = fmin(hi, r / a);
    if (a < 0.0) lo = fmax(lo, r / a);
    if (eq && a > 0.0) lo = fmax(lo, r / a);
    if (eq && a < 0.0) hi = fmin(hi, r / a);
    if (a == 0.0 && eq) return 0;      /* the landing ignores c: degenerate */
    if (a == 0.0 && r < 0.0) return 1; /* off the bound nothing is feasible */
  }
  if (!any) return 0;
  if (lo > hi) return 1;    /* off the bound nothing is feasible (to first order) */
  return hi < -rate * step; /* the most the objective gains off the bound is a loss */
}

/* The slopes of prev noted for control c's end at u, searched along jv, or NULL. */
static const double *slopes_find(const sre_slopes_t *prev, int c, int jv, const double *u) {
  for (int k = 0; prev && k < prev->n; ++k)
    if (prev->c[k] == c && prev->jv[k] == jv && prev->u[k][0] == u[0] && prev->u[k][1] == u[1])
      return prev->g[k];
  return NULL;
}

static void slopes_note(sre_slopes_t *cur, int c, int jv, const double *u, const double *g, int m) {
  if (!cur || cur->n == SRE_SLOPES) return;
  int k = cur->n++;
  cur->c[k] = c;
  cur->jv[k] = jv;
  memcpy(cur->u[k], u, sizeof cur->u[k]);
  memcpy(cur->g[k], g, sizeof(double) * m);
}

/* The end of control jv (side 1: its largest) along the line where control h is held at
 * w[h], from w: by the secant method (sre_secant_end; g0: the slopes of the state before, or
 * NULL; its slopes into gv), 1 with b where it converged, 0 if not; or by NLopt
 * (sre_solve_endpoint), 1 with b confirmed, 0 if not. < 0 on an error. */
static int secant_held(prob_t *P, int h, int jv, int side, const double *w, const double *g0,
                       double *b, double *gv) {
  prob_t H = *P;
  H.lb[h] = H.ub[h] = w[h];
  int ok = sre_secant_end(&H, jv, side, !(P->a < P->b), w, g0, b, gv);
  sre_prob_take_evals(P, &H);
  return ok < 0 || P->err ? -1 : ok;
}

static int solve_held(prob_t *P, int h, int jv, int side, const double *w, double *b) {
  prob_t H = *P;
  H.lb[h] = H.ub[h] = w[h];
  const double *sp[1] = {w};
  int ok = sre_solve_endpoint(&H, jv, side, sp, 1, NULL, b);
  sre_prob_take_evals(P, &H);
  return ok < 0 || P->err ? -1 : ok;
}

/* Where the neighbour's end u0 (control c's, side) lies in the box of grid state i - 1: 1 if
 * on its edge along c, else 0; *at: the bound the other control is on there (0: lower, 1:
 * upper; within 10 tol), or -1. */
static int neighbour_on_edge(const engine_t *E, size_t i, const double *u0, int c, int side,
                             int *at) {
  const double *nbox = &E->box[4 * (i - 1)];
  int q = c ^ 1;
  *at = -1;
  if (u0[q] <= nbox[2 * q] + 10.0 * E->tol)
    *at = 0;
  else if (u0[q] >= nbox[2 * q + 1] - 10.0 * E->tol)
    *at = 1;
  return side ? u0[c] >= nbox[2 * c + 1] : u0[c] <= nbox[2 * c];
}

/* The end (c, side) searched with control q held on its bound at (0: lower, 1: upper) of P's
 * box, from st: 1 with best when a step map confirmed it and the bound stays active for the
 * search over the whole box (sre_contin_bound_holds: the end is then that search's local
 * extreme too), 0 if not (the caller searches the whole box), < 0 on an error. */
static int along_bound(prob_t *P, int c, int side, int q, int at, const double *st,
                       const double *up, const double *g0, double *best, double *gv) {
  engine_t *E = P->wk->E;
  int point = !(P->a < P->b), m = P->ncon + 2;
  double margin = 1e3 * fmax(E->tol, E->ctol);
  double w[2] = {st[0], st[1]}, b[2];
  w[q] = at ? P->ub[q] : P->lb[q];
  /* first the secant method from the ends' trend, where it converges */
  double wp[2] = {up[0], up[1]};
  wp[q] = w[q];
  int ok = secant_held(P, q, c, side, wp, g0, b, gv);
  if (ok < 0) return -1;
  double cv[SR_MAX_CON + 2], g[3 * (SR_MAX_CON + 2)];
  if (ok == 1) {
    /* the slope along q off its bound at the end; along c the secant's */
    prob_t K = *P;
    K.lb[c] = K.ub[c] = b[c];
    if (sre_prob_grad(&K, b, cv, g)) return -1;
    sre_prob_take_evals(P, &K);
    for (int k = 0; k < m; ++k) g[3 * k + c] = gv[k];
    if (!sre_contin_bound_holds(cv, g, P->ncon, point, c, side, q, at, margin, 10.0 * E->tol,
                                SRE_CONTIN_RATE))
      return 0;
    ok = sre_prob_confirm(P, b, E->ctol);
    if (P->err) return -1;
    if (ok) {
      memcpy(best, b, sizeof b);
      return 2; /* (by the secant method: its slopes in gv) */
    }
  }
  ok = solve_held(P, q, c, side, w, b);
  if (ok < 0) return -1;
  if (ok != 1 || b[c] <= P->lb[c] || b[c] >= P->ub[c]) return 0; /* (the box edge: searched) */
  prob_t K = *P;
  if (sre_prob_grad(&K, b, cv, g)) return -1;
  sre_prob_take_evals(P, &K);
  if (!sre_contin_bound_holds(cv, g, P->ncon, point, c, side, q, at, margin, 10.0 * E->tol,
                              SRE_CONTIN_RATE))
    return 0;
  memcpy(best, b, sizeof b);
  return 1;
}

/* The extreme (side 1: largest) of control c at grid state i over its whole box, from u0 in
 * target interval j of T, u0 the neighbour's (grid state i - 1) confirmed end: 1 with best if
 * a step map confirmed it, 0 if not, < 0 on an error. */
static int contin_end(worker_t *wk, size_t i, const ivset *T, int c, int side, const double *u0,
                      const double *up, const sre_slopes_t *prev, sre_slopes_t *cur, int j,
                      double *best) {
  engine_t *E = wk->E;
  const double *box = &E->box[4 * i];
  if (j < 0 || j >= T->n || !isfinite(u0[0]) || !isfinite(u0[1])) return 0;
  double st[2];
  prob_t P = sre_prob_in_box(wk, E->s[i], box, T, j, 0, u0, st);
  int at, q = c ^ 1;
  /* the neighbour's end on its box edge: a step confirmed on this state's edge is the end,
   * as a box edge is in the full projection (nothing lies beyond the box) */
  if (neighbour_on_edge(E, i, u0, c, side, &at)) {
    st[c] = box[2 * c + side];
    int ok = sre_prob_confirm(&P, st, E->ctol);
    if (P.err) return -1;
    if (ok) {
      memcpy(best, st, sizeof st);
      return 1;
    }
    /* else the other control is searched along the edge (control c held there), as the full
     * projection does (box_edge, sr_project.c): a point target's landing moves off the
     * neighbour's control */
    double b[2], w[2], gv[SR_MAX_CON + 2];
    w[c] = st[c];
    w[q] = fmin(fmax(up[q], P.lb[q]), P.ub[q]);
    /* the secant method first, then NLopt */
    ok = secant_held(&P, c, q, 0, w, slopes_find(prev, c, q, u0), b, gv);
    if (ok < 0) return -1;
    if (ok == 1) {
      ok = sre_prob_confirm(&P, b, E->ctol);
      if (P.err) return -1;
      if (ok == 1) slopes_note(cur, c, q, b, gv, P.ncon + 2);
    }
    if (ok != 1 && (ok = solve_held(&P, c, q, 0, w, b)) < 0) return -1;
    if (ok == 1) {
      memcpy(best, b, sizeof b);
      return 1;
    }
  }
  /* the neighbour's end with the other control on a bound: searched along this state's bound
   * first, and taken where the bound stays active for the search over the whole box */
  if (at >= 0 && box[2 * q] < box[2 * q + 1]) {
    double gv[SR_MAX_CON + 2];
    int r = along_bound(&P, c, side, q, at, st, up, slopes_find(prev, c, c, u0), best, gv);
    if (r == 2) slopes_note(cur, c, c, best, gv, P.ncon + 2);
    if (r) return r < 0 ? -1 : 1;
#ifdef SR_PROFILE_STAGES
    wk->prof.cp_n[SRE_CP_REFUSED]++;
#endif
  }
  const double *sp[1] = {st};
  int ok = sre_solve_endpoint(&P, c, side, sp, 1, NULL, best);
  return ok < 0 ? -1 : ok == 1;
}

int sre_contin_predict(const engine_t *E, size_t i, const point_out_t *nb, const point_out_t *nb2,
                       int c, int k, int side, double *up) {
  const double *u1 = &nb->eu[c][4 * k + 2 * side];
  memcpy(up, u1, sizeof(double) * 2);
  if (!nb2 || i < 2 || nb2->X[c].n != nb->X[c].n ||
      nb2->ej[c][2 * k + side] != nb->ej[c][2 * k + side])
    return 0;
  const double *u2 = &nb2->eu[c][4 * k + 2 * side], *box = &E->box[4 * (i - 1)];
  double h1 = E->s[i] - E->s[i - 1], h2 = E->s[i - 1] - E->s[i - 2];
  if (!(h2 > 0.0) || !(h1 > 0.0)) return 0;
  double w = h1 / h2, d[2];
  for (int q = 0; q < 2; ++q) {
    d[q] = u1[q] - u2[q];
    /* a jump of more than 1/SRE_CONTIN_SPAN of the box: another branch, no trend */
    if (!isfinite(d[q]) || !(fabs(d[q]) <= (box[2 * q + 1] - box[2 * q]) / SRE_CONTIN_SPAN))
      return 0;
  }
  for (int q = 0; q < 2; ++q) up[q] = u1[q] + w * d[q];
  return 1;
}

int sre_contin_state(worker_t *wk, size_t i, const ivset *T, const point_out_t *nb,
                     const point_out_t *nb2, const sre_slopes_t *prev, sre_slopes_t *cur,
                     int need_p, point_out_t *o) {
  engine_t *E = wk->E;
  const double *box = &E->box[4 * i];
  o->X[0].n = o->X[1].n = 0;
  o->wit.ok = o->wit.kq = 0;
  if (cur) cur->n = 0;
  int empty = !(box[0] <= box[1]) || !(box[2] <= box[3]);
  for (int c = 0; c < (need_p ? 2 : 1); ++c) {
    if (empty) {
      if (nb->X[c].n) return 0; /* every piece vanished with the box */
      continue;
    }
    for (int k = 0; k < nb->X[c].n; ++k) {
      double b[2][2];
      int jb[2];
      for (int side = 0; side < 2; ++side) {
        jb[side] = nb->ej[c][2 * k + side];
#ifdef SR_PROFILE_STAGES
        int at_, kd_ = neighbour_on_edge(E, i, &nb->eu[c][4 * k + 2 * side], c, side, &at_)
                           ? SRE_CP_EDGE
                           : (at_ >= 0 ? SRE_CP_BOUND : SRE_CP_FREE);
#endif
        CP_BEGIN(wk);
        double up[2];
        sre_contin_predict(E, i, nb, nb2, c, k, side, up);
        int ok = contin_end(wk, i, T, c, side, &nb->eu[c][4 * k + 2 * side], up, prev, cur,
                            jb[side], b[side]);
        CP_END(wk, kd_, 1);
        if (ok <= 0) return ok < 0 ? wk->status : 0;
      }
      double lo = b[0][c], hi = b[1][c];
      /* a piece that vanished, or one that reaches its neighbour piece: another structure */
      if (hi < lo) return 0;
      if (o->X[c].n > 0 && lo <= o->X[c].v[o->X[c].n - 1].hi + E->tol) return 0;
      if (sre_po_push(o, c, lo, hi, b[0], b[1], jb[0], jb[1]))
        return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
      if (c == 0 && !o->wit.ok) {
        o->wit.u[0] = b[0][0];
        o->wit.u[1] = b[0][1];
        o->wit.j = jb[0];
        o->wit.ok = 1;
      }
    }
  }
  return 1;
}

int sre_contin_same(const point_out_t *a, const point_out_t *b, int nc, double tol) {
  for (int c = 0; c < nc; ++c) {
    if (a->X[c].n != b->X[c].n) return 0;
    for (int k = 0; k < a->X[c].n; ++k)
      if (!(fabs(a->X[c].v[k].lo - b->X[c].v[k].lo) <= tol) ||
          !(fabs(a->X[c].v[k].hi - b->X[c].v[k].hi) <= tol))
        return 0;
  }
  return 1;
}

typedef struct {
  const sre_project_args *pa;
  const point_out_t *pouts; /* (or NULL) the previous step's results */
  const ivset *Tp;          /* and its target */
} contin_args_t;

/* r = a joined with the previous step's result at state i (a copy of a at step 1). */
static int joined(const contin_args_t *ca, size_t i, const point_out_t *a, point_out_t *r) {
  if (sre_po_copy(a, r)) return -1;
  return ca->pouts ? sre_po_union_prev(r, &ca->pouts[i], ca->Tp, ca->pa->T) : 0;
}

/* The anchors' pass: each anchor scanned and projected in full. */
static void anchor_state(worker_t *wk, size_t i, void *arg) {
  const contin_args_t *ca = arg;
  if (!sre_contin_anchor(wk->E, i)) return;
  CP_BEGIN(wk);
  sre_project_state(wk, i, (void *)ca->pa);
  CP_END(wk, SRE_CP_ANCHOR, 1);
}

/* Grid state i scanned (when it was not) and projected in full, on its own kept maps. */
static int state_full(worker_t *wk, const contin_args_t *ca, size_t i, int why) {
  (void)why; /* why it is (SRE_CP_*: the profiling build's breakdown) */
  CP_BEGIN(wk);
  sre_maps_attach(wk, i);
  if (sre_grid_scan(wk, i)) return wk->status;
  sre_project_state(wk, i, (void *)ca->pa);
  CP_END(wk, why, 1);
  return wk->status;
}

/* The active set of end (c, k, side) of grid state i's result o, as one number: whether the
 * end is on the box edge, else whether the other control is on its lower or upper bound there,
 * and the target interval it lands in (within 10 tol of a bound counts as on it). */
static int end_kind(const engine_t *E, size_t i, const point_out_t *o, int c, int k, int side) {
  const double *box = &E->box[4 * i], *u = &o->eu[c][4 * k + 2 * side];
  double v = side ? o->X[c].v[k].hi : o->X[c].v[k].lo, t = 10.0 * E->tol;
  int edge = side ? v >= box[2 * c + 1] - t : v <= box[2 * c] + t, q = c ^ 1;
  /* an end on the box edge is the edge whatever the other control confirmed there: where
   * that control lies is no active set of the end */
  int other = edge ? 0 : (u[q] <= box[2 * q] + t ? 1 : (u[q] >= box[2 * q + 1] - t ? 2 : 0));
  return edge + 2 * other + 6 * o->ej[c][2 * k + side];
}

int sre_contin_kinds_change(const engine_t *E, size_t i, const point_out_t *a, const point_out_t *b,
                            int nc) {
  for (int c = 0; c < nc; ++c) {
    if (a->X[c].n != b->X[c].n) return 1;
    for (int k = 0; k < b->X[c].n; ++k)
      for (int side = 0; side < 2; ++side)
        if (end_kind(E, i - 1, a, c, k, side) != end_kind(E, i, b, c, k, side)) return 1;
  }
  return 0;
}

/* The continuation from a0 through a1 (both projected in full): 1 with the states a0 + 1 ..
 * a1 - 1's results in ch[1 ..] if every state continued and the result carried into a1, joined
 * with the previous step's, is a1's own to tol; 2 with *at where the chain stops between at - 1
 * and at (an end changes its active set, or the structure does not persist into at); 0 if the
 * result carried into a1 is not a1's own; < 0 on an error. nb[2], full: scratch. */
static int chain(worker_t *wk, const contin_args_t *ca, size_t a0, size_t a1, point_out_t *ch,
                 point_out_t *nb, point_out_t *full, size_t *at) {
  engine_t *E = wk->E;
  const sre_project_args *pa = ca->pa;
  if (joined(ca, a0, &pa->outs[a0], &nb[0])) return -1;
  sre_slopes_t sl[2]; /* the line searches' slopes of state i - 1 and of state i */
  sl[0].n = sl[1].n = 0;
  for (size_t i = a0 + 1; i <= a1; ++i) {
    /* a1's own kept maps are not touched: its result is the full one */
    sre_maps_attach(wk, i < a1 ? i : E->N);
    /* nb[(i - a0) % 2]: state i - 2's joined result (from a0 + 2 on), the trend of the ends */
    int r = sre_contin_state(wk, i, pa->T, &nb[(i - a0 - 1) % 2],
                             i >= a0 + 2 ? &nb[(i - a0) % 2] : NULL, &sl[(i - a0 - 1) % 2],
                             &sl[(i - a0) % 2], pa->need_p, &ch[i - a0]);
    if (r < 0) return -1;
    /* the structure did not persist into i (an end not confirmed, a piece vanished or met
     * another): as where an active set changes, i - 1 and i are projected in full */
    if (r == 0) {
      *at = i;
      return 2;
    }
    if (joined(ca, i, &ch[i - a0], &nb[(i - a0) % 2])) return -1;
    if (i < a1 && sre_contin_kinds_change(E, i, &nb[(i - a0 - 1) % 2], &nb[(i - a0) % 2],
                                          pa->need_p ? 2 : 1)) {
      *at = i;
      return 2;
    }
  }
  if (joined(ca, a1, &pa->outs[a1], full)) return -1;
  int nc = pa->need_p ? 2 : 1;
  if (!sre_contin_same(&nb[(a1 - a0) % 2], full, nc, E->tol)) return 0;
  /* no end changes its active set on the way: such a change (an end meeting the box edge, a
   * bound of the other control, another piece of the target) is where a search from the
   * neighbour's end can stop short at another local extreme */
  if (sre_contin_kinds_change(E, a1, &nb[(a1 - a0 - 1) % 2], full, nc)) {
    *at = a1;
    return 2;
  }
  return 1;
}

static int no_pieces(const point_out_t *o) {
  return o->X[0].n == 0 && o->X[1].n == 0;
}

/* The chain's results ch of the states strictly between a0 and a1 become theirs. */
static void accept(worker_t *wk, const contin_args_t *ca, size_t a0, size_t a1,
                   const point_out_t *ch) {
  wk->contin_blocks++;
#ifdef SR_PROFILE_STAGES
  wk->prof.cp_n[SRE_CP_CHAIN] += (long)(a1 - a0 - 1);
#endif
  int nc = ca->pa->need_p ? 2 : 1;
  for (size_t i = a0 + 1; i < a1; ++i) {
    point_out_t *o = &ca->pa->outs[i];
    if (sre_po_copy(&ch[i - a0], o)) {
      sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
      return;
    }
    for (int c = 0; c < nc; ++c)
      for (int k = 0; k < 2 * o->X[c].n; ++k) sre_decided(wk, 1);
  }
}

/* The states strictly between a0 and a1 (both projected in full): continued where the chain
 * from a0 stands, else the state halfway is projected in full and each half is done so. */
static void sub_block(worker_t *wk, const contin_args_t *ca, size_t a0, size_t a1, point_out_t *ch,
                      point_out_t *nb, point_out_t *full) {
  engine_t *E = wk->E;
  if (a1 - a0 < 2 || wk->status) return;
  int all = 1; /* states scanned before: projected as on the full path */
  for (size_t i = a0 + 1; i < a1 && all; ++i) all = E->scanned[i];
  if (all) {
    for (size_t i = a0 + 1; i < a1; ++i)
      if (state_full(wk, ca, i, SRE_CP_SCANNED)) return;
    return;
  }
  size_t at = 0;
  CP_BEGIN(wk);
  int r = chain(wk, ca, a0, a1, ch, nb, full, &at);
  CP_END(wk, SRE_CP_CHAIN, 0);
  /* a run with no piece at all stands only across at most 1/32 of the state interval: a piece
   * of pre(T) that wide holds a state projected in full ("Coarse grids") */
  if (r == 1 && no_pieces(&ca->pa->outs[a0]) && (!ca->pouts || no_pieces(&ca->pouts[a0])) &&
      32 * (a1 - a0) > E->N - 1)
    r = 0;
  if (r < 0) {
    if (!wk->status) sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
    return;
  }
  if (r == 1) {
    accept(wk, ca, a0, a1, ch);
    return;
  }
  wk->contin_full++;
  if (r == 2) {
    /* an end changes its active set between at - 1 and at, or the structure does not persist
     * into at: those two states are projected in full; the chain up to at - 2 stands if,
     * carried into at - 1, it gives that state's own result there (else that part is done as a
     * block of its own) */
    if (at - 1 > a0) {
      if (state_full(wk, ca, at - 1, SRE_CP_KIND)) return;
      if (joined(ca, at - 1, &ca->pa->outs[at - 1], full)) {
        sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
        return;
      }
      if (sre_contin_same(&nb[(at - a0 - 1) % 2], full, ca->pa->need_p ? 2 : 1, E->tol))
        accept(wk, ca, a0, at - 1, ch);
      else
        sub_block(wk, ca, a0, at - 1, ch, nb, full);
    }
    if (at < a1 && !state_full(wk, ca, at, SRE_CP_KIND)) sub_block(wk, ca, at, a1, ch, nb, full);
    return;
  }
  size_t mid = a0 + (a1 - a0) / 2;
  if (state_full(wk, ca, mid, SRE_CP_HALF)) return;
  sub_block(wk, ca, a0, mid, ch, nb, full);
  sub_block(wk, ca, mid, a1, ch, nb, full);
}

/* The block from anchor a0 to the next one, a1, on one worker (the runner calls it at a0). */
static void block_state(worker_t *wk, size_t a0, void *arg) {
  const contin_args_t *ca = arg;
  engine_t *E = wk->E;
  if (!sre_contin_anchor(E, a0) || a0 + 1 >= E->N) return;
  size_t a1 = a0 + (size_t)E->contin_k < E->N - 1 ? a0 + (size_t)E->contin_k : E->N - 1;
  if (a1 - a0 < 2) return;
  point_out_t *ch = calloc(a1 - a0 + 1, sizeof *ch), nb[2], full;
  memset(nb, 0, sizeof nb);
  memset(&full, 0, sizeof full);
  if (!ch)
    sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  else
    sub_block(wk, ca, a0, a1, ch, nb, &full);
  for (size_t k = 0; ch && k <= a1 - a0; ++k) sre_po_free(&ch[k]);
  free(ch);
  sre_po_free(&nb[0]);
  sre_po_free(&nb[1]);
  sre_po_free(&full);
}

int sre_contin_project(engine_t *E, const sre_project_args *pa, const point_out_t *pouts,
                       const ivset *Tp, long *evals, long *endpoints, long *unconfirmed) {
  contin_args_t ca = {.pa = pa, .pouts = pouts, .Tp = Tp};
  sre_pass_t anchors = {.state = anchor_state, .arg = &ca};
  sre_pass_t blocks = {.state = block_state, .arg = &ca};
  int st = sre_run_grid(E, &anchors, evals, endpoints, unconfirmed);
  if (!st) st = sre_run_grid(E, &blocks, evals, endpoints, unconfirmed);
  return st;
}
