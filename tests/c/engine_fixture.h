/* A region engine for the unit tests of its passes: N grid states over [lo, hi], each one's
 * control box and scan done on the model itself (scan_m = the model), the structured path when
 * the model has it (and the options allow), and a worker on the model for the passes a test
 * calls itself (fixture_at attaches a grid state's record and kept step maps to it). */
#ifndef SR_TEST_ENGINE_FIXTURE_H
#define SR_TEST_ENGINE_FIXTURE_H
#include "sr_grid.h"
#include "sr_project.h"
#include "sr_scan.h"
#include "sr_structpath.h"

typedef struct {
  sr_region_opts o;
  engine_t E;
  worker_t wk;
  double *s;
} fixture_t;

/* 0, or an error code (the message in sr_errmsg()). o: NULL for the defaults; path as o's. */
static int fixture_open(fixture_t *F, const sr_model *m, const sr_region_opts *o, size_t N,
                        double lo, double hi, int M0, int M1, double tol) {
  memset(F, 0, sizeof *F);
  if (o)
    F->o = *o;
  else
    sr_region_opts_default(&F->o);
  F->o.grid = N;
  F->o.state_lo = lo;
  F->o.state_hi = hi;
  F->o.scan[0] = M0;
  F->o.scan[1] = M1;
  F->o.tol = tol;
  F->o.threads = 1;
  F->s = malloc(sizeof(double) * N);
  for (size_t i = 0; F->s && i < N; ++i)
    F->s[i] = N > 1 ? lo + (hi - lo) * (double)i / (double)(N - 1) : lo;
  engine_t *E = &F->E;
  *E = (engine_t){.m = m,
                  .nu = m->def->nu,
                  .o = &F->o,
                  .N = N,
                  .M0 = M0,
                  .M1 = M1,
                  .s = F->s,
                  .tol = tol,
                  .ctol = sr_region_ctol(tol),
                  .scan_m = *m,
                  .fixed_c = -1};
  E->box = malloc(sizeof(double) * 4 * N);
  E->viable = malloc(N * (size_t)M0 * M1);
  E->q1 = malloc(sizeof(double) * N * (size_t)M0 * M1);
  E->maps = calloc(N, sizeof *E->maps);
  E->maps_keep = SRE_KEEP;
  if (!F->s || !E->box || !E->viable || !E->q1 || !E->maps)
    return sr_set_error(SR_ENOMEM, "fixture: out of memory");
  int st = sre_se_init(E);
  long ev = 0, ep = 0, un = 0;
  sre_pass_t scan = {.state = sre_scan_state, .scan_model = 1};
  if (!st) st = sre_run_grid(E, &scan, &ev, &ep, &un);
  F->wk.E = E;
  if (!st) st = sr_work_create(m, &F->wk.w);
  if (!st && !(F->wk.cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1))))
    st = sr_set_error(SR_ENOMEM, "fixture: out of memory");
  if (!st) F->wk.cache[0] = NAN;
  return st;
}

/* fixture_open with the default options but for path (SR_PATH_*). */
static int fixture_open_path(fixture_t *F, const sr_model *m, int path, size_t N, double lo,
                             double hi, int M0, int M1, double tol) {
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.path = path;
  return fixture_open(F, m, &o, N, lo, hi, M0, M1, tol);
}

/* The worker's grid state at hand becomes i (its record and kept step maps; i = N: a probe
 * state, with neither). */
static void fixture_at(fixture_t *F, size_t i) {
  engine_t *E = &F->E;
  F->wk.cur = E->se_on && i < E->N && E->rec[i].n > 0 ? &E->rec[i] : NULL;
  sre_maps_attach(&F->wk, i);
}

/* sr_step on work w at u from s lands in T (to 1e-9) and holds every other constraint */
static inline int fixture_lands(const sr_model *m, sr_work *w, double s, const double *u,
                                const ivset *T) {
  double q1, mg[SR_MAX_CON];
  int32_t f;
  if (sr_step(m, w, &s, u, &q1, NULL, mg, &f)) return 0;
  for (int k = 0; k < m->def->ncon; ++k)
    if (!m->def->margin_landing[k] && mg[k] < -1e-9) return 0;
  for (int k = 0; k < T->n; ++k)
    if (q1 >= T->v[k].lo - 1e-9 && q1 <= T->v[k].hi + 1e-9) return 1;
  return 0;
}

/* The witness of po and the controls of every end of its pieces land in T from s (the
 * control of each end at the end's value). */
static inline int fixture_ends_land(const sr_model *m, sr_work *w, double s, const point_out_t *po,
                                    const ivset *T) {
  int conf = po->wit.ok && fixture_lands(m, w, s, po->wit.u, T);
  for (int c = 0; c < 2; ++c)
    for (int k = 0; k < po->X[c].n; ++k)
      for (int e = 0; e < 2; ++e) {
        const double *u = &po->eu[c][4 * k + 2 * e];
        conf = conf && fixture_lands(m, w, s, u, T) &&
               u[c] == (e ? po->X[c].v[k].hi : po->X[c].v[k].lo);
      }
  return conf;
}

static void fixture_close(fixture_t *F) {
  engine_t *E = &F->E;
  sr_work_free(F->wk.w);
  sr_work_free(F->wk.ws);
  free(F->wk.cache);
  free(E->box);
  free(E->viable);
  free(E->q1);
  sre_se_free(E);
  sre_maps_free(E);
  free(F->s);
}
#endif
