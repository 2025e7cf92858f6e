/* The projections of one grid state's feasible set (steps landing in the target) onto each
 * control, and the per-state result they are kept in. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_grow.h"
#include "sr_project.h"
#include "sr_endpoint.h"
#include "sr_scan.h"

void sre_po_free(point_out_t *o) {
  for (int c = 0; c < 2; ++c) {
    sr_ivs_free(&o->X[c]);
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
int sre_po_push(point_out_t *o, int c, double lo, double hi, const double *ulo, const double *uhi,
                int jlo, int jhi) {
  ivset *X = &o->X[c];
  int merge = X->n > 0 && lo <= X->v[X->n - 1].hi;
  int k = merge ? X->n - 1 : X->n;
  double olo = merge ? X->v[k].lo : 0.0, ohi = merge ? X->v[k].hi : 0.0;
  if (sr_ivs_push(X, lo, hi) || po_reserve(o, c, X->n)) return -1;
  if (!merge || lo < olo) {
    o->eu[c][4 * k] = ulo[0];
    o->eu[c][4 * k + 1] = ulo[1];
    o->ej[c][2 * k] = jlo;
  }
  if (!merge || hi > ohi) {
    o->eu[c][4 * k + 2] = uhi[0];
    o->eu[c][4 * k + 3] = uhi[1];
    o->ej[c][2 * k + 1] = jhi;
  }
  return 0;
}

int sre_po_copy(const point_out_t *a, point_out_t *b) {
  b->wit = a->wit;
  for (int c = 0; c < 2; ++c) {
    b->X[c].n = 0;
    for (int k = 0; k < a->X[c].n; ++k)
      if (sre_po_push(b, c, a->X[c].v[k].lo, a->X[c].v[k].hi, &a->eu[c][4 * k],
                      &a->eu[c][4 * k + 2], a->ej[c][2 * k], a->ej[c][2 * k + 1]))
        return -1;
  }
  return 0;
}

#define SUBLINES 6 /* finer lines tried inside a bracket when the scan start makes no progress */

/* The scan's starts of the M lines across control c (each along the other control): line t
 * has n(t) starts (the first nfirst(t) of them from its first run), their target intervals
 * js(t) and controls st(t). */
typedef struct {
  int M;
  int *nst;   /* per line: n, nfirst, then 2 NSTART target intervals */
  double *st; /* per line: 2 NSTART starts of 2 controls */
} lines_t;

static int *ln_rec(const lines_t *L, int t) {
  return &L->nst[t * (2 * NSTART + 2)];
}
static int ln_n(const lines_t *L, int t) {
  return ln_rec(L, t)[0];
}
static int ln_first(const lines_t *L, int t) {
  return ln_rec(L, t)[1];
}
static int *ln_js(const lines_t *L, int t) {
  return &ln_rec(L, t)[2];
}
static double *ln_st(const lines_t *L, int t) {
  return &L->st[t * 2 * 2 * NSTART];
}

/* Whether lines t and u have starts in a common piece of the target. */
static int share_piece(const lines_t *L, int t, int u) {
  for (int a = 0; a < ln_n(L, t); ++a)
    for (int b = 0; b < ln_n(L, u); ++b)
      if (ln_js(L, t)[a] == ln_js(L, u)[b]) return 1;
  return 0;
}

/* The pieces a projection found, with whether each end was confirmed: the stats count the
 * ends of the pieces of its result, an end confirmed when some piece confirmed it there
 * (docs/regions.md, "What the counters count"). */
typedef struct {
  double lo, hi;
  int clo, chi;
} dec_t;
typedef struct {
  dec_t *v;
  int n, cap;
} decs_t;

static int decs_add(decs_t *d, double lo, double hi, int clo, int chi) {
  dec_t *v = sr_grow(d->v, &d->cap, d->n, sizeof *v, 8);
  if (!v) return -1;
  d->v = v;
  d->v[d->n++] = (dec_t){lo, hi, clo, chi};
  return 0;
}

/* Counts the ends of the result X: one no piece confirmed is unconfirmed; so are both ends
 * of a piece found with neither confirmed (dropped) that the result does not cover. */
static void decs_count(worker_t *wk, const ivset *X, const decs_t *d) {
  for (int k = 0; k < X->n; ++k) {
    int clo = 0, chi = 0;
    for (int r = 0; r < d->n; ++r) {
      clo |= d->v[r].clo && d->v[r].lo == X->v[k].lo;
      chi |= d->v[r].chi && d->v[r].hi == X->v[k].hi;
    }
    sre_decided(wk, clo);
    sre_decided(wk, chi);
  }
  for (int r = 0; r < d->n; ++r)
    if (!d->v[r].clo && !d->v[r].chi && !sr_ivs_covers(X, d->v[r].lo, d->v[r].hi, 0.0)) {
      sre_decided(wk, 0);
      sre_decided(wk, 0);
    }
}

/* One end of a piece: its value of control c, the confirmed controls there and their target
 * interval; conf 0: not confirmed. */
typedef struct {
  double v, u[2];
  int j, conf;
} end_t;

/* No line across the other control meets the target: the lines along control c give starts,
 * and from each both ends of c are searched over the whole box (docs/regions.md, "Rules":
 * "Thin across the lines"). Returns 0, or -1 on an error (wk->status). */
static int project_thin(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, prob_t *P,
                        point_out_t *po, witness_t *wit, decs_t *decs) {
  engine_t *E = wk->E;
  const double *box = gs->box;
  int js[2 * NSTART], nf, np = 0;
  double sp[4 * NSTART], pl[2 * NSTART][6];
  int pj[2 * NSTART][2];
  /* where no line along c has a hit either, the starts are the segments with one viable end,
   * along both controls (docs/regions.md, "Rules": "Between a viable sample and a failed one") */
  int half = 1, Mc = c == 0 ? E->M1 : E->M0;
  for (int r = 0; r < Mc && half; ++r)
    if (sre_line_starts(E, gs, T, c, r, 0, js, sp, &nf) > 0) half = 0;
  int nl = half ? E->M0 + E->M1 : Mc; /* lines along c, then (half) those along the other */
  for (int l = 0; l < nl && np < 2 * NSTART; ++l) {
    int along = l < Mc ? c : c ^ 1, r = l < Mc ? l : l - Mc;
    int ns = sre_line_starts(E, gs, T, along, r, half, js, sp, &nf);
    for (int k = 0; k < ns && np < 2 * NSTART; ++k) {
      double b2[2][2];
      int ok2[2], j2[2];
      for (int q = 0; q < 2; ++q) {
        P->lb[q] = box[2 * q];
        P->ub[q] = box[2 * q + 1];
      }
      for (int sd = 0; sd < 2; ++sd) {
        ok2[sd] = sre_best_endpoint(P, T, c, sd, 1, &sp[2 * k], &js[k], b2[sd], &j2[sd], NULL, NULL,
                                    NULL);
        if (ok2[sd] < 0) return -1;
      }
      if (!ok2[0] && !ok2[1] && half) continue; /* such a segment promises no feasible step */
      if (!ok2[0] && !ok2[1]) {
        if (decs && decs_add(decs, sp[2 * k + c], sp[2 * k + c], 0, 0)) {
          sre_fail(wk, SR_ENOMEM);
          return -1;
        }
        continue;
      }
      if (!ok2[0]) {
        memcpy(b2[0], b2[1], sizeof b2[0]);
        j2[0] = j2[1];
      }
      if (!ok2[1]) {
        memcpy(b2[1], b2[0], sizeof b2[1]);
        j2[1] = j2[0];
      }
      if (decs && decs_add(decs, b2[0][c], b2[1][c], ok2[0], ok2[1])) {
        sre_fail(wk, SR_ENOMEM);
        return -1;
      }
      int q = np++;
      while (q > 0 && pl[q - 1][0] > b2[0][c]) { /* sorted by the lower end */
        memcpy(pl[q], pl[q - 1], sizeof pl[q]);
        memcpy(pj[q], pj[q - 1], sizeof pj[q]);
        --q;
      }
      pl[q][0] = b2[0][c];
      pl[q][1] = b2[1][c];
      memcpy(&pl[q][2], b2[0], sizeof b2[0]);
      memcpy(&pl[q][4], b2[1], sizeof b2[1]);
      pj[q][0] = j2[0];
      pj[q][1] = j2[1];
    }
  }
  for (int q = 0; q < np; ++q) {
    if (wit && !wit->ok) {
      wit->u[0] = pl[q][2];
      wit->u[1] = pl[q][3];
      wit->j = pj[q][0];
      wit->ok = 1;
    }
    if (sre_po_push(po, c, pl[q][0], pl[q][1], &pl[q][2], &pl[q][4], pj[q][0], pj[q][1])) {
      sre_fail(wk, SR_ENOMEM);
      return -1;
    }
  }
  return 0;
}

/* The box edge: the piece reaches the edge line te of the box if a step there is confirmed
 * (control c held at the edge, the other searched). 1 with *e, 0 if none, -1 on an error. */
static int box_edge(const ivset *T, int c, prob_t *P, const lines_t *L, const double *box, int te,
                    end_t *e) {
  double best[2];
  int j = ln_js(L, te)[0];
  double ve = sre_col_value(box, te, L->M, c);
  P->lb[c] = P->ub[c] = ve;
  int ok = sre_best_endpoint(P, T, c ^ 1, 0, ln_first(L, te), ln_st(L, te), ln_js(L, te), best, &j,
                             NULL, NULL, NULL);
  if (ok <= 0) return ok;
  e->v = ve;
  memcpy(e->u, best, sizeof best);
  e->conf = 1;
  e->j = j;
  return 1;
}

/* The box edge beyond a search's best: when the bracket's far line vn is the box edge and the
 * best confirmed point stops short of it, a landing flat to rounding along c can leave the
 * scan's samples on the edge line just outside T and the search's optimum anywhere in the
 * bracket. The end moves to the edge where the steps with the best's other control at the
 * edge and halfway to it are confirmed too (the same landing along the segment; a sliver on
 * the edge line alone does not move it); where only halfway is, to the last confirmed point
 * of that line refined to tol towards the edge (docs/regions.md, "Rules": "The box edge beyond
 * a search's best"). 1 with best moved, 0 if not, -1 on an error. */
static int edge_beyond_best(const ivset *T, int c, prob_t *P, double vn, int j, double *best) {
  double edge[2] = {best[0], best[1]}, mid[2] = {best[0], best[1]}, ctol = P->wk->E->ctol;
  edge[c] = vn;
  mid[c] = 0.5 * (best[c] + vn);
  prob_t Q = *P; /* the two steps: a bracket of their own, in the best's target interval */
  Q.a = T->v[j].lo;
  Q.b = T->v[j].hi;
  Q.j = j;
  Q.lb[c] = fmin(vn, best[c]);
  Q.ub[c] = fmax(vn, best[c]);
  int ok = sre_prob_confirm(&Q, mid, ctol), at_edge = 0;
  if (ok && !Q.err) at_edge = sre_prob_confirm(&Q, edge, ctol);
  /* the edge itself not confirmed (a step there can be degenerate): the line is refined to
   * tol between halfway, which is, and the edge */
  double in = mid[c], out = vn;
  for (int it = 0; ok && !at_edge && !Q.err && it < 64 && fabs(out - in) > 0.5 * P->wk->E->tol;
       ++it) {
    mid[c] = 0.5 * (in + out);
    if (sre_prob_confirm(&Q, mid, ctol))
      in = mid[c];
    else
      out = mid[c];
  }
  sre_prob_take_evals(P, &Q);
  if (P->err) return -1;
  if (ok) best[c] = at_edge ? vn : in;
  return ok;
}

/* Starts of the inner neighbour line: the starts of line ti (inside the piece) that lie far
 * (over 2 sample spacings of the other control) from every start of the end line (starts,
 * ns of them), searched from their own line outward (docs/regions.md, "Rules": "Starts of the
 * inner neighbour line"). Returns their count, into inner and jin. */
static int inner_line_starts(const engine_t *E, const double *box, int c, const lines_t *L, int ti,
                             const double *starts, int ns, double *inner, int *jin) {
  int nin = 0;
  if (ti < 0 || ti >= L->M) return 0;
  int Mo = c ? E->M0 : E->M1; /* one sample (a one-control model's point): no spacing */
  double sp = Mo > 1 ? (box[2 * (c ^ 1) + 1] - box[2 * (c ^ 1)]) / (Mo - 1.0) : 0.0;
  for (int k = 0; k < ln_n(L, ti); ++k) {
    int near = 0;
    for (int q = 0; q < ns && !near; ++q)
      near = fabs(ln_st(L, ti)[2 * k + (c ^ 1)] - starts[2 * q + (c ^ 1)]) <= 2.0 * sp;
    if (near) continue;
    memcpy(&inner[2 * nin], &ln_st(L, ti)[2 * k], sizeof(double) * 2);
    jin[nin++] = ln_js(L, ti)[k];
  }
  return nin;
}

/* Finer lines inside the bracket: no progress from the scan line ve (a kept step map up to
 * 0.01 tol beyond it is none): the extreme may sit on a thin sliver or another branch. Finer
 * lines inside the bracket [ve, vn] are scanned from the far side inward, and the search
 * starts again from the outermost one that meets the target. Returns ok (1 if best, *j hold
 * a confirmed end, possibly improved), or -1 on an error. */
static int finer_lines(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, prob_t *P,
                       int side, double ve, double vn, int ok, double *best, int *j) {
  for (int q = SUBLINES; q >= 1; --q) {
    double v = ve + (vn - ve) * q / (SUBLINES + 1.0);
    int js2[NSTART];
    double st2[2 * NSTART], b2[2];
    int n2 = sre_fresh_line_starts(wk, gs, T, c, v, js2, st2), j2;
    if (n2 < 0) return -1;
    if (n2 == 0) continue;
    int ok2 = sre_best_endpoint(P, T, c, side, n2, st2, js2, b2, &j2, NULL, NULL, NULL);
    if (ok2 < 0) return -1;
    if (ok2 && (!ok || (side ? b2[c] > best[c] : b2[c] < best[c]))) {
      memcpy(best, b2, sizeof(double) * 2);
      *j = j2;
      ok = 1;
    }
    break;
  }
  return ok;
}

/* Every start that reaches the far line goes on: the best point (in interval j) and every
 * other point the searches reached on the far line vn (reached, jr: nr of them) are the starts
 * of the next bracket (docs/regions.md, "Rules": "Every start that reaches the far line goes
 * on"). Returns their count, into starts and js. */
static int far_line_starts(const engine_t *E, int c, double vn, const double *best, int j,
                           const double *reached, const int *jr, int nr, double *starts, int *js) {
  memcpy(starts, best, sizeof(double) * 2);
  js[0] = j;
  int ns = 1;
  for (int k = 0; k < nr && ns < 2 * NSTART; ++k)
    if (fabs(reached[2 * k + c] - vn) <= 1e-3 * E->tol &&
        (reached[2 * k] != best[0] || reached[2 * k + 1] != best[1])) {
      memcpy(&starts[2 * ns], &reached[2 * k], sizeof(double) * 2);
      js[ns++] = jr[k];
    }
  return ns;
}

/* Reuse across steps (docs/regions.md, "Reuse across steps"): a refined end is noted with its
 * bracket's scan line te and every start its search began from (those of line te, then the
 * inner line's); at a later step the search of that bracket runs from the new starts only and
 * the noted end competes with its answer, when the noted end's active constraints do not
 * involve a moved end of the target. The key of ns starts and nin inner starts into key: their
 * count (more than SRE_REUSE_STARTS: such a search is not noted). */
static int reuse_key(const double *starts, int ns, const double *inner, int nin, double *key) {
  if (ns + nin > SRE_REUSE_STARTS) return ns + nin;
  if (ns) memcpy(key, starts, sizeof(double) * 2 * ns);
  if (nin) memcpy(key + 2 * ns, inner, sizeof(double) * 2 * nin); /* (inner NULL at an edge) */
  return ns + nin;
}

/* Of n starts (2 controls each, target intervals js), those the noted search r did not start
 * from, kept in order; returns their number. */
static int new_starts(const sre_endrec_t *r, double *st, int *js, int n) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    if (sre_reuse_had_start(r, &st[2 * k])) continue;
    memmove(&st[2 * m], &st[2 * k], sizeof(double) * 2);
    js[m++] = js[k];
  }
  return m;
}

/* The landing constraints count as inactive beyond this difference of q|q| from an end. */
static double reuse_margin(const engine_t *E) {
  return 1e3 * fmax(E->tol, E->ctol);
}

/* Notes the confirmed end e of this bracket and key with its landing: q1 (and the target
 * interval [a, b] its search was for) given, or from the grid state's kept step map of its
 * controls (q1 NULL; an end without one is not noted). 0, or -1 on an error. */
static int note_end(worker_t *wk, size_t i, const ivset *T, int c, int side, int te, int nk,
                    const double *key, const end_t *e, const double *q1ab) {
  if (!wk->reuse || !e->conf || e->j < 0 || e->j >= T->n) return 0;
  double v[3];
  if (q1ab)
    memcpy(v, q1ab, sizeof v);
  else {
    const double *m = sre_maps_find(wk, e->u[0], e->u[1]);
    if (!m) return 0;
    v[0] = m[2];
    v[1] = T->v[e->j].lo;
    v[2] = T->v[e->j].hi;
  }
  if (sre_reuse_note(wk->reuse, i, c, side, te, nk, key, e->u, v[0], v[1], v[2]))
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  return 0;
}

/* The end on this side (1: upper) of the run of lines t1..t2 that meet the target: the edge
 * line if a step there is confirmed, else refined inside the bracket of the run's outer line
 * and its outer neighbour, going on outward while the optimum sits on the bracket's far
 * side. Returns 0 with *e (e->conf 0: this side stays unconfirmed), -1 on an error. */
static int refine_side(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, prob_t *P,
                       const lines_t *L, int t1, int t2, int side, witness_t *wit, end_t *e) {
  engine_t *E = wk->E;
  const double *box = gs->box;
  int M = L->M;
  int te = side ? t2 : t1;
  int edge = side ? (te == M - 1) : (te == 0);
  double best[2];
  int j = ln_js(L, te)[0];
  e->conf = 0;
  P->lb[c ^ 1] = box[2 * (c ^ 1)];
  P->ub[c ^ 1] = box[2 * (c ^ 1) + 1];
  double key[2 * SRE_REUSE_STARTS];
  /* the bracket as one number: the run's end line on this side and the line te (two runs
   * split at a gap of the target have brackets of their own) */
#define BRACKET(te) ((side ? t2 : t1) * M + (te))
  if (edge || M == 1) {
    /* a box edge needs one confirmed point there: a noted one that lands in T still is */
    int nk = reuse_key(ln_st(L, te), ln_first(L, te), NULL, 0, key), jr = -1;
    const sre_endrec_t *r =
        wk->reuse ? sre_reuse_get(wk->reuse, gs->i, c, side, BRACKET(te), T, -1.0, &jr) : NULL;
    if (r) {
      double q1ab[3] = {r->q1, r->a, r->b};
      *e = (end_t){.v = sre_col_value(box, te, M, c), .u = {r->u[0], r->u[1]}, .j = jr, .conf = 1};
      wk->reused++;
      return note_end(wk, gs->i, T, c, side, BRACKET(te), nk, key, e, q1ab);
    }
    int ok = box_edge(T, c, P, L, box, te, e);
    if (ok < 0) return -1;
    if (ok) return note_end(wk, gs->i, T, c, side, BRACKET(te), nk, key, e, NULL);
    if (M == 1) return 0;        /* not confirmed: this side stays unconfirmed */
    te = side ? te - 1 : te + 1; /* bracket inward: [te, edge] */
    if (!ln_n(L, te)) return 0;
  }
  /* Refine inside the bracket [line te, its outer neighbour]; an optimum on the far
   * side means the scan missed a thin part: move the bracket outward and go on. */
  /* The starts are the scan's, not the previous step's endpoint
   * (docs/regions.md, "Rules": "No warm start from the previous step"). */
  double starts[2 * 2 * NSTART];
  int js[2 * NSTART], ns = 0;
  for (int k = 0; k < ln_n(L, te); ++k) {
    memcpy(&starts[2 * ns], &ln_st(L, te)[2 * k], sizeof(double) * 2);
    js[ns++] = ln_js(L, te)[k];
  }
  /* Starts of the inner neighbour line far (over 2 sample spacings of the other control)
   * from every start of line te, searched from their own line outward (bracket [inner
   * line, far line]; docs/regions.md, "Rules": "Starts of the inner neighbour line"). */
  double inner[2 * 2 * NSTART];
  int jin[2 * NSTART], ti = side ? te - 1 : te + 1;
  int nin = inner_line_starts(E, box, c, L, ti, starts, ns, inner, jin);
  int nk = reuse_key(starts, ns, inner, nin, key), te0 = te, plain = 1, jp = -1, from_prior = 0;
  const sre_endrec_t *prior =
      wk->reuse ? sre_reuse_get(wk->reuse, gs->i, c, side, BRACKET(te), T, reuse_margin(E), &jp)
                : NULL;
  double q1ab[3] = {0.0, 0.0, 0.0};
  if (prior) { /* the noted end stands: only the new starts are searched */
    q1ab[0] = prior->q1;
    q1ab[1] = prior->a;
    q1ab[2] = prior->b;
    ns = new_starts(prior, starts, js, ns);
    nin = new_starts(prior, inner, jin, nin);
  }
  j = ns ? js[0] : jp;
  P->land_max = -INFINITY;
  for (;;) {
    int tn = side ? te + 1 : te - 1;
    double vn = sre_col_value(box, tn, M, c), ve = sre_col_value(box, te, M, c);
    P->lb[c] = fmin(ve, vn);
    P->ub[c] = fmax(ve, vn);
    /* every start of the line: a run can hold several local extremes (runs_starts) */
    double reached[2 * 4 * NSTART];
    int jr[4 * NSTART], nr = 0;
    int ok = sre_best_endpoint(P, T, c, side, ns, starts, js, best, &j, reached, jr, &nr);
    if (ok < 0) return -1;
    if (nin) {
      double b2[2];
      double vi = sre_col_value(box, ti, M, c);
      int j2, n2 = 0;
      prob_t Q = *P; /* the inner starts' searches: a bracket of their own */
      Q.lb[c] = fmin(vi, vn);
      Q.ub[c] = fmax(vi, vn);
      int ok2 = sre_best_endpoint(&Q, T, c, side, nin, inner, jin, b2, &j2, &reached[2 * nr],
                                  &jr[nr], &n2);
      sre_prob_take_evals(P, &Q);
      if (ok2 < 0) return -1;
      nr += n2;
      if (ok2 && (!ok || (side ? b2[c] > best[c] : b2[c] < best[c]))) {
        memcpy(best, b2, sizeof b2);
        j = j2;
        ok = 1;
      }
      nin = 0; /* once, from the scan's lines */
    }
    if (prior && te == te0 && (!ok || (side ? prior->u[c] > best[c] : prior->u[c] < best[c]))) {
      memcpy(best, prior->u, sizeof best);
      j = jp;
      ok = from_prior = 1;
    }
    double win = sre_kept_window(E);
    if (!ok || (side ? best[c] <= ve + win : best[c] >= ve - win)) {
      ok = finer_lines(wk, gs, T, c, P, side, ve, vn, ok, best, &j);
      if (ok < 0) return -1;
      plain = from_prior = 0; /* the finer lines' starts depend on the target: not noted */
    }
    if (!ok) return 0; /* this side stays unconfirmed */
    if ((tn == 0 || tn == M - 1) && best[c] != vn) {
      int oe = edge_beyond_best(T, c, P, vn, j, best);
      if (oe < 0) return -1;
      if (oe) plain = from_prior = 0; /* its start is the best's: not noted */
    }
    e->v = best[c];
    memcpy(e->u, best, sizeof best);
    e->conf = 1;
    e->j = j;
    if (wit && !wit->ok) {
      wit->u[0] = best[0];
      wit->u[1] = best[1];
      wit->j = j;
      wit->ok = 1;
    }
    if (fabs(best[c] - vn) > 1e-3 * E->tol || tn == 0 || tn == M - 1) {
      /* noted only when no search of the bracket came near the landing's bounds */
      if (!plain || te != te0 || !(P->land_max < -reuse_margin(E))) return 0;
      wk->reused += from_prior;
      return note_end(wk, gs->i, T, c, side, BRACKET(te), nk, key, e, from_prior ? q1ab : NULL);
    }
    from_prior = 0;
    /* every start that reached the far line goes on from there
     * (docs/regions.md, "Rules": "Every start that reaches the far line goes on") */
    te = tn;
    ns = far_line_starts(E, c, vn, best, j, reached, jr, nr, starts, js);
  }
#undef BRACKET
}

/* One control (control 1 a point, one sample per line across control 0): a piece of the
 * feasible set inside the segment between samples t and t + 1, both viable and neither
 * landing in T, where the landing crosses T (docs/regions.md, "One control"). Both ends are
 * searched inside the segment from where it enters T, and pushed as a piece when one is
 * confirmed. 0 (nothing: no hit or no confirmed end), 1 (pushed), -1 on an error. */
static int segment_piece(worker_t *wk, const sre_state_t *gs, const ivset *T, prob_t *P, int t,
                         point_out_t *po, witness_t *wit, decs_t *decs) {
  engine_t *E = wk->E;
  const double *box = gs->box;
  int j;
  double w;
  if (!sre_line_hit(gs, T, 2 * t + 1, &j, &w)) return 0;
  double v1 = sre_col_value(box, t, E->M0, 0), v2 = sre_col_value(box, t + 1, E->M0, 0);
  double start[2] = {v1 + w * (v2 - v1), box[2]}, b[2][2];
  int ok[2], jb[2];
  P->lb[0] = v1;
  P->ub[0] = v2;
  P->lb[1] = P->ub[1] = box[2];
  for (int sd = 0; sd < 2; ++sd)
    if ((ok[sd] = sre_best_endpoint(P, T, 0, sd, 1, start, &j, b[sd], &jb[sd], NULL, NULL, NULL)) <
        0)
      return -1;
  if (!ok[0] && !ok[1]) {
    if (decs && decs_add(decs, v1, v2, 0, 0)) {
      sre_fail(wk, SR_ENOMEM);
      return -1;
    }
    return 0;
  }
  for (int sd = 0; sd < 2; ++sd)
    if (!ok[sd]) {
      memcpy(b[sd], b[!sd], sizeof b[sd]);
      jb[sd] = jb[!sd];
    }
  if (decs && decs_add(decs, b[0][0], fmax(b[0][0], b[1][0]), ok[0], ok[1])) {
    sre_fail(wk, SR_ENOMEM);
    return -1;
  }
  if (wit && !wit->ok) {
    memcpy(wit->u, b[0], sizeof wit->u);
    wit->j = jb[0];
    wit->ok = 1;
  }
  /* the two searches can meet at one point from either side, within ctol: a point piece */
  if (sre_po_push(po, 0, b[0][0], fmax(b[0][0], b[1][0]), b[0], b[1], jb[0], jb[1])) {
    sre_fail(wk, SR_ENOMEM);
    return -1;
  }
  return 1;
}

int sre_project(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, const ivset *cover,
                point_out_t *po, witness_t *wit, int decides) {
  ivset *out = &po->X[c];
  engine_t *E = wk->E;
  const double *box = gs->box;
  int M = c == 0 ? E->M0 : E->M1;
  out->n = 0;
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  lines_t L = {.M = M,
               .nst = malloc(sizeof(int) * M * (2 * NSTART + 2)),
               .st = malloc(sizeof(double) * M * 2 * 2 * NSTART)};
  if (!L.nst || !L.st) {
    free(L.nst);
    free(L.st);
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  }
  int any = 0;
  for (int t = 0; t < M; ++t)
    any += ln_rec(&L, t)[0] =
        sre_line_starts(E, gs, T, c ^ 1, t, 0, ln_js(&L, t), ln_st(&L, t), &ln_rec(&L, t)[1]);
  prob_t P = {
      .wk = wk, .nvar = 2, .s = gs->s, .ncon = E->m->def->ncon, .cover = cover, .cover_v = c};
  int status = 0;
  decs_t decs = {0};
  /* one control: the segments where the landing crosses T come first (see below) */
  if (!any && E->nu != 1) {
    status = project_thin(wk, gs, T, c, &P, po, wit, decides ? &decs : NULL) ? wk->status : 0;
    goto done;
  }
  for (int t = 0; t < M;) {
    if (!ln_n(&L, t)) {
      /* one control: a piece between two samples that both miss T */
      if (E->nu == 1 && t + 1 < M && !ln_n(&L, t + 1) &&
          segment_piece(wk, gs, T, &P, t, po, wit, decides ? &decs : NULL) < 0) {
        status = wk->status;
        goto done;
      }
      ++t;
      continue;
    }
    int t1 = t, t2 = t;
    /* a run of lines that meet the target, split where two neighbours meet no piece of it in
     * common: between them the landing crosses a gap of the target, and so may the feasible
     * set (docs/regions.md, "Rules": "Gaps of the target") */
    while (t2 + 1 < M && ln_n(&L, t2 + 1) && share_piece(&L, t2, t2 + 1)) ++t2;
    end_t e[2];
    for (int side = 0; side < 2; ++side)
      if (refine_side(wk, gs, T, c, &P, &L, t1, t2, side, wit, &e[side])) {
        status = wk->status;
        goto done;
      }
    /* Only confirmed points bound a piece: an unconfirmed end falls back to the confirmed
     * one (an inner bound, counted in stats), a piece with neither is dropped. */
    t = t2 + 1;
    if (!e[0].conf && !e[1].conf) {
      double v1 = sre_col_value(box, t1, M, c), v2 = sre_col_value(box, t2, M, c);
      if (decides && decs_add(&decs, v1, v2, 0, 0)) {
        status = sre_fail(wk, SR_ENOMEM);
        goto done;
      }
      continue;
    }
    int c0 = e[0].conf, c1 = e[1].conf;
    if (!e[0].conf) e[0] = e[1];
    if (!e[1].conf) e[1] = e[0];
    if (decides && decs_add(&decs, e[0].v, e[1].v, c0, c1)) {
      status = sre_fail(wk, SR_ENOMEM);
      goto done;
    }
    if (wit && !wit->ok) {
      wit->u[0] = e[0].u[0];
      wit->u[1] = e[0].u[1];
      wit->j = e[0].j;
      wit->ok = 1;
    }
    if (sre_po_push(po, c, e[0].v, e[1].v, e[0].u, e[1].u, e[0].j, e[1].j)) {
      status = sre_fail(wk, SR_ENOMEM);
      goto done;
    }
  }
  if (!any && !out->n) /* one control, no segment piece confirmed */
    status = project_thin(wk, gs, T, c, &P, po, wit, decides ? &decs : NULL) ? wk->status : 0;
done:
  if (!status && decides) decs_count(wk, out, &decs);
  free(decs.v);
  free(L.nst);
  free(L.st);
  return status;
}

/* Feasible values of control f at state gs with the other control fixed (a line solve):
 * pieces of samples and sample-to-sample segments that meet the target, each end refined by
 * NLopt inside its bracket (the fixed control has equal bounds). */
int sre_project_line(worker_t *wk, const sre_state_t *gs, const ivset *T, int f, ivset *out) {
  engine_t *E = wk->E;
  const double *box = gs->box;
  int M = f == 0 ? E->M0 : E->M1;
  out->n = 0;
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  int npos = 2 * M - 1;
  prob_t P = {.wk = wk, .nvar = 2, .s = gs->s, .ncon = E->m->def->ncon};
  P.lb[f ^ 1] = P.ub[f ^ 1] = box[2 * (f ^ 1)];
  for (int pos = 0; pos < npos;) {
    int j1 = -1;
    double w1 = 0.0;
    if (!sre_line_hit(gs, T, pos, &j1, &w1)) {
      ++pos;
      continue;
    }
    int p1 = pos, p2 = pos, j2 = j1;
    double w2 = w1;
    for (;;) {
      int jn = -1;
      double wn = 0.0;
      if (p2 + 1 < npos && sre_line_hit(gs, T, p2 + 1, &jn, &wn)) {
        ++p2;
        j2 = jn;
        w2 = wn;
      } else
        break;
    }
    double ends[2];
    for (int side = 0; side < 2; ++side) {
      int pe = side ? p2 : p1, j = side ? j2 : j1, t = pe / 2;
      double w = side ? w2 : w1;
      double lo_b, hi_b, start_f;
      P.a = T->v[j].lo;
      P.b = T->v[j].hi;
      if (pe % 2 == 0) { /* a sample: the boundary is beyond it, unless it is the box edge */
        if ((side && t == M - 1) || (!side && t == 0)) {
          double u[2];
          u[f] = ends[side] = sre_col_value(box, t, M, f);
          u[f ^ 1] = box[2 * (f ^ 1)];
          int ok = sre_prob_confirm(&P, u, E->ctol);
          if (P.err) return wk->status;
          sre_decided(wk, ok);
          continue;
        }
        int tn = side ? t + 1 : t - 1;
        lo_b = fmin(sre_col_value(box, t, M, f), sre_col_value(box, tn, M, f));
        hi_b = fmax(sre_col_value(box, t, M, f), sre_col_value(box, tn, M, f));
        start_f = sre_col_value(box, t, M, f);
      } else { /* a segment: the boundary is inside it */
        lo_b = sre_col_value(box, t, M, f);
        hi_b = sre_col_value(box, t + 1, M, f);
        start_f = lo_b + w * (hi_b - lo_b);
      }
      P.lb[f] = lo_b;
      P.ub[f] = hi_b;
      double start[2], best[2];
      start[f] = start_f;
      start[f ^ 1] = box[2 * (f ^ 1)];
      const double *starts[1] = {start};
      int ok = sre_solve_endpoint(&P, f, side, starts, 1, NULL, best);
      if (ok < 0) return wk->status;
      sre_decided(wk, ok);
      ends[side] = best[f];
    }
    if (ends[1] < ends[0]) ends[1] = ends[0];
    if (sr_ivs_push(out, ends[0], ends[1])) return sre_fail(wk, SR_ENOMEM);
    pos = p2 + 1;
  }
  return 0;
}

void sre_project_state(worker_t *wk, size_t i, void *arg) {
  const sre_project_args *a = arg;
  engine_t *E = wk->E;
  point_out_t *o = &a->outs[i];
  sre_state_t g = sre_grid_state(E, i);
  o->wit.ok = o->wit.kq = 0;
  if (sre_grid_scan(wk, i)) return; /* left out by continuation in blocks (sr_contin.h) */
  if (a->dnew && !sre_scan_meets(E, &g, a->dnew)) { /* nothing lands in the new part: the */
    o->X[0].n = o->X[1].n = 0;                      /* previous step's result stands */
    return;
  }
  const ivset *cv = a->cover;
  if (a->reuse) sre_reuse_begin(a->reuse, i);
  wk->reuse = a->reuse; /* for this state's projections only */
  if (E->fixed_c >= 0)
    sre_project_line(wk, &g, a->T, E->fixed_c ^ 1, &o->X[E->fixed_c ^ 1]);
  else if (!sre_project(wk, &g, a->T, 0, cv ? &cv[i] : NULL, o, &o->wit, 1) && a->need_p)
    sre_project(wk, &g, a->T, 1, cv ? &cv[E->N + i] : NULL, o, NULL, 1);
  wk->reuse = NULL;
}
