/* pre(T) as intervals: membership at grid states, boundaries refined between them with the
 * state as a variable, probe states between grid states; the kernel's membership test. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_preimage.h"
#include "sr_endpoint.h"
#include "sr_grow.h"
#include "sr_scan.h"

/* An end e (side 1: upper) of pre(T) set, noted with its witness w (state, u0, u1; NULL: none
 * kept) when the driver asks for them (E->ends). */
static void note_end(worker_t *wk, int side, double e, const double *w) {
  sre_ends_t *L = wk->E->ends;
  if (!L || wk->status) return;
  sre_end_t *v = sr_grow(L->v, &L->cap, L->n, sizeof *v, 8);
  if (!v) {
    sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
    return;
  }
  L->v = v;
  sre_end_t *d = &L->v[L->n++];
  *d = (sre_end_t){.e = e, .side = side, .ok = w != NULL};
  d->s = w ? w[0] : NAN;
  d->u[0] = w ? w[1] : NAN;
  d->u[1] = w ? w[2] : NAN;
}

/* Whether the step from state s with controls u is viable to ctol (the box's and the landing's
 * margins aside) and lands in K: 1 with the witness in *w, 0 if not, < 0 on an error. */
static int lands_in(worker_t *wk, double s, const double *u, const ivset *K, witness_t *w) {
  engine_t *E = wk->E;
  const sr_model_def *d = E->m->def;
  double q1, mg[SR_MAX_CON];
  int32_t f;
  if (sre_eval_full(wk, SRE_PK_OTHER, s, u[0], u[1], &q1, mg, &f)) return -1;
  int ok = 1;
  for (int k = 0; k < d->ncon && ok; ++k)
    if (!((d->margin_box && d->margin_box[k]) || (d->margin_landing && d->margin_landing[k])))
      ok = -sre_clampm(mg[k]) <= E->ctol;
  if (!ok || sr_ivs_meets(K, q1, q1) < 0) return 0;
  w->u[0] = u[0];
  w->u[1] = u[1];
  w->q1 = q1;
  w->kq = 1;
  w->ok = 1;
  return 1;
}

/* Membership of grid state i in pre(K), for the viability kernel: a witness (one confirmed
 * step landing in K) is all it needs, not the extended sets. The previous iteration's witness
 * if it still lands in K; at a state whose scan continuation in blocks left out, the
 * controls confirmed there before (the witness, then the ends of its pieces), each by a step
 * map, before its scan is made; else the viable scan sample landing deepest inside K,
 * confirmed by the step map; else the projection onto K. o->X[0] holds the witness's step
 * length as a point (a member), or nothing. */
int sre_kernel_point(worker_t *wk, size_t i, const ivset *K, point_out_t *o) {
  engine_t *E = wk->E;
  witness_t *w = &o->wit;
  sre_state_t g = sre_grid_state(E, i);
  const double *box = g.box;
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) {
    o->X[0].n = o->X[1].n = 0;
    w->ok = 0;
    return 0;
  }
  int j = w->ok && w->kq ? sr_ivs_meets(K, w->q1, w->q1) : -1;
  if (j < 0 && E->scanned && !E->scanned[i]) {
    double cand[2 * 9];
    int nc = 0;
    if (w->ok) {
      memcpy(cand, w->u, sizeof(double) * 2);
      nc = 1;
    }
    for (int c = 0; c < 2; ++c)
      for (int k = 0; k < o->X[c].n && nc + 2 <= 9; ++k)
        for (int e = 0; e < 2; ++e, ++nc)
          memcpy(&cand[2 * nc], &o->eu[c][4 * k + 2 * e], sizeof(double) * 2);
    for (int k = 0; k < nc && j < 0; ++k) {
      witness_t cw = {.ok = 0};
      int r = lands_in(wk, g.s, &cand[2 * k], K, &cw);
      if (r < 0) return wk->status;
      if (r) {
        *w = cw;
        j = sr_ivs_meets(K, w->q1, w->q1);
      }
    }
  }
  o->X[0].n = o->X[1].n = 0;
  if (j < 0) {
    w->ok = 0;
    if (sre_grid_scan(wk, i)) return wk->status; /* left out by continuation in blocks */
    double depth = -1.0;
    int kb = -1;
    for (int k = 0; k < E->M0 * E->M1; ++k) {
      double q = g.q1[k];
      int jj;
      if (!g.viable[k] || (jj = sr_ivs_meets(K, q, q)) < 0) continue;
      double dq = fmin(q - K->v[jj].lo, K->v[jj].hi - q);
      if (dq > depth) {
        depth = dq;
        kb = k;
      }
    }
    if (kb >= 0) {
      double u[2] = {sre_col_value(box, kb / E->M1, E->M0, 0),
                     sre_col_value(box, kb % E->M1, E->M1, 1)};
      int r = lands_in(wk, g.s, u, K, w);
      if (r < 0) return wk->status;
      if (r) j = sr_ivs_meets(K, w->q1, w->q1);
    }
    if (!w->ok) {
      w->kq = 0;
      if (sre_project(wk, &g, K, 0, NULL, o, w, 0)) return wk->status; /* membership only */
      o->X[0].n = 0;
      j = w->ok ? w->j : -1;
    }
  }
  if (!w->ok) return 0;
  w->j = j;
  if (sre_po_push(o, 0, w->u[0], w->u[0], w->u, w->u, j, j))
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  return 0;
}

/* A probe: a state between grid states, scanned and projected on data of its own: the state's
 * box, scan samples and record, and two workers of its own (no kept step maps) that step on
 * the works of the worker wk that asks: the scan's on wk->ws (the scan model; wk->w for the
 * box), the projection's on wk->w. wk gets their counters and first error at the end. */
typedef struct {
  sre_state_t st;
  double box[4];
  sr_rec rec;
  worker_t scan, proj;
} probe_t;

static int probe_open(worker_t *wk, double s, probe_t *pr) {
  engine_t *E = wk->E;
  size_t cells = (size_t)E->M0 * E->M1, nc = (size_t)E->cg.n + 1;
  memset(pr, 0, sizeof *pr);
  pr->st.i = SRE_NOT_GRID; /* no grid state: nothing noted for reuse */
  pr->st.s = s;
  pr->st.box = pr->box;
  pr->st.rec = E->se_on ? &pr->rec : NULL;
  pr->st.viable = malloc(cells);
  pr->st.q1 = malloc(sizeof(double) * cells);
  pr->scan = (worker_t){.E = E, .w = wk->ws, .wb = wk->w, .scan = 1, .maps_s = NAN};
  pr->proj = (worker_t){.E = E, .w = wk->w, .maps_s = NAN};
  pr->scan.cache = malloc(sizeof(double) * 2 * nc);
  if (!pr->st.viable || !pr->st.q1 || !pr->scan.cache)
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory for a probe state"));
  pr->proj.cache = pr->scan.cache + nc;
  pr->scan.cache[0] = pr->proj.cache[0] = NAN;
  return 0;
}

/* A probe's worker done: its counters and first error go to wk. */
static void probe_worker_done(worker_t *wk, const worker_t *pw) {
  wk->evals += pw->evals;
  wk->endpoints += pw->endpoints;
  wk->unconfirmed += pw->unconfirmed;
  wk->se_evals += pw->se_evals;
  wk->full_calls += pw->full_calls;
  sre_prof_add(&wk->prof, &pw->prof);
  if (pw->status && !wk->status) {
    wk->status = pw->status;
    memcpy(wk->msg, pw->msg, sizeof wk->msg);
  }
}

static void probe_close(worker_t *wk, probe_t *pr) {
  probe_worker_done(wk, &pr->scan);
  probe_worker_done(wk, &pr->proj);
  free(pr->st.viable);
  free(pr->st.q1);
  free(pr->scan.cache);
  sr_rec_free(&pr->rec);
}

/* Whether state s (between grid states) is in pre(T): the scan and the projection of a grid
 * state, on a probe of its own. 1 with a confirmed witness, 0 if none, < 0 on error; box: the
 * probe's control box (4 values: lo0, hi0, lo1, hi1). */
static int probe_state(worker_t *wk, double s, const ivset *T, witness_t *wit, double *box) {
  engine_t *E = wk->E;
  if (!wk->ws && sr_work_create(&E->scan_m, &wk->ws)) return sre_fail(wk, SR_ENOMEM);
  probe_t pr;
  point_out_t po = {0};
  po.wit.ok = 0;
  if (!probe_open(wk, s, &pr) && !sre_scan_point_kept(&pr.scan, &pr.st)) {
    memcpy(box, pr.box, sizeof pr.box);
    pr.proj.cur = E->se_on && pr.rec.n > 0 ? &pr.rec : NULL;
    sre_project(&pr.proj, &pr.st, T, 0, NULL, &po, &po.wit, 0); /* a probe decides no end */
  }
  probe_close(wk, &pr);
  *wit = po.wit;
  sre_po_free(&po);
  if (wk->status) return wk->status;
  return wit->ok && wit->j >= 0 && wit->j < T->n;
}

int sre_witness_holds(worker_t *wk, const double *w, const ivset *T) {
  engine_t *E = wk->E;
  double q1, mg[SR_MAX_CON];
  int32_t f;
  if (sre_eval_full(wk, SRE_PK_CONFIRM, w[0], w[1], w[2], &q1, mg, &f)) return wk->status;
  for (int k = 0; k < T->n; ++k) {
    int ok = 0;
    if (sr_region_step_confirms(E->m, w[0], w + 1, q1, mg, T->v[k].lo, T->v[k].hi, E->ctol, &ok))
      return sre_fail(wk, SR_EINTERNAL);
    if (ok) return 1;
  }
  return 0;
}

int sre_probe_witness(worker_t *wk, double s, const ivset *T, double *w) {
  witness_t pw = {.ok = 0};
  double box[4];
  int mem = probe_state(wk, s, T, &pw, box);
  if (mem == 1) {
    w[0] = s;
    w[1] = pw.u[0];
    w[2] = pw.u[1];
  }
  return mem;
}

/* The extreme state (side 1: largest) of pre(T) within [lo, hi], from state s0 with controls
 * u0 landing in T's interval j0; the controls range over the union of the boxes bl, bh. 1 with
 * *e, its controls ub and interval *jb if confirmed, 0 if not, < 0 on error. */
static int refine_state(worker_t *wk, const ivset *T, int side, double lo, double hi,
                        const double *bl, const double *bh, double s0, const double *u0, int j0,
                        double *e, double *ub, int *jb) {
  engine_t *E = wk->E;
  prob_t P = {
      .wk = wk, .nvar = 3, .ncon = E->m->def->ncon, .a = T->v[j0].lo, .b = T->v[j0].hi, .j = j0};
  P.lb[0] = lo;
  P.ub[0] = hi;
  for (int c = 0; c < 2; ++c) {
    double l1 = bl[2 * c], h1 = bl[2 * c + 1], l2 = bh[2 * c], h2 = bh[2 * c + 1];
    int e1 = l1 <= h1, e2 = l2 <= h2;
    P.lb[1 + c] = e1 && e2 ? fmin(l1, l2) : (e1 ? l1 : l2);
    P.ub[1 + c] = e1 && e2 ? fmax(h1, h2) : (e1 ? h1 : h2);
  }
  double start[3] = {s0, u0[0], u0[1]},
         far[3] = {side ? hi - 0.5 * E->tol : lo + 0.5 * E->tol, u0[0], u0[1]}, b3[3];
  const double *starts[2] = {start, far};
  int ok = sre_solve_endpoint(&P, 0, side, starts, 2, NULL, b3);
  if (ok <= 0) return ok;
  *e = b3[0];
  ub[0] = b3[1];
  ub[1] = b3[2];
  *jb = P.j;
  return 1;
}

/* A refined end e of pre(T) with the next grid state g beyond it outside: the state halfway is
 * probed, and while it is in pre(T) the end is refined again from there
 * (docs/regions.md, "Rules": "Probes beyond a refined boundary"). refined: e is the answer of
 * a refinement; a probe outside pre(T) beyond an end that is not (a probe whose refinement
 * stalled) leaves the boundary somewhere between them: unconfirmed. w (state, u0, u1): the
 * witness of *e, moved with it. */
/* probes per end (a probe is cheap on the structured path, a scan of integrated steps on the
 * generic one); an end still open after them is unconfirmed (*open = 1). On the generic path
 * the probes that go on halving alone after a refinement stalled first search a witness from
 * the previous probe's (probe_by_witness); those count to 40 only, the scanned ones to 6. */
#define PROBE_MAX(E) ((E)->se_on ? 40 : 6)
#define PROBE_ALL    40

/* Whether state s is in pre(T) by a step searched from the controls of a witness w of a probe
 * next to it (SLSQP over s's control box, landing in w's interval of T) and confirmed by a step
 * map: 1 with the witness in *wit and the box in box, 0 if none was confirmed (the probe is
 * then scanned), < 0 on an error. The structured path's probes are scanned (cheap there). */
static int probe_by_witness(worker_t *wk, double s, const ivset *T, const witness_t *w,
                            witness_t *wit, double *box) {
  engine_t *E = wk->E;
  if (E->se_on || !w->ok || w->j < 0 || w->j >= T->n) return 0;
  worker_t bw = {.E = E, .w = wk->w, .wb = wk->w, .maps_s = NAN};
  sre_state_t st = {.i = SRE_NOT_GRID, .s = s, .box = box};
  if (sre_scan_box(&bw, &st)) {
    if (!wk->status) {
      wk->status = bw.status;
      memcpy(wk->msg, bw.msg, sizeof wk->msg);
    }
    return -1;
  }
  if (!(box[0] <= box[1]) || !(box[2] <= box[3])) return 0;
  double u0[2], best[2];
  prob_t P = sre_prob_in_box(wk, s, box, T, w->j, 1, w->u, u0);
  const double *sp[1] = {u0};
  int ok = sre_solve_endpoint(&P, 0, 1, sp, 1, NULL, best);
  if (ok < 0) return -1;
  if (ok != 1) return 0;
  *wit = (witness_t){.u = {best[0], best[1]}, .j = w->j, .ok = 1};
  return 1;
}

static int probe_beyond(worker_t *wk, const ivset *T, int side, size_t ig, int refined, double *e,
                        double *w, int *open) {
  engine_t *E = wk->E;
  double g = E->s[ig];
  int refine = 1, scans = 0;
  witness_t last = {.ok = 0};
  *open = 0;
  for (int it = 0; fabs(g - *e) > E->tol; ++it) {
    if (it == PROBE_ALL || scans == PROBE_MAX(E)) {
      *open = 1;
      break;
    }
    double m = 0.5 * (*e + g), e2, u2[2];
    witness_t pw = {.ok = 0};
    double pbox[4];
    int mem = !refine ? probe_by_witness(wk, m, T, &last, &pw, pbox) : 0;
    if (mem < 0) return wk->status;
    if (!mem) {
      mem = probe_state(wk, m, T, &pw, pbox);
      ++scans;
    }
    if (mem < 0) return wk->status;
    if (!mem) {
      *open = !refined;
      break;
    }
    last = pw;
    *e = m;
    w[0] = m;
    w[1] = pw.u[0];
    w[2] = pw.u[1];
    refined = 0;
    if (!refine) continue;
    int j2, ok = refine_state(wk, T, side, fmin(m, g), fmax(m, g), pbox, &E->box[4 * ig], m, pw.u,
                              pw.j, &e2, u2, &j2);
    if (ok < 0) return wk->status;
    /* a refinement that gets no further than tol beyond the probe is not tried again: the
     * probes go on alone (docs/regions.md, "Rules": "A refinement that stalls") */
    if (ok && (side ? e2 > m + E->tol : e2 < m - E->tol)) {
      *e = w[0] = e2;
      w[1] = u2[0];
      w[2] = u2[1];
      refined = 1;
    } else
      refine = 0;
  }
  return 0;
}

/* The grid cell [s[a], s[a + 1]] that holds state v (the last one for v beyond it). */
static size_t cell_of(const engine_t *E, double v) {
  size_t a = 0;
  while (a + 2 < E->N && E->s[a + 1] <= v) ++a;
  return a;
}

#define PRE_STARTS 4  /* pieces per projection whose ends start a boundary refinement */
#define DETECT_N   32 /* probes of a coarse grid's state interval for pieces between grid states */
/* pre(T) as intervals from the grid membership, boundaries refined between grid states.
 * The result is joined with T (keep 1: C_n = C_{n-1} u pre) or intersected with it (keep 0:
 * the kernel), so a bracket that lies inside T (keep 1) or whose inside misses T (keep 0)
 * cannot change it by more than tol and is not refined. */
/* End sd (1: upper) of the piece of pre(T) around probe state v, a member with witness pw and
 * box bx: refined from v out to grid state g, then probed beyond; *e starts at v. 0, or -1 on
 * an error. */
static int end_from_probe(worker_t *wk, const ivset *T, double v, size_t g, int sd,
                          const double *bx, const witness_t *pw, double *e) {
  engine_t *E = wk->E;
  double e2, u2[2];
  int j2;
  *e = v;
  double w[3] = {v, pw->u[0], pw->u[1]};
  int ok = refine_state(wk, T, sd, fmin(v, E->s[g]), fmax(v, E->s[g]), bx, &E->box[4 * g], v, pw->u,
                        pw->j, &e2, u2, &j2);
  if (ok < 0) return -1;
  if (ok && (sd ? e2 > v : e2 < v)) {
    *e = w[0] = e2;
    w[1] = u2[0];
    w[2] = u2[1];
  }
  int open = 0;
  if (probe_beyond(wk, T, sd, g, ok > 0, e, w, &open)) return -1;
  sre_decided(wk, ok > 0 && !open); /* the refined end (else an inner bound: unconfirmed) */
  note_end(wk, sd, *e, w);
  return wk->status ? -1 : 0;
}

/* The piece of pre(T) around state v, between grid states a and a + 1 neither of which is in
 * it: v is probed, and from its witness both ends are refined out to the grid states and
 * probed beyond. 1 with [lim[0], lim[1]], 0 if v is not in pre(T), < 0 on an error. */
static int piece_around(worker_t *wk, const ivset *T, double v, size_t a, double *lim) {
  witness_t pw = {.ok = 0};
  double bx[4];
  int mem = probe_state(wk, v, T, &pw, bx);
  if (mem <= 0) return mem;
  for (int sd = 0; sd < 2; ++sd)
    if (end_from_probe(wk, T, v, sd ? a + 1 : a, sd, bx, &pw, &lim[sd])) return -1;
  return 1;
}

/* [lo, hi] joined into extra (tmp: scratch); -1 if out of memory (wk's error set). */
static int extra_add(worker_t *wk, ivset *extra, ivset *tmp, double lo, double hi) {
  ivset one = {0};
  int bad = sr_ivs_push(&one, lo, hi) || sr_ivs_union(extra, &one, tmp) || sr_ivs_copy(tmp, extra);
  sr_ivs_free(&one);
  if (!bad) return 0;
  sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  return -1;
}

/* extra joined into out unless wk has failed; extra and tmp freed. Returns wk's status. */
static int extra_join(worker_t *wk, ivset *out, ivset *extra, ivset *tmp) {
  int st = wk->status;
  if (!st && extra->n && (sr_ivs_union(out, extra, tmp) || sr_ivs_copy(tmp, out)))
    st = sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory"));
  sr_ivs_free(extra);
  sr_ivs_free(tmp);
  return st;
}

/* Boundary starts: the witness and every confirmed end of both projections at state ie
 * (docs/regions.md, "Rules": "Boundary starts: every confirmed end"); returns their count. */
static int boundary_starts(const point_out_t *o, double (*cu)[2], int *cj) {
  const witness_t *wt = &o->wit;
  int nc = 0;
  cu[nc][0] = wt->u[0];
  cu[nc][1] = wt->u[1];
  cj[nc++] = wt->j;
  for (int c = 0; c < 2; ++c)
    for (int k = 0; k < o->X[c].n && k < PRE_STARTS; ++k)
      for (int e = 0; e < 2; ++e) {
        cu[nc][0] = o->eu[c][4 * k + 2 * e];
        cu[nc][1] = o->eu[c][4 * k + 2 * e + 1];
        cj[nc++] = o->ej[c][2 * k + e];
      }
  return nc;
}

/* End side (1: upper) of the run of member grid states ending at ie: refined in the bracket
 * [s_ie, its outer neighbour] with the state as a variable (P: the problem, its bounds set
 * here), the bracket moved outward while the optimum is on it, then probed beyond. A bracket
 * inside T (keep 1) or whose inside misses T (keep 0) is not refined. *end starts at s_ie.
 * -1 on an error (wk's status). */
static int pre_end(worker_t *wk, prob_t *P, const ivset *T, const point_out_t *outs, int keep,
                   size_t ie, int side, double *end) {
  engine_t *E = wk->E;
  size_t N = E->N;
  double cu[1 + 4 * PRE_STARTS][2];
  int cj[1 + 4 * PRE_STARTS], nc = boundary_starts(&outs[ie], cu, cj);
  size_t gin = 0;
  int probe = 0, conf = 1;
  double w[3] = {E->s[ie], cu[0][0], cu[0][1]}; /* the witness of *end: the grid state's first */
  for (;;) {
    size_t in = side ? ie + 1 : ie - 1;
    P->lb[0] = fmin(E->s[ie], E->s[in]);
    P->ub[0] = fmax(E->s[ie], E->s[in]);
    if (keep ? sr_ivs_covers(T, P->lb[0], P->ub[0], E->tol)
             : !sr_ivs_meets_open(T, P->lb[0], P->ub[0], E->tol)) {
      *end = E->s[ie];
      break;
    }
    gin = in;
    probe = 1;
    const double *b1 = &E->box[ie * 4], *b2 = &E->box[in * 4];
    for (int c = 0; c < 2; ++c) {
      double l1 = b1[2 * c], h1 = b1[2 * c + 1], l2 = b2[2 * c], h2 = b2[2 * c + 1];
      P->lb[1 + c] = (l2 <= h2) ? fmin(l1, l2) : l1;
      P->ub[1 + c] = (l2 <= h2) ? fmax(h1, h2) : h1;
    }
    double best[3] = {0.0, 0.0, 0.0};
    int have = 0, jb = cj[0];
    cand_pool_t pool; /* every start's points pooled, the most extreme one confirmed */
    pool.n = 0;
    for (int q = 0; q < nc; ++q) {
      if (cj[q] < 0 || cj[q] >= T->n) continue;
      P->a = T->v[cj[q]].lo;
      P->b = T->v[cj[q]].hi;
      P->j = cj[q];
      double start[3] = {E->s[ie], cu[q][0], cu[q][1]}, b3[3];
      /* second start: the same controls just inside the far end of the bracket */
      double far[3] = {side ? P->ub[0] - 0.5 * E->tol : P->lb[0] + 0.5 * E->tol, start[1],
                       start[2]};
      const double *starts[2] = {start, far};
      int dup = 0; /* piece ends often repeat the witness */
      for (int r = 0; r < q && !dup; ++r)
        dup = cj[r] == cj[q] && cu[r][0] == cu[q][0] && cu[r][1] == cu[q][1];
      if (dup) continue;
      prob_t Q = *P;
      Q.slsqp_only = q > 0; /* the extra starts: SLSQP only, fewer evaluations */
      int ok = sre_solve_endpoint(&Q, 0, side, starts, 2, &pool, b3);
      sre_prob_take_evals(P, &Q);
      if (ok < 0) return -1;
    }
    have = sre_cand_pick(P, pool.v, &pool.n, 0, side ? -1.0 : 1.0, best);
    if (have < 0) return -1;
    if (have) jb = P->j;
    conf = conf && have;
    *end = have ? best[0] : E->s[ie];
    if (have) memcpy(w, best, sizeof w);
    if (!have || fabs(best[0] - E->s[in]) > 1e-3 * E->tol || in == 0 || in == N - 1) break;
    ie = in;
    nc = 1; /* go on from the best point */
    cu[0][0] = best[1];
    cu[0][1] = best[2];
    cj[0] = jb;
  }
  int open = 0;
  if (probe && probe_beyond(wk, T, side, gin, conf, end, w, &open)) return -1;
  if (probe) sre_decided(wk, conf && !open); /* this end of pre(T) */
  note_end(wk, side, *end, w);
  return wk->status ? -1 : 0;
}

/* pre(T) from the grid: each run of member grid states one interval, its ends refined
 * (pre_end). 0, or -1 on an error (wk's status). */
static int pre_from_grid(worker_t *wk, const ivset *T, const point_out_t *outs, int keep,
                         ivset *out) {
  engine_t *E = wk->E;
  size_t N = E->N;
  prob_t P = {.wk = wk, .nvar = 3, .ncon = E->m->def->ncon};
  for (size_t i = 0; i < N;) {
    if (outs[i].X[0].n == 0) {
      ++i;
      continue;
    }
    size_t i1 = i, i2 = i;
    while (i2 + 1 < N && outs[i2 + 1].X[0].n > 0) ++i2;
    double ends[2];
    for (int side = 0; side < 2; ++side) {
      size_t ie = side ? i2 : i1;
      int edge = side ? (ie == N - 1) : (ie == 0);
      ends[side] = E->s[ie];
      if (edge || !outs[ie].wit.ok) { /* the state interval's bound, or no witness kept */
        note_end(wk, side, ends[side], NULL);
        if (wk->status) return -1;
        continue;
      }
      if (pre_end(wk, &P, T, outs, keep, ie, side, &ends[side])) return -1;
    }
    if (sr_ivs_push(out, ends[0], ends[1])) {
      sre_fail(wk, SR_ENOMEM);
      return -1;
    }
    i = i2 + 1;
  }
  return 0;
}

/* Seeds (the kernel): at the middle of each piece of seeds (C_inf) inside T, where neither
 * grid state around is in pre(T), a probe starts the piece of pre(T) there (docs/regions.md,
 * "The viability kernel": "Seeds"); the pieces found go to extra. */
static void kernel_seeds(worker_t *wk, const ivset *T, const point_out_t *outs, const ivset *seeds,
                         const ivset *out, ivset *extra, ivset *merged) {
  engine_t *E = wk->E;
  size_t N = E->N;
  for (int k = 0; seeds && k < seeds->n && !wk->status; ++k) {
    double v = 0.5 * (seeds->v[k].lo + seeds->v[k].hi);
    if (!(v > E->s[0] && v < E->s[N - 1]) || !sr_ivs_contains(T, v) || sr_ivs_contains(out, v) ||
        sr_ivs_contains(extra, v))
      continue;
    size_t a = cell_of(E, v);
    if (v == E->s[a] || outs[a].X[0].n > 0 || outs[a + 1].X[0].n > 0) continue;
    double lim[2];
    int got = piece_around(wk, T, v, a, lim);
    if (got < 0 || (got && extra_add(wk, extra, merged, lim[0], lim[1]))) break;
  }
}

/* Probes next to the target's ends: next to an end of T, outside it (10 tol away), where
 * neither grid state around is in pre(T), that state is probed, and from its witness the
 * piece of pre(T) there is refined out to the grid state beyond; the pieces go to extra. */
static void probes_next_to_target(worker_t *wk, const ivset *T, const point_out_t *outs,
                                  ivset *extra, ivset *merged) {
  engine_t *E = wk->E;
  size_t N = E->N;
  double dl = 10.0 * E->tol;
  for (int k = 0; k < T->n && !wk->status; ++k)
    for (int sd = 0; sd < 2; ++sd) {
      double v = sd ? T->v[k].hi + dl : T->v[k].lo - dl;
      if (!(v > E->s[0] && v < E->s[N - 1]) || sr_ivs_contains(T, v)) continue;
      size_t a = cell_of(E, v);
      if (outs[a].X[0].n > 0 || outs[a + 1].X[0].n > 0) continue;
      witness_t pw = {.ok = 0};
      double lim[2], bx[4];
      int mem = probe_state(wk, v, T, &pw, bx);
      if (mem < 0) return;
      if (!mem) continue;
      if (end_from_probe(wk, T, v, sd ? a + 1 : a, sd, bx, &pw, &lim[sd])) return;
      /* the inner end too: the piece can reach across T's end to its other side (a strip
       * below a point target that only the shortest steps reach); it is joined with T, so it
       * is at least T's end */
      if (end_from_probe(wk, T, v, sd ? a : a + 1, !sd, bx, &pw, &lim[!sd])) return;
      lim[!sd] = sd ? fmin(lim[!sd], T->v[k].hi) : fmax(lim[!sd], T->v[k].lo);
      if (extra_add(wk, extra, merged, lim[0], lim[1])) return;
    }
}

/* Coarse grids: on a grid coarser than DETECT_N states, a piece of pre(T) that holds no grid
 * state and does not touch T would be missed: the middles of DETECT_N equal parts of the
 * state interval that lie outside T and the pieces found are probed, and from each one in
 * pre(T) the piece there is refined out to the grid states around (docs/regions.md, "Probe
 * states": "Coarse grids"); the pieces go to extra. */
static void coarse_grid_probes(worker_t *wk, const ivset *T, const ivset *out, ivset *extra,
                               ivset *merged) {
  engine_t *E = wk->E;
  size_t N = E->N;
  for (int k = 0; N < DETECT_N && k < DETECT_N && !wk->status; ++k) {
    double v = E->s[0] + (k + 0.5) * (E->s[N - 1] - E->s[0]) / DETECT_N;
    if (sr_ivs_contains(T, v) || sr_ivs_contains(out, v) || sr_ivs_contains(extra, v)) continue;
    size_t a = cell_of(E, v);
    if (v == E->s[a] || v == E->s[a + 1]) continue;
    double lim[2];
    int got = piece_around(wk, T, v, a, lim);
    if (got < 0 || (got && extra_add(wk, extra, merged, lim[0], lim[1]))) break;
  }
}

int sre_pre_intervals(engine_t *E, worker_t *wk, const ivset *T, point_out_t *outs, int keep,
                      const ivset *seeds, ivset *out) {
  (void)E; /* wk->E */
  out->n = 0;
  if (pre_from_grid(wk, T, outs, keep, out)) return wk->status;
  ivset extra = {0}, merged = {0};
  if (!keep) {
    kernel_seeds(wk, T, outs, seeds, out, &extra, &merged);
    return extra_join(wk, out, &extra, &merged);
  }
  probes_next_to_target(wk, T, outs, &extra, &merged);
  coarse_grid_probes(wk, T, out, &extra, &merged);
  return extra_join(wk, out, &extra, &merged);
}

void sre_kernel_state(worker_t *wk, size_t i, void *arg) {
  const sre_kernel_args *a = arg;
  sre_kernel_point(wk, i, a->K, &a->outs[i]);
}
