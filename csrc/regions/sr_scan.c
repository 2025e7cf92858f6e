/* The scan of a grid state's control box (once per state, cached: it does not depend on the
 * target) and the starts it gives the endpoint searches. */
#include <math.h>
#include <string.h>

#include "sr_scan.h"

/* A sample counts for the scan when it is viable, or fails only margins that restate
 * q1 >= 0 (margin_landing; the landing set is within q1 >= 0 then, see sr_model.h). */
int sre_scan_viable(const sr_model_def *d, int32_t f, const double *mg) {
  if (f == SR_FAIL_NONE) return 1;
  if (!d->margin_landing) return 0;
  for (int k = 0; k < d->ncon; ++k)
    if (!d->margin_landing[k] && !(mg[k] >= 0.0)) return 0;
  return 1;
}

/* The control box of state gs into gs->box, and the bounds it comes from (lo, hi). */
static int scan_box(worker_t *wk, sre_state_t *gs, double *lo, double *hi) {
  engine_t *E = wk->E;
  const sr_model *m = E->m;
  double s = gs->s;
  double *box = gs->box;
  /* the box comes from the model's own tolerances: refinement and confirmation use it as it
   * is, so a bound computed by the scan's looser integration would end up in the result */
  int st = sr_control_bounds(m, wk->wb, &s, lo, hi);
  if (st) return sre_fail(wk, st);
  for (int c = 0; c < 2; ++c) {
    if (c >= E->nu) { /* a one-control model: control 1 is the point 0 */
      box[2 * c] = box[2 * c + 1] = 0.0;
      continue;
    }
    double l = lo[c], h = fmin(hi[c], m->def->scan_cap[c]);
    /* shrunk inside the bounds by 1e-12, less in a box narrower than 1e-3, where an end of
     * the other control moves by about 1 / width per unit of this one (docs/regions.md,
     * "Rules": "The landing at small speeds") */
    double wd = fabs(h - l), eps = 1e-12 * fmax(1.0, wd) * fmin(1.0, (wd / 1e-3) * (wd / 1e-3));
    box[2 * c] = l + eps;
    box[2 * c + 1] = h - eps;
    if (h >= l && h - l <= 2.0 * eps) box[2 * c] = box[2 * c + 1] = 0.5 * (l + h); /* p_max = 0 */
    if (c == E->fixed_c) { /* a line solve: this control is held at the given value */
      double v = gs->fixed;
      box[2 * c] = box[2 * c + 1] = v;
      if (!(v >= l && v <= h)) box[2 * c + 1] = v - 1.0; /* outside the bounds: empty */
    }
  }
  return 0;
}

int sre_scan_box(worker_t *wk, sre_state_t *gs) {
  double lo[SR_MAX_U], hi[SR_MAX_U];
  return scan_box(wk, gs, lo, hi);
}

int sre_scan_point(worker_t *wk, sre_state_t *gs) {
  engine_t *E = wk->E;
  const sr_model *m = E->m;
  double lo[SR_MAX_U], hi[SR_MAX_U];
  double s = gs->s;
  double *box = gs->box;
  int st = scan_box(wk, gs, lo, hi);
  if (st) return st;
  int empty = !(box[0] <= box[1]) || !(box[2] <= box[3]);
  if (E->se_on && gs->rec && !empty) {
    /* phase 0 recorded once, up to where the far end of the end control's box ends it */
    int e = m->def->end_control;
    double uf[2] = {box[0], box[2]};
    uf[e] = E->fixed_c == e ? box[2 * e + 1] : fmin(hi[e], m->def->scan_cap[e]);
    sr_rec_free(gs->rec); /* a state scanned again is recorded again */
    st = sr_se_record(m, wk->wb, s, uf, gs->rec);
    if (st) return sre_fail(wk, st);
    wk->cur = gs->rec;
  }
  /* the end control in the outer loop: a line of samples shares the end of phase 0 (the
   * structured path's memo, or sr_step's for a model with phase0_by_end_control) */
  int outer1 = (E->se_on || m->def->phase0_by_end_control) && m->def->end_control == 1;
  int na = outer1 ? E->M1 : E->M0, nb = outer1 ? E->M0 : E->M1;
  for (int a = 0; a < na; ++a)
    for (int b = 0; b < nb; ++b) {
      int c = outer1 ? b : a, r = outer1 ? a : b;
      size_t k = (size_t)c * E->M1 + r;
      gs->viable[k] = 0;
      gs->q1[k] = 0.0;
      if (empty) continue;
      double q1, mg[SR_MAX_CON];
      int32_t f;
      /* edge samples are nudged inward by 1e-5 of the box: the scan's looser tolerances must
       * not turn a bound that holds exactly (t_st = t_min at the step-length bound) into a
       * failure; refinement and confirmation then use the exact box */
      double x = sre_col_value(box, c, E->M0, 0), p = sre_col_value(box, r, E->M1, 1);
      double dx = 1e-5 * (box[1] - box[0]), dp = 1e-5 * (box[3] - box[2]);
      if (E->M0 > 1) x += c == 0 ? dx : (c == E->M0 - 1 ? -dx : 0.0);
      if (E->M1 > 1) p += r == 0 ? dp : (r == E->M1 - 1 ? -dp : 0.0);
      if (sre_eval_step(wk, SRE_PK_SCAN, s, x, p, &q1, mg, &f)) return wk->status;
      gs->viable[k] = sre_scan_viable(m->def, f, mg);
      gs->q1[k] = q1;
    }
  wk->cur = NULL;
  return 0;
}

int sre_scan_point_kept(worker_t *wk, sre_state_t *gs) {
  engine_t *E = wk->E;
  sre_scans_t *C = E->probe_scans;
  if (!C) return sre_scan_point(wk, gs);
  int k = sre_scans_find(C, gs->s);
  if (k >= 0) { /* the same state's scan: the same bits, not integrated again */
    sre_scans_get(C, k, gs->box, gs->viable, gs->q1);
    return 0;
  }
  int st = sre_scan_point(wk, gs);
  if (st) return st;
  if (sre_scans_put(C, gs->s, gs->box, gs->viable, gs->q1))
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory keeping probe scans"));
  return 0;
}

/* The scan's hits on target T: a viable sample whose q1 meets T, and a sample-to-sample
 * segment (with a viable end if half, else two) whose q1 range meets it; the piece of T met,
 * or -1. */
static int sample_hit(const ivset *T, int viable, double q) {
  return viable ? sr_ivs_meets(T, q, q) : -1;
}
static int segment_hit(const ivset *T, int half, int v1, int v2, double q, double q2) {
  return (half ? (v1 || v2) : (v1 && v2)) ? sr_ivs_meets(T, fmin(q, q2), fmax(q, q2)) : -1;
}
/* The fraction along a segment from q to q2 that meets piece j of T where it enters it. */
static double segment_entry(const ivset *T, int j, double q, double q2) {
  if (q2 == q) return 0.5;
  double tg = q < T->v[j].lo ? T->v[j].lo : (q > T->v[j].hi ? T->v[j].hi : q);
  return fmin(fmax((tg - q) / (q2 - q), 0.0), 1.0);
}

/* Starts from samples along a line (n samples with viability, q1 and controls u[2k..2k+1]):
 * the hits are feasible samples and sample-to-sample segments with a viable end whose q1
 * range meets the target (q1 is continuous across a viability boundary, so a landing next to
 * it is caught too). Runs of hits give starts, up to NSTART runs: first one per run (its last
 * feasible sample, else a segment point), returned in start[0 .. *nfirst - 1]; then, with
 * 'second', the first feasible sample of each run with two or more of them, after those
 * (docs/regions.md, "Rules": "Several extremes in one run"). Returns the number of starts, at most
 * 2 NSTART. */
static int runs_starts(int n, const unsigned char *viable, const double *q1, const double *u,
                       const ivset *T, int half, int second, int *js, double *start, int *nfirst) {
  int ns = 0, in_run = 0, nsec = 0, js2[NSTART], nfeas = 0;
  double st2[2 * NSTART], first[2] = {0.0, 0.0};
  int jfirst = -1;
  for (int pos = 0; pos < 2 * n - 1; ++pos) {
    int t = pos / 2, j = -1;
    double x, p, q = q1[t];
    if (pos % 2 == 0) {
      j = sample_hit(T, viable[t], q);
      x = u[2 * t];
      p = u[2 * t + 1];
    } else {
      double q2 = q1[t + 1];
      j = segment_hit(T, half, viable[t], viable[t + 1], q, q2);
      double w = j >= 0 ? segment_entry(T, j, q, q2) : 0.5;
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
      if (nfeas++ == 0) {
        first[0] = x;
        first[1] = p;
        jfirst = j;
      }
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
int sre_line_starts(const engine_t *E, const sre_state_t *gs, const ivset *T, int along, int fix,
                    int half, int *js, double *start, int *nfirst) {
  const double *box = gs->box;
  int M = along == 1 ? E->M1 : E->M0;
  unsigned char via[LINE_MAX];
  double q1[LINE_MAX], u[2 * LINE_MAX];
  for (int t = 0; t < M; ++t) {
    int c = along == 1 ? fix : t, r = along == 1 ? t : fix;
    size_t k = (size_t)c * E->M1 + r;
    via[t] = gs->viable[k];
    q1[t] = gs->q1[k];
    u[2 * t] = sre_col_value(box, c, E->M0, 0);
    u[2 * t + 1] = sre_col_value(box, r, E->M1, 1);
  }
  return runs_starts(M, via, q1, u, T, half, 1, js, start, nfirst);
}

/* Starts on a new line where control c = v (the other control over its box), evaluated now. */
int sre_fresh_line_starts(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, double v,
                          int *js, double *start) {
  engine_t *E = wk->E;
  const double *box = gs->box;
  int M = c == 0 ? E->M1 : E->M0;
  unsigned char via[LINE_MAX];
  double q1[LINE_MAX], u[2 * LINE_MAX], mg[SR_MAX_CON];
  int32_t f;
  for (int t = 0; t < M; ++t) {
    u[2 * t + c] = v;
    u[2 * t + (c ^ 1)] = sre_col_value(box, t, M, c ^ 1);
    if (sre_eval_step(wk, SRE_PK_OTHER, gs->s, u[2 * t], u[2 * t + 1], &q1[t], mg, &f)) return -1;
    via[t] = sre_scan_viable(E->m->def, f, mg);
  }
  int nf;
  return runs_starts(M, via, q1, u, T, 1, 0, js, start, &nf);
}

/* Whether a scan sample or a sample-to-sample segment with a viable end of state gs lands in D,
 * along either control's lines. */
int sre_scan_meets(const engine_t *E, const sre_state_t *gs, const ivset *D) {
  /* the hits of runs_starts with half = 1 (any hit gives a start), read in place */
  const unsigned char *via = gs->viable;
  const double *q1 = gs->q1;
  size_t n = (size_t)E->M0 * E->M1;
  for (size_t k = 0; k < n; ++k)
    if (sample_hit(D, via[k], q1[k]) >= 0) return 1;
  for (int c = 0; c < E->M0; ++c) /* segments along control 1 (k, k + 1) and 0 (k, k + M1) */
    for (int r = 0; r < E->M1; ++r) {
      size_t k = (size_t)c * E->M1 + r;
      for (int along = 0; along < 2; ++along) {
        if (along == 1 ? r + 1 == E->M1 : c + 1 == E->M0) continue;
        size_t k2 = k + (along == 1 ? 1 : (size_t)E->M1);
        if (segment_hit(D, 1, via[k], via[k2], q1[k], q1[k2]) >= 0) return 1;
      }
    }
  return 0;
}

/* Whether position pos of the scan of gs, read as one line (a line solve: one control held)
 * lands in T: even pos = sample pos / 2, odd = the segment between samples (pos - 1) / 2 and
 * (pos + 1) / 2. On a hit, *j is T's interval and *w the fraction along the segment where it
 * enters T (0 for a sample). */
int sre_line_hit(const sre_state_t *gs, const ivset *T, int pos, int *j, double *w) {
  int t = pos / 2;
  const double q = gs->q1[t];
  if (pos % 2 == 0) {
    *w = 0.0;
    return (*j = sample_hit(T, gs->viable[t], q)) >= 0;
  }
  double q2 = gs->q1[t + 1];
  *j = segment_hit(T, 0, gs->viable[t], gs->viable[t + 1], q, q2);
  if (*j < 0) return 0;
  *w = segment_entry(T, *j, q, q2);
  return 1;
}

void sre_scan_state(worker_t *wk, size_t i, void *arg) {
  (void)arg;
  engine_t *E = wk->E;
  sre_state_t g = sre_grid_state(E, i);
  if (E->scanned && !E->scanned[i]) { /* continuation in blocks: the samples when needed */
    sre_scan_box(wk, &g);
    return;
  }
  sre_scan_point(wk, &g);
}

int sre_grid_scan(worker_t *wk, size_t i) {
  engine_t *E = wk->E;
  if (!E->scanned || E->scanned[i]) return 0;
  if (!wk->ws && sr_work_create(&E->scan_m, &wk->ws)) return sre_fail(wk, SR_ENOMEM);
  double cache[1] = {NAN}; /* the generic path's: no curves */
  worker_t sw = {.E = E, .w = wk->ws, .wb = wk->w, .scan = 1, .maps_s = NAN, .cache = cache};
  sre_state_t g = sre_grid_state(E, i);
  int st = E->se_on ? sre_fail(&sw, sr_set_error(SR_EINVAL, "continuation on the structured path"))
                    : sre_scan_point(&sw, &g);
  wk->evals += sw.evals;
  wk->full_calls += sw.full_calls;
  sre_prof_add(&wk->prof, &sw.prof);
  if (st) {
    if (!wk->status) {
      wk->status = sw.status;
      memcpy(wk->msg, sw.msg, sizeof wk->msg);
    }
    return wk->status;
  }
  E->scanned[i] = 1;
  return 0;
}
