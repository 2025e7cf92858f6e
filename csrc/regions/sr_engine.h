/* Internal: what every pass of the region engine shares: the engine (per grid state data), a
 * worker (one thread's step evaluations) and the witness of a state (docs/regions.md explains
 * the algorithm; each pass has a header of its own). Not part of the public API (stepreach.h). */
#ifndef SR_ENGINE_H
#define SR_ENGINE_H

#include <stddef.h>
#include <stdint.h>

#include "sr_model.h"
#include "sr_ivset.h"
#include "sr_reuse.h"
#include "sr_cache.h"
#include "sr_struct.h"

/* a confirmed feasible control, landing in target interval j (at q1, when kq is set) */
typedef struct {
  double u[2];
  int j;
  int ok;
  int kq;
  double q1;
} witness_t;

typedef struct point_out point_out_t;

/* An end e of pre(T) (side 1: an upper end) as the pre-image set it, with its witness: the
 * step from state s with controls u that the engine confirmed viable there, landing in T
 * (ok 0: none was kept). The driver gives the ends of C_n and of the kernel their witnesses
 * from these (sr_regions.c). */
typedef struct {
  double e, s, u[2];
  int side, ok;
} sre_end_t;
typedef struct {
  sre_end_t *v;
  int n, cap;
} sre_ends_t;

/* The step maps integrated at one grid state, kept for a repeat of the same controls: the
 * last E->maps_keep of them (a ring), each as x, p, q1, failure, then the ncon margins. */
#define SRE_KEEP     256
#define SRE_KEEP_ALL (1 << 20) /* at most this many in all (at least 16 per state) */
typedef struct {
  double *v;
  int n, cap, next;
} maps_t;

/* What asked for a step map, for the profiling build's breakdown (docs/regions.md,
 * "Profiling"): the scan, a search's evaluation, its finite difference along control 0, control
 * 1 or the state, a confirmation, anything else (pre-image witnesses). */
enum {
  SRE_PK_OTHER,
  SRE_PK_SCAN,
  SRE_PK_SEARCH,
  SRE_PK_DIFF0,
  SRE_PK_DIFF1,
  SRE_PK_DIFFS,
  SRE_PK_CONFIRM,
  SRE_PK_N
};
/* Continuation in blocks (sr_contin.c), for the same breakdown: the step maps (scans
 * included) of the anchors, of the states projected in full where a chain did not stand (the
 * halves' middles, both sides of an active-set change, blocks scanned before) and of the
 * chains; then the chains' ends by kind (from the neighbour's box edge, with the other
 * control on a bound, neither) and the searches along a bound that were not taken. */
enum {
  SRE_CP_ANCHOR,
  SRE_CP_HALF,
  SRE_CP_KIND,
  SRE_CP_SCANNED,
  SRE_CP_CHAIN,
  SRE_CP_EDGE,
  SRE_CP_BOUND,
  SRE_CP_FREE,
  SRE_CP_REFUSED,
  SRE_CP_N
};
typedef struct {
  long maps[SRE_PK_N];
  double secs[SRE_PK_N];
  long runs[2], run_maps[2]; /* NLopt runs (SLSQP, COBYLA) and the step maps they took */
  long cp_maps[SRE_CP_N], cp_n[SRE_CP_N]; /* continuation: step maps, states or ends */
} sre_prof_t;
void sre_prof_add(sre_prof_t *to, const sre_prof_t *from);
#ifdef SR_PROFILE_STAGES
double sre_prof_now(void); /* seconds, monotonic */
#endif

typedef struct {
  const sr_model *m;
  const sr_region_opts *o;
  sr_progress *prog;
  size_t N;
  int nu; /* the model's controls, 1 or 2; with 1, control 1 is a point (0) with one sample */
  int M0, M1;
  double *s;
  /* per grid state: box and scan */
  double *box;           /* [i*4 + 0..3]: lo0, hi0, lo1, hi1 (shrunk inside the bounds) */
  unsigned char *viable; /* [i*M0*M1 + c*M1 + r] */
  double *q1;
  double tol, ctol;
  sr_model scan_m; /* the model with looser tolerances, for the bracketing scan only */
  int fixed_c;     /* -1, or the control held at fixed[i] (line solves) */
  const double *fixed;
  /* the structured path (sr_struct.h), when the model declares it: phase 0 recorded per grid
   * state, backward curves on a grid of section states (scan brackets) and at the ends of
   * the current target (landing constraints) */
  int se_on;
  sr_rec *rec; /* [N] */
  sr_curves cg, ct;
  long se_evals;
  maps_t *maps;       /* [N] (or NULL): the step maps kept per grid state (sr_worker.c) */
  int maps_keep;      /* how many per grid state: SRE_KEEP, fewer for N > SRE_KEEP_ALL / SRE_KEEP */
  sre_prof_t prof;    /* the grid stages' workers' breakdowns, summed (profiling build) */
  sre_reuse_t *reuse; /* while C grows on the generic path: reuse across steps (sr_reuse.h) */
  long reused;        /* ends taken again from an earlier step (the grid workers', summed) */
  sre_scans_t *probe_scans; /* (or NULL) the probe states' scans kept (the generic path) */
  sre_ends_t *ends; /* (or NULL) while pre(T) is computed: every end it sets (sr_preimage.c) */
  /* continuation in blocks (sr_contin.h): grid states per block (0: off), and which grid
   * states have their scan samples ([N], or NULL: all of them; the boxes are all made) */
  int contin_k;
  unsigned char *scanned;
  long contin_blocks, contin_full; /* blocks continued, and scanned in full instead */
} engine_t;

/* One state's scan, the data the scan writes and the projections read: its state, control box
 * (lo0, hi0, lo1, hi1, shrunk inside the bounds), the viability and q1 of its M0 x M1 samples
 * ([c * M1 + r]) and, on the structured path, the record of its phase 0. A grid state's lie in
 * the engine's arrays (sre_grid_state); a probe state's are the probe's own (sr_preimage.c). */
typedef struct {
  size_t i; /* the grid state's index (SRE_NOT_GRID for a probe) */
  double s;
  double fixed; /* the held control's value (line solves: E->fixed_c >= 0) */
  double *box;
  unsigned char *viable;
  double *q1;
  sr_rec *rec; /* (or NULL: no structured path) */
} sre_state_t;
#define SRE_NOT_GRID ((size_t)-1)

static inline sre_state_t sre_grid_state(const engine_t *E, size_t i) {
  size_t base = i * (size_t)E->M0 * E->M1;
  sre_state_t g = {.i = i,
                   .s = E->s[i],
                   .fixed = E->fixed_c >= 0 ? E->fixed[i] : 0.0,
                   .box = &E->box[4 * i],
                   .viable = &E->viable[base],
                   .q1 = &E->q1[base],
                   .rec = E->se_on ? &E->rec[i] : NULL};
  return g;
}

/* The target curves' rates at one configuration (valid while the curves are the same). */
typedef struct {
  int ok, ncurves;
  double a, b, x, Ra, Rb;
} rates_memo_t;

typedef struct {
  engine_t *E;
  sr_work *w;
  sr_work *wb;        /* scan stage only: a work for the model itself, for the control bounds */
  sr_work *ws;        /* probes only: a work for the scan model (made when first needed; the
                       * probe's scan steps on it, sr_preimage.c) */
  int scan;           /* uses the scan model */
  const sr_rec *cur;  /* the structured path's record of the grid state at hand, or NULL */
  double *cache;      /* rates at the last configuration on the grid of curves */
  sr_se_memo memo;    /* the end of phase 0 at the last value of the end control */
  rates_memo_t rates; /* the target curves' rates at the last configuration */
  maps_t *maps;       /* the kept step maps of the grid state at hand (or NULL) */
  double maps_s;      /* and its state: only steps from it are kept there */
  long evals, endpoints, unconfirmed, se_evals;
  long full_calls;    /* step maps asked for (integrated or kept): whether an answer was one */
  sre_reuse_t *reuse; /* the projection pass's reuse across steps (sr_reuse.h), or NULL */
  long reused;        /* ends it took again */
  long contin_blocks, contin_full; /* blocks continued, and scanned in full instead */
  sre_prof_t prof; /* step maps by what asked for them (filled in the profiling build only) */
  int status;
  char msg[SR_MSG];
} worker_t;

/* An endpoint of the result is decided (confirmed: by a step map, or inside confirmed
 * pieces): the stats count it here, once per decision, and nowhere else. */
void sre_decided(worker_t *wk, int confirmed);

/* The value of sample c (of M) of control 'which' in a box lo0, hi0, lo1, hi1. */
static inline double sre_col_value(const double *box, int c, int M, int which) {
  double lo = box[2 * which], hi = box[2 * which + 1];
  return M > 1 ? lo + (hi - lo) * (double)c / (double)(M - 1) : lo;
}
static inline double sre_clampm(double v) {
  return v > 1e3 ? 1e3 : (v < -1e3 ? -1e3 : v);
}

/* sr_worker.c: the worker's first error (message kept), and its step evaluations */
int sre_fail(worker_t *wk, int st);
/* A step map (the scan model when wk->scan is set), counted in wk->evals; pk: what asks for
 * it (SRE_PK_*, the profiling build's breakdown; the scan's are SRE_PK_SCAN). A step from the
 * grid state at hand with controls it has integrated before (one of the last E->maps_keep) is
 * not integrated again: the kept result is the same bits, and it is not counted. */
int sre_eval_full(worker_t *wk, int pk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail);
/* The kept step maps (the grid state at hand's): the stride of one, the kept map of exactly
 * (x, p) or NULL, and the attachment of a grid state's store to a worker (i = N or no store:
 * none). */
static inline int sre_map_stride(const engine_t *E) {
  return 4 + E->m->def->ncon;
}
/* How far beyond a candidate a kept map may lie and still stand for it: NLopt's xtol. */
static inline double sre_kept_window(const engine_t *E) {
  return 0.01 * E->tol;
}
const double *sre_maps_find(const worker_t *wk, double x, double p);
void sre_maps_attach(worker_t *wk, size_t i);
void sre_maps_free(engine_t *E);
/* A step for the scan and the searches: structured when it can be, else integrated. */
int sre_eval_step(worker_t *wk, int pk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail);

#endif
