/* Internal: the region engine's shared types and the functions its files share
 * (docs/regions.md explains the algorithm). Not part of the public API (stepreach.h). */
#ifndef SR_ENGINE_H
#define SR_ENGINE_H

#include <stddef.h>
#include <stdint.h>

#include "sr_model.h"
#include "sr_struct.h"

/* ---------------------------------------------------------------- interval sets (sr_ivset.c) */
typedef struct { double lo, hi; } iv_t;
typedef struct { iv_t *v; int n, cap; } ivset;

void sr_ivs_free(ivset *s);
/* Append [lo, hi], kept sorted by the caller; merges with the last interval if they meet. */
int sr_ivs_push(ivset *s, double lo, double hi);
int sr_ivs_copy(const ivset *a, ivset *out);
/* Joins neighbouring intervals of (sorted) s that lie within gap of each other, in place. */
void sr_ivs_join_close(ivset *s, double gap);
int sr_ivs_union(const ivset *a, const ivset *b, ivset *out);
int sr_ivs_intersect(const ivset *a, const ivset *b, ivset *out);
/* Index of an interval of s that meets [lo, hi], or -1. */
int sr_ivs_meets(const ivset *s, double lo, double hi);
int sr_ivs_contains(const ivset *s, double q);
/* Index in Tn of the interval containing interval j of Tp (Tp within Tn), or -1. */
int sr_ivs_remap(int j, const ivset *Tp, const ivset *Tn);
/* The closure of Tn minus Tp (Tp within Tn, both sorted). */
int sr_ivs_new_part(const ivset *Tn, const ivset *Tp, ivset *D);
/* 1 if one interval of s holds [lo, hi] but for at most tol at either end. */
int sr_ivs_covers(const ivset *s, double lo, double hi, double tol);
/* 1 if s meets the open interval (lo + tol, hi - tol). */
int sr_ivs_meets_open(const ivset *s, double lo, double hi, double tol);
/* 1 if a and b have as many intervals and each end is within tol. */
int sr_ivs_close(const ivset *a, const ivset *b, double tol);
/* The union of nt intervals given as pairs lo, hi in any order. */
int sr_ivs_from_pairs(const double *t, size_t nt, ivset *T);

/* ---------------------------------------------------------------- engine and workers */
/* a confirmed feasible control, landing in target interval j (at q1, when kq is set) */
typedef struct { double u[2]; int j; int ok; int kq; double q1; } witness_t;

typedef struct point_out point_out_t;

/* The step maps integrated at one grid state, kept for a repeat of the same controls: the
 * last E->maps_keep of them (a ring), each as x, p, q1, failure, then the ncon margins. */
#define SRE_KEEP 256
#define SRE_KEEP_ALL (1 << 20) /* at most this many in all (at least 16 per state) */
typedef struct { double *v; int n, cap, next; } maps_t;

/* What asked for a step map, for the profiling build's breakdown (docs/regions.md,
 * "Profiling"): the scan, a search's evaluation, its finite difference along control 0, control
 * 1 or the state, a confirmation, anything else (pre-image witnesses). */
enum { SRE_PK_OTHER, SRE_PK_SCAN, SRE_PK_SEARCH, SRE_PK_DIFF0, SRE_PK_DIFF1, SRE_PK_DIFFS,
       SRE_PK_CONFIRM, SRE_PK_N };
typedef struct {
  long maps[SRE_PK_N];
  double secs[SRE_PK_N];
  long runs[2], run_maps[2]; /* NLopt runs (SLSQP, COBYLA) and the step maps they took */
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
  int M0, M1;
  double *s;
  /* per grid state: box and scan */
  double *box;           /* [i*4 + 0..3]: lo0, hi0, lo1, hi1 (shrunk inside the bounds) */
  unsigned char *viable; /* [i*M0*M1 + c*M1 + r] */
  double *q1;
  double tol, ctol;
  sr_model scan_m;      /* the model with looser tolerances, for the bracketing scan only */
  int fixed_c;          /* -1, or the control held at fixed[i] (line solves) */
  const double *fixed;
  /* the structured path (sr_struct.h), when the model declares it: phase 0 recorded per grid
   * state, backward curves on a grid of section states (scan brackets) and at the ends of
   * the current target (landing constraints) */
  int se_on;
  sr_rec *rec;   /* [N] */
  sr_curves cg, ct;
  long se_evals;
  maps_t *maps; /* [N] (or NULL): the step maps kept per grid state (sr_worker.c) */
  int maps_keep; /* how many per grid state: SRE_KEEP, fewer for N > SRE_KEEP_ALL / SRE_KEEP */
  sre_prof_t prof; /* the grid stages' workers' breakdowns, summed (profiling build) */
} engine_t;

/* The target curves' rates at one configuration (valid while the curves are the same). */
typedef struct { int ok, ncurves; double a, b, x, Ra, Rb; } rates_memo_t;

typedef struct {
  engine_t *E;
  sr_work *w;
  sr_work *wb; /* scan stage only: a work for the model itself, for the control bounds */
  sr_work *ws; /* probes only: a work for the scan model (made when first needed) */
  int scan; /* uses the scan model */
  const sr_rec *cur; /* the structured path's record of the grid state at hand, or NULL */
  double *cache;     /* rates at the last configuration on the grid of curves */
  sr_se_memo memo;   /* the end of phase 0 at the last value of the end control */
  rates_memo_t rates; /* the target curves' rates at the last configuration */
  maps_t *maps;       /* the kept step maps of the grid state at hand (or NULL) */
  double maps_s;      /* and its state: only steps from it are kept there */
  long evals, endpoints, unconfirmed, se_evals;
  long full_calls; /* step maps asked for (integrated or kept): whether an answer was one */
  int pk;          /* what asks for step maps now (SRE_PK_*) */
  sre_prof_t prof; /* step maps by what asked for them (filled in the profiling build only) */
  int status;
  char msg[SR_MSG];
} worker_t;

/* An endpoint of the result is decided (confirmed: by a step map, or inside confirmed
 * pieces): the stats count it here, once per decision, and nowhere else. */
void sre_decided(worker_t *wk, int confirmed);
/* Sets what asks for step maps from here on; returns the previous value, for the restore. */
static inline int sre_pk(worker_t *wk, int pk) {
  int old = wk->pk;
  wk->pk = pk;
  return old;
}

/* The value of sample c (of M) of control 'which' in a box lo0, hi0, lo1, hi1. */
static inline double sre_col_value(const double *box, int c, int M, int which) {
  double lo = box[2 * which], hi = box[2 * which + 1];
  return M > 1 ? lo + (hi - lo) * (double)c / (double)(M - 1) : lo;
}
static inline double sre_clampm(double v) { return v > 1e3 ? 1e3 : (v < -1e3 ? -1e3 : v); }

/* sr_worker.c: the worker's first error (message kept), and its step evaluations */
int sre_fail(worker_t *wk, int st);
/* A step map (the scan model when wk->scan is set), counted in wk->evals. A step from the
 * grid state at hand with controls it has integrated before (one of the last E->maps_keep) is
 * not integrated again: the kept result is the same bits, and it is not counted. */
int sre_eval_full(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail);
/* The kept step maps (the grid state at hand's): the stride of one, the kept map of exactly
 * (x, p) or NULL, and the attachment of a grid state's store to a worker (i = N or no store:
 * none). */
static inline int sre_map_stride(const engine_t *E) { return 4 + E->m->def->ncon; }
/* How far beyond a candidate a kept map may lie and still stand for it: NLopt's xtol. */
static inline double sre_kept_window(const engine_t *E) { return 0.01 * E->tol; }
const double *sre_maps_find(const worker_t *wk, double x, double p);
void sre_maps_attach(worker_t *wk, size_t i);
void sre_maps_free(engine_t *E);
/* A step for the scan and the searches: structured when it can be, else integrated. */
int sre_eval_step(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail);

/* sr_structpath.c */
int sre_se_init(engine_t *E);
int sre_se_target(engine_t *E, const ivset *T);
void sre_se_free(engine_t *E);
/* A structured evaluation at the grid state at hand: 0 with *o, 1 if it cannot answer. */
int sre_eval_se(worker_t *wk, double s, double x, double p, int want_q1, sr_se_out *o);
void sre_target_rates(worker_t *wk, double a, double b, double x, double *Ra, double *Rb);

/* ---------------------------------------------------------------- endpoint problems (sr_endpoint.c) */
typedef struct {
  worker_t *wk;
  int nvar;      /* 2: (x, p) at fixed s; 3: (s, x, p) */
  double s;
  double a, b;   /* target interval */
  int ncon;
  double last[3]; /* the last point evaluated by prob_values (the searches' evaluation) */
  int have, have_grad, last_full; /* last_full: that evaluation was a step map */
  double c[SR_MAX_CON + 2];
  double g[(SR_MAX_CON + 2) * 3];
  double lb[3], ub[3];
  int err;
  int slsqp_only; /* no COBYLA fallback and fewer SLSQP evaluations (the repair's retries) */
  const ivset *cover; /* (or NULL) confirmed values of variable cover_v: a candidate whose */
  int cover_v;        /* value lies inside needs no step map (the union takes cover's end) */
  int j;              /* index of [a, b] in the caller's target */
  /* while trk_on: the most extreme point (in variable trk_j, direction trk_sign) that an NLopt
   * run evaluated with every constraint within ctol (sre_solve_endpoint) */
  int trk_on, trk_have, trk_j;
  double trk_sign, trk_v[3];
} prob_t;

#define NPOOL 128
typedef struct cand { double v[3], a, b; int full, j; } cand_t; /* a, b: its target interval */
/* The candidates of several searches, of which the caller confirms the most extreme. */
typedef struct { cand_t v[NPOOL]; int n; } cand_pool_t;

int sre_cand_pick(prob_t *P, cand_t *cs, int *n, int jobj, double sign, double *best);
/* Whether the step map confirms v feasible to ctol (P->err set on an error). */
int sre_prob_confirm(prob_t *P, const double *v, double ctol);
/* pool (or NULL): the candidates are left there, unconfirmed (returns 2 if there are some) */
int sre_solve_endpoint(prob_t *P, int jobj, int maximize, const double *const *starts,
                       int nstarts, cand_pool_t *pool, double *best);
int sre_best_endpoint(prob_t *P, const ivset *T, int jobj, int side, int nst,
                      const double *starts, const int *js, double *best, int *jbest,
                      double *all, int *jall, int *nall);

/* ---------------------------------------------------------------- the scan (sr_scan.c) */
#define NSTART 4 /* runs of hits along a line that give starts (one or two each) */

int sre_scan_viable(const sr_model_def *d, int32_t f, const double *mg);
int sre_scan_point(worker_t *wk, size_t i);
int sre_line_starts(engine_t *E, size_t i, const ivset *T, int along, int fix, int half,
                    int *js, double *start, int *nfirst);
int sre_fresh_line_starts(worker_t *wk, size_t i, const ivset *T, int c, double v, int *js,
                          double *start);
int sre_scan_meets(engine_t *E, size_t i, const ivset *D);
int sre_line_hit(const engine_t *E, const ivset *T, size_t base, int pos, int *j, double *w);

/* ---------------------------------------------------------------- projections (sr_project.c) */
struct point_out {
  ivset X[2];   /* projections onto control 0 and 1 */
  witness_t wit;
  /* per piece of X[c]: the confirmed controls at its lower and upper end (eu: 4 values) and
   * their target intervals (ej: 2 values), the starts of the neighbour repair */
  double *eu[2];
  int *ej[2];
  int ecap[2];
};

void sre_po_free(point_out_t *o);
int sre_po_push(point_out_t *o, int c, double lo, double hi, const double *ulo,
                const double *uhi, int jlo, int jhi);
int sre_po_copy(const point_out_t *a, point_out_t *b);
/* cover (or NULL): confirmed values of control c at state i (the previous step's extended
 * region, which the result is joined with): an end inside it needs no step map */
/* decides: its ends are the result's (counted in the stats); 0 for membership tests */
int sre_project(worker_t *wk, size_t i, const ivset *T, int c, const ivset *cover,
                point_out_t *po, witness_t *wit, int decides);
int sre_project_line(worker_t *wk, size_t i, const ivset *T, int f, ivset *out);

/* ---------------------------------------------------------------- repair (sr_repair.c) */
int sre_po_union_prev(point_out_t *o, const point_out_t *pv, const ivset *Tp, const ivset *Tn);
/* Retries state i against its neighbours in snap: the result goes to *o, chg[i] says whether
 * it changed; prev (or NULL): the previous step's extended regions ([c * N + i]). */
int sre_repair_point(worker_t *wk, size_t i, const ivset *T, const point_out_t *snap,
                     int need_p, const ivset *prev, point_out_t *o, unsigned char *chg);
int sre_repair_grid(engine_t *E, const ivset *T, point_out_t *outs, int need_p,
                    const ivset *prev, const point_out_t *pouts, long *evals,
                    long *endpoints, long *unconfirmed);

/* ---------------------------------------------------------------- pre-images (sr_preimage.c) */
int sre_kernel_point(worker_t *wk, size_t i, const ivset *K, point_out_t *o);
/* pre(T) as intervals (keep 1: joined with T, for C_n; keep 0: for the kernel, seeded at
 * the middle of each piece of seeds, or NULL) */
int sre_pre_intervals(engine_t *E, worker_t *wk, const ivset *T, point_out_t *outs,
                      int keep, const ivset *seeds, ivset *out);

/* ---------------------------------------------------------------- stages (sr_grid.c) */
enum { SRE_SCAN = 0, SRE_PROJECT = 1, SRE_REPAIR = 2, SRE_KERNEL = 4 };

/* One stage over the grid states and what it reads and writes besides the engine's per-state
 * scan data. */
typedef struct {
  int stage;
  const ivset *T;     /* the target (projection, repair) or K (kernel) */
  point_out_t *outs;  /* [N]: results (projection, kernel); the snapshot read (repair) */
  int need_p;         /* project onto control 1 too */
  /* projection while C grows (or NULL): */
  const ivset *dnew;  /* the new part of the target: a state whose scan meets nothing of it
                       * keeps the previous step's result */
  const ivset *cover; /* the previous step's extended regions ([c * N + i]), which the
                       * projection's result is joined with: an end inside them is not
                       * confirmed */
  /* repair: */
  const unsigned char *todo; /* [N] states to retry */
  point_out_t *rep;          /* [N] their new results */
  unsigned char *chg;        /* [N] which changed */
  const ivset *prev;         /* the previous step's extended regions ([c * N + i]), or NULL */
} sre_stage_t;

int sre_run_grid(engine_t *E, const sre_stage_t *st, long *evals, long *endpoints,
                 long *unconfirmed);

#endif
