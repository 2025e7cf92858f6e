/* The neighbour repair of the extended regions, and their join with the previous step's. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_repair.h"
#include "sr_endpoint.h"
#include "sr_grid.h"

/* The neighbour repair (docs/regions.md, "Rules": "The neighbour repair"): a state that stands out
 * against its neighbours has each neighbour end solved again, from the neighbour's confirmed
 * controls, over the state's whole box. Every pass reads the previous pass's results only. */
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
      /* a state where the run of ends bends more than a smooth run would is retried
       * (docs/regions.md, "Rules": "Bending runs of ends") */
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
 * target interval j: 1 with best if confirmed, 0 if not, -1 on an error. A retry decides
 * nothing by itself: an end it moves is counted where it is moved. */
static int retry_end(worker_t *wk, size_t i, const ivset *T, int c, int side, const double *u0,
                     int j, double *best) {
  engine_t *E = wk->E;
  const double *box = &E->box[i * 4];
  if (j < 0 || j >= T->n || !(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  double st[2];
  prob_t P = sre_prob_in_box(wk, E->s[i], box, T, j, 1, u0, st);
  const double *sp[1] = {st};
  return sre_solve_endpoint(&P, c, side, sp, 1, NULL, best);
}

typedef struct {
  double lo, hi, u[4];
  int j[2];
} piece_t;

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
    if (sre_po_push(o, c, pc[r].lo, pc[r].hi, pc[r].u, &pc[r].u[2], pc[r].j[0], pc[r].j[1]))
      return -1;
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
        if (c == 0 && !o->wit.ok) {
          o->wit.u[0] = b[0];
          o->wit.u[1] = b[1];
          o->wit.j = j;
          o->wit.ok = 1;
        }
        /* the piece it continues: of those that meet the neighbour's piece, the nearest one
         * on the side it extends from, so that no gap between two of them is crossed (the
         * neighbour's piece can span a gap that this state has; docs/regions.md, "Rules":
         * "The neighbour repair") */
        int q = -1, inside = 0;
        for (int r = 0; r < np; ++r) {
          if (v >= pc[r].lo && v <= pc[r].hi) inside = 1;
          if (!(pc[r].lo <= nhi && pc[r].hi >= nlo)) continue;
          if (side ? (q < 0 || pc[r].lo <= v) : (q < 0 || pc[q].hi < v)) q = r;
        }
        if (inside) continue;
        if (q >= 0) {
          if (side && v > pc[q].hi + E->tol) {
            pc[q].hi = v;
            memcpy(&pc[q].u[2], b, sizeof b);
            pc[q].j[1] = j;
            any = 1;
            sre_decided(wk, 1);
          } else if (!side && v < pc[q].lo - E->tol) {
            pc[q].lo = v;
            memcpy(pc[q].u, b, sizeof b);
            pc[q].j[0] = j;
            any = 1;
            sre_decided(wk, 1);
          }
          continue;
        }
        if (np == REPAIR_MAX) continue;
        /* a piece of its own: its other end from the same point */
        double b2[2];
        int ok2 = retry_end(wk, i, T, c, !side, b, j, b2);
        if (ok2 < 0) return -1;
        sre_decided(wk, 1);   /* the retried end */
        sre_decided(wk, ok2); /* its other end (the same point if not confirmed) */
        piece_t *n = &pc[np++];
        const double *ulo = side ? (ok2 ? b2 : b) : b, *uhi = side ? b : (ok2 ? b2 : b);
        n->lo = ulo[c];
        n->hi = uhi[c];
        if (n->hi < n->lo) {
          double t = n->lo;
          n->lo = n->hi;
          n->hi = t;
          const double *tu = ulo;
          ulo = uhi;
          uhi = tu;
        }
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

/* The extended regions joined with the previous step's (docs/regions.md, "Rules": "Join with the
 * previous step"). Target interval indices of the old ends are mapped to the new target Tn. */
int sre_po_union_prev(point_out_t *o, const point_out_t *pv, const ivset *Tp, const ivset *Tn) {
  for (int c = 0; c < 2; ++c) {
    if (pv->X[c].n == 0) continue;
    piece_t *pc = malloc(sizeof(piece_t) * (size_t)(o->X[c].n + pv->X[c].n));
    if (!pc) return -1;
    int np = po_pieces(o, c, pc), n0 = np;
    np += po_pieces(pv, c, pc + n0);
    for (int r = n0; r < np; ++r)
      for (int e = 0; e < 2; ++e) pc[r].j[e] = sr_ivs_remap(pc[r].j[e], Tp, Tn);
    int st = po_set(o, c, pc, np);
    free(pc);
    if (st) return -1;
  }
  if (!o->wit.ok && pv->wit.ok) {
    o->wit = pv->wit;
    o->wit.j = sr_ivs_remap(pv->wit.j, Tp, Tn);
    if (o->wit.j < 0) o->wit.ok = 0;
  }
  return 0;
}

int sre_repair_point(worker_t *wk, size_t i, const ivset *T, const point_out_t *snap, int need_p,
                     const ivset *prev, point_out_t *o, unsigned char *chg) {
  engine_t *E = wk->E;
  int changed = 0;
  if (sre_po_copy(&snap[i], o)) return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  for (int c = 0; c < (need_p ? 2 : 1); ++c)
    if (needs_repair(snap, prev, i, E->N, c, E->tol) &&
        repair_control(wk, i, T, c, snap, o, &changed))
      return wk->status ? wk->status : sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  chg[i] = (unsigned char)changed;
  return 0;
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

/* The repair pass's inputs and outputs (the runner's function below). */
typedef struct {
  const ivset *T;
  const point_out_t *snap; /* [N] the results the retries read */
  int need_p;
  const unsigned char *todo; /* [N] states to retry */
  point_out_t *rep;          /* [N] their new results */
  unsigned char *chg;        /* [N] which changed */
  const ivset *prev;         /* the previous step's extended regions ([c * N + i]), or NULL */
} repair_args_t;

static void repair_state(worker_t *wk, size_t i, void *arg) {
  const repair_args_t *a = arg;
  if (a->todo[i]) sre_repair_point(wk, i, a->T, a->snap, a->need_p, a->prev, &a->rep[i], a->chg);
}

/* 'pouts' (or NULL): the previous step's repaired results, of which outs holds the union with
 * this step's; a state is retried only if it or a neighbour changed since (the retries start
 * from the neighbours' ends, and the previous step's retries from the same ends are in it). */
int sre_repair_grid(engine_t *E, const ivset *T, point_out_t *outs, int need_p, const ivset *prev,
                    const point_out_t *pouts, long *evals, long *endpoints, long *unconfirmed) {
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
    repair_args_t a = {
        .T = T, .snap = outs, .need_p = need_p, .todo = todo, .rep = rep, .chg = chg, .prev = prev};
    sre_pass_t pass = {.state = repair_state, .arg = &a};
    status = sre_run_grid(E, &pass, evals, endpoints, unconfirmed);
    if (status) break;
    for (size_t i = 0; i < N; ++i)
      if (chg[i]) {
        point_out_t t = outs[i];
        outs[i] = rep[i];
        rep[i] = t;
      }
    memset(todo, 0, N);
    for (size_t i = 0; i < N; ++i) {
      if (!chg[i]) continue;
      for (size_t q = i > 0 ? i - 1 : 0; q <= i + 1 && q < N; ++q)
        for (int c = 0; c < (need_p ? 2 : 1); ++c)
          if (needs_repair(outs, prev, q, N, c, E->tol)) todo[q] = 1;
    }
  }
  for (size_t i = 0; rep && i < N; ++i) sre_po_free(&rep[i]);
  free(rep);
  free(todo);
  free(chg);
  return status;
}
