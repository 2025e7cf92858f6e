/* stepreach: step-to-step reachability of walking models.
 *
 * Public C API. All quantities are non-dimensional (m = l = g = 1).
 *
 * Two kinds of objects, as in MuJoCo's mjModel/mjData split:
 *   sr_model  an immutable description of a model with its limits and tolerances; safe to
 *             share between threads once created;
 *   sr_work   per-thread scratch (the integrator memory); never share one between threads.
 *
 * Every function that can fail returns an int status (SR_OK == 0, negative on error) and
 * leaves a message for sr_errmsg() in thread-local storage. A step that violates a model
 * constraint is not an error: it is a result with a failure code.
 *
 * No SUNDIALS or NLopt type appears here. */
#ifndef STEPREACH_H
#define STEPREACH_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- status codes ---- */
#define SR_OK        0
#define SR_EINVAL    (-1) /* an argument is outside its allowed range */
#define SR_ENOMEM    (-2) /* allocation failed */
#define SR_ESOLVER   (-3) /* the integrator (CVODE) or optimizer failed */
#define SR_EINTERNAL (-4) /* a bug: please report with the message */

/* ---- step failure codes (the first constraint a step violated) ---- */
#define SR_FAIL_NONE        0 /* viable step */
#define SR_FAIL_PUSH_OFF    1 /* push-off p outside [0, p_max] */
#define SR_FAIL_STEP_LENGTH 2 /* step length outside [x_min, x_max] */
#define SR_FAIL_FLIGHT      3 /* leg compression negative somewhere in a stance phase */
#define SR_FAIL_STEP_TIME   4 /* step time below t_min */
#define SR_FAIL_IMPULSE     5 /* negative heel-strike impulse */
#define SR_FAIL_FALL_BACK   6 /* falls back before the next mid-stance */
#define SR_FAIL_STALL       7 /* no event within the time horizon */
#define SR_FAIL_PLACEMENT   8 /* the new foot does not land ahead of the hip (LIP) */
#define SR_FAIL_TORQUE      9 /* hip torque beyond tau_max somewhere in stance (leg mass) */
#define SR_NFAIL            10

/* Margin values with a meaning beyond a distance, finite so that every output is finite:
 * a constraint the step never reached (it ended before, e.g. stalled) is SR_UNREACHED; a
 * constraint without a limit (p_max = INFINITY) is SR_UNLIMITED. */
#define SR_UNREACHED (-1e300)
#define SR_UNLIMITED (1e300)

/* Message of the last failed call on this thread ("" if none). */
const char *sr_errmsg(void);
/* Name of a failure code ("none", "push_off", ...); "unknown" out of range. */
const char *sr_failure_name(int code);
/* Library version string. */
const char *sr_version(void);

/* ---- limits and tolerances ---- */
/* Ranges and defaults of the limits, the tolerances and the models' parameters are rows of
 * parameter tables (sr_param_count / sr_param_info below): one place for each. */
typedef struct sr_limits {
  double p_max; /* largest push-off impulse (INFINITY: unlimited) */
  double t_min; /* smallest step time (mid-stance to heel-strike) */
  double x_min; /* step-length bounds, x_min < x_max */
  double x_max;
} sr_limits;

typedef struct sr_tolerances {
  double rtol;    /* CVODE relative tolerance */
  double atol;    /* CVODE absolute tolerance */
  long max_steps; /* CVODE steps per stance phase */
  double horizon; /* longest stance phase before a step counts as stalled */
} sr_tolerances;

void sr_limits_default(sr_limits *lim);         /* the "limits" table's defaults */
void sr_tolerances_default(sr_tolerances *tol); /* the "tolerances" table's defaults */

/* One row of a parameter table. kind: SR_PARAM_REAL a finite number in [lo, hi] (an end open
 * if lo_open / hi_open); SR_PARAM_REAL_OR_INF the same or +INFINITY (no limit; hi is
 * INFINITY); SR_PARAM_INT an integer in [lo, hi]; SR_PARAM_CHOICE one of the integers lo..hi,
 * named in doc ("0 (mirror) or 1 (lead)"). */
#define SR_PARAM_REAL        0
#define SR_PARAM_REAL_OR_INF 1
#define SR_PARAM_INT         2
#define SR_PARAM_CHOICE      3
typedef struct sr_param_info {
  const char *name;
  int kind;
  double default_value, lo, hi;
  int lo_open, hi_open;
  const char *doc;
} sr_param_info;
/* The rows of table: "limits", "tolerances", a model's name (its own parameters, in the
 * order sr_model_create takes them) or "<model>.limits" (the limits as that model checks
 * them: a model may narrow a range). SR_EINVAL for an unknown table. */
int sr_param_count(const char *table, int *count);
/* Row i of table into *out; SR_EINVAL for an unknown table or i out of range. */
int sr_param_info_at(const char *table, int i, sr_param_info *out);

/* ---- models ---- */
typedef struct sr_model sr_model;

/* Create a model by name. params/nparams: model parameters; lim/tol may be NULL for defaults.
 * Known names:
 *   "ip"       the paper's inverted pendulum; no parameters. State theta0, controls (x_st, p).
 *   "lip"      linear inverted pendulum (constant hip height 1); no parameters. State v0 (hip
 *              speed at mid-stance), controls (X, T): step length in [x_min, x_max] and step
 *              time from mid-stance, T >= t_min (p_max is not used).
 *   "legmass"  the IP with leg mass; state and controls as the IP. Parameters, in order (a
 *              prefix may be given, the rest take defaults): mass_ratio m/M (total mass
 *              M + 2m = 1), b (leg centre of mass from the hip), gyration k (I = m k^2), law
 *              (mirror or lead), lead a, tau_max; their ranges and defaults are the rows of
 *              the "legmass" parameter table. See docs/models.md. */
int sr_model_create(sr_model **out, const char *name, const double *params, size_t nparams,
                    const sr_limits *lim, const sr_tolerances *tol);
void sr_model_free(sr_model *m);
/* The names sr_model_create knows: the i-th registered model's (from i = 0), NULL past the
 * last. */
const char *sr_model_name_at(size_t i);

/* ---- models from generated kernels (python/stepreach/usermodel, docs/your-model.md) ----
 * A kernel is a plain C function generated from a model definition:
 *   k(t, y, p, w, v, out, margins)
 * t the phase's local time, y[ny] the ODE state, p the model's parameters, w the step's inputs
 * (p_max, t_min, x_min, x_max, q0, u[0], ..., u[nu-1]); it writes its values v and the entries
 * of out[nout] and margins[ncon] it defines (and no others). Kernels, by index in kernels[]:
 *   0 begin: v = y0[ny] of phase 0 (static margins into margins);
 *   1 bounds: v = (lo[nu], hi[nu]), the state's control bounds (w holds q0, u = 0);
 *   then for each phase k, at base 2 + k * (3 + SR_NFAIL):
 *   base + 0 rhs: v = dy/dt[ny];     base + 1 roots: v = g[nevents[k]];
 *   base + 2 map (phases before the last): v = (y0 of phase k + 1 [ny], ok); ok <= 0 ends the
 *            step with code -ok if that is a failure code, else map_fail_code[k] (then phase
 *            k + 1's path constraints are taken at its start, and its finish kernel for that
 *            code at t = 0);
 *   base + 3 + code: the finish of a step that ends in phase k with failure code (SR_FAIL_NONE:
 *            the last phase's end): v = q1. All entries must be set (zero is refused).
 * Event slots per phase, row k of the SR_USER_MAX_EVENTS-wide arrays: kind 1 END, 2 FAIL (code),
 * 3 PATH (c >= 0 into margin; the next slot is its rate dc/dt, kind 0). */
#define SR_USER_MAX_EVENTS 16
#define SR_USER_MAX_PHASES 4
typedef void (*sr_kernel)(double t, const double *y, const double *p, const double *w, double *v,
                          double *out, double *margins);

typedef struct sr_user_model {
  const char *name;
  int nu;      /* controls, 1 or 2 (the section state is one value) */
  int ny;      /* ODE state size, in [1, 16] */
  int nphases; /* in [1, SR_USER_MAX_PHASES] */
  int nout;    /* outputs, in [0, 16] */
  int ncon;    /* margins, in [0, 24] */
  int nparams; /* parameters, in [0, 32] */
  const char *state_name;
  const char *const *control_names, *const *output_names, *const *margin_names, *const *param_names;
  const int *margin_codes;                           /* ncon SR_FAIL_* codes */
  const unsigned char *margin_box, *margin_landing;  /* ncon flags (sr_model.h) */
  const double *state_range;                         /* [lo, hi]: the valid section states */
  const double *control_range;                       /* nu (lo, hi) pairs: the valid controls */
  const double *scan_cap;                            /* nu finite caps for the region scan */
  const double *param_default, *param_lo, *param_hi; /* nparams each */
  const int *nevents; /* nphases root slots, each <= SR_USER_MAX_EVENTS */
  const int *event_kind, *event_direction, *event_code, *event_margin;
  const int *map_fail_code; /* nphases (the last unused) */
  const uintptr_t *kernels; /* 2 + nphases * (3 + SR_NFAIL) kernel addresses */
  size_t nkernels;
  /* The claim of the region engine's structured path (docs/your-model.md, "The structured
   * path"): structured = 1 needs nphases = 2, ny = 2, nu = 2; phase 0 ends on control
   * end_control; phase 1 starts at configurations >= config_min (< 0). Each model made from
   * the definition checks the claim on samples (sr_user_model_create) and refuses it with
   * SR_EINVAL naming the promise that fails. Phase 1's kernels are then also called with w
   * all zeros (the backward curves): they must use no step input (t, the limits, the state,
   * the controls), which stepreach.usermodel checks before it builds. */
  int structured, end_control;
  double config_min;
} sr_user_model;

/* A definition made from *desc (every array and string copied); it must outlive the models
 * made from it. */
typedef struct sr_user_def sr_user_def;
int sr_user_def_create(const sr_user_model *desc, sr_user_def **out);
void sr_user_def_free(sr_user_def *d);
/* A model of definition d: params[nparams] (a prefix; the rest take their defaults), each in
 * its [lo, hi]; lim/tol as sr_model_create. */
int sr_user_model_create(sr_model **out, const sr_user_def *d, const double *params, size_t nparams,
                         const sr_limits *lim, const sr_tolerances *tol);

typedef struct sr_model_info {
  const char *name;
  int nq;      /* state dimension on the Poincare section */
  int nu;      /* number of controls */
  int nout;    /* number of per-step outputs */
  int ncon;    /* number of constraint margins */
  int nprobe;  /* number of quantities sr_model_probe reports */
  int nphases; /* continuous phases per step */
  int ny;      /* ODE state size in each phase */
} sr_model_info;

int sr_model_info_get(const sr_model *m, sr_model_info *info);
/* *control: the control that alone decides a step's phase 0 (the model's promise,
 * phase0_by_end_control: sr_step integrates phase 0 once for consecutive steps from one state
 * with one value of it), or -1 where there is none. */
int sr_model_phase0_control(const sr_model *m, int *control);
/* Names of states, controls, outputs, margins (index in range, else NULL). */
const char *sr_model_state_name(const sr_model *m, int i);
const char *sr_model_control_name(const sr_model *m, int i);
const char *sr_model_output_name(const sr_model *m, int i);
const char *sr_model_margin_name(const sr_model *m, int i);
const char *sr_model_probe_name(const sr_model *m, int i);
int sr_model_limits(const sr_model *m, sr_limits *lim);
/* A copy of m for re-checking its results independently: the same model and limits,
 * integrated with CVODE's BDF method instead of Adams, at rtol and atol tol_factor times m's
 * (tol_factor in [1e-6, 1]; rtol at least 1e-15, atol at least 1e-300). Free it with
 * sr_model_free. */
int sr_model_recheck_create(const sr_model *m, double tol_factor, sr_model **out);
int sr_model_tolerances(const sr_model *m, sr_tolerances *tol);

/* ---- per-thread scratch ----
 * A work belongs to the model it was made from (sr_step refuses a work of another model):
 * free it before that model. One work per thread at a time. */
typedef struct sr_work sr_work;
int sr_work_create(const sr_model *m, sr_work **out);
void sr_work_free(sr_work *w);

/* ---- one step ----
 * q0[nq]: state at the section; u[nu]: controls.
 * Outputs (any may be NULL): q1[nq] state at the next section (for the IP, when the step falls
 * back, or stalls after heel-strike: minus the angle short of mid-stance, a continuous
 * extension, < 0 exactly when the step does not reach the section; 0 if it stalls before
 * heel-strike),
 * out[nout] per-step outputs (for the IP: t_st, t_2, rate_minus, rate_plus), margins[ncon]
 * (each >= 0 iff that constraint holds), failure (SR_FAIL_*; SR_FAIL_NONE iff viable). */
int sr_step(const sr_model *m, sr_work *w, const double *q0, const double *u, double *q1,
            double *out, double *margins, int32_t *failure);

/* The step's trajectory: the ODE state after every internal CVODE step (and at each phase's
 * start and end), the same integration sr_step does. t[k]: time since the step began,
 * phase[k], y[k*ny .. k*ny+ny-1]. At most cap points are written; *count receives the number
 * the step produced (more than cap: call again with a larger buffer). */
int sr_step_trajectory(const sr_model *m, sr_work *w, const double *q0, const double *u, size_t cap,
                       double *t, int32_t *phase, double *y, size_t *count);

/* Diagnostic quantities of a model at ODE state y[ny] of phase k for the step (q0, u): e.g.
 * accelerations, hip torque, ground force, angular momentum (see sr_model_probe_name).
 * vals[nprobe]. SR_EINVAL if the model has no probes. */
int sr_model_probe(const sr_model *m, const double *q0, const double *u, int phase, const double *y,
                   double *vals);

/* Many steps: q0[n*nq], u[n*nu] row-major; outputs as in sr_step, row-major, may be NULL.
 * threads in [1, 256]: worker threads, each with its own sr_work. Results do not depend on
 * threads. */
int sr_step_batch(const sr_model *m, size_t n, const double *q0, const double *u, int threads,
                  double *q1, double *out, double *margins, int32_t *failure);

/* State-dependent control bounds that the limits imply before any step is taken:
 * lo[nu], hi[nu]. For the IP the lower step-length bound is max(x_min, 2 sin theta(t_min)),
 * the stance angle reached at t = t_min integrated to that stop time, so that t_st >= t_min
 * holds exactly at the bound; the upper one is min(x_max, the longest step the first
 * stance's leg compression allows); the push-off bounds are [0, p_max]. The box can be empty
 * (lo > hi for some control: no step from q0 meets the limits); that is SR_OK. */
int sr_control_bounds(const sr_model *m, sr_work *w, const double *q0, double *lo, double *hi);
int sr_control_bounds_batch(const sr_model *m, size_t n, const double *q0, int threads, double *lo,
                            double *hi);

/* ---- regions (model-agnostic; models with a 1-D section state and 1 or 2 controls) ----
 * C_0 = target (a union of closed intervals; a point target is [a, a]); C_n = C_{n-1} U
 * pre(C_{n-1}), pre(T) = states from which one viable step lands in T. The extended regions
 * at grid state s: for each control, the values for which some value of the other control
 * (if the model has two) gives such a step (C-bar_n^u, with target C_{n-1}); a one-control
 * model has one extended region, and its scan is scan[0] samples (scan[1] is not used).
 * Boundaries of C_n are refined between grid points, extended-region endpoints at each grid
 * point, to opts.tol by NLopt (SLSQP, COBYLA as fallback) started from a scan of the control
 * box, each confirmed by the step map. The kernel: K_0 = the state interval, K_n = K_{n-1} n
 * pre(K_{n-1}). */
#define SR_EINTERRUPTED (-5) /* cancelled through sr_progress.cancel */

typedef struct sr_region_opts {
  size_t grid;     /* N grid states */
  double state_lo; /* state interval [state_lo, state_hi] */
  double state_hi;
  int max_steps;        /* K: C_1..C_K at most */
  double tol;           /* boundary tolerance */
  int threads;          /* worker threads */
  int scan[2];          /* scan samples per control */
  int kernel;           /* also compute the viability kernel (0/1) */
  int kernel_max_steps; /* iterations for the kernel */
  int path;             /* 0: the structured path where the model has it, 1: the generic path
                           (docs/regions.md); both give the same regions to tol */
} sr_region_opts;

/* Every field's default (from the option table below). */
void sr_region_opts_default(sr_region_opts *o);

/* The option table (csrc/core/sr_options.c): one row per field of sr_region_opts, in the struct's
 * order, with its default and allowed range (both ends included). sr_region_opts_default sets
 * the defaults and sr_regions_compute refuses a value outside its row's range (SR_EINVAL,
 * the message naming the field and the range). Beyond the rows: state_hi must be > state_lo
 * (and both states of the model), kernel_max_steps is checked only with kernel = 1, and
 * grid * scan[0] * scan[1] must be <= SR_MAX_SCAN_CELLS. */
#define SR_OPTION_INT    0 /* an integer field (int, or size_t for grid) */
#define SR_OPTION_DOUBLE 1 /* a double field */
#define SR_OPTION_BOOL   2 /* an int field that is 0 or 1 */

#define SR_MAX_SCAN_CELLS     50000000 /* grid * scan[0] * scan[1] at most (memory) */
#define SR_MAX_CONTROL_STATES 1000000  /* n of one sr_controls_compute call at most */

typedef struct sr_option_info {
  const char *name;     /* the field's name in sr_region_opts */
  int kind;             /* SR_OPTION_INT, SR_OPTION_DOUBLE or SR_OPTION_BOOL */
  int count;            /* values the field holds (2 for scan, else 1) */
  double default_value; /* the default */
  double lo, hi;        /* the allowed range, both ends included */
  const char *doc;      /* one line: what the option does */
} sr_option_info;

int sr_region_option_count(void);
/* Row i (0 <= i < sr_region_option_count()) into *out; SR_EINVAL otherwise. */
int sr_region_option_info(int i, sr_option_info *out);
/* The engine's feasibility tolerance at boundary tolerance tol: a step confirms a point when
 * every margin is >= -ctol and it lands within ctol of the target (max(0.1 tol, 1e-11)). */
double sr_region_ctol(double tol);
/* The engine's searches' feasibility tolerance at boundary tolerance tol: NLopt holds the
 * constraints to it (ctol / 100 at a fixed state, ctol / 10 with the state a variable of the
 * search, state_varies = 1), so an end of a set lies where a step within it stops; the
 * confirmation accepts ctol on top of that (a structured evaluation and the step map differ
 * by about 1e-11; docs/regions.md, "NLopt's feasibility tolerance"). */
double sr_region_search_ctol(double tol, int state_varies);
/* Whether the region engine counts a step as confirming a point that lands in [a, b]: from
 * state s with controls u, landing at q1 with margins[ncon] (sr_step's), every margin but
 * those the engine enforces otherwise (control box, landing) >= -ctol, and the landing within
 * [a, b] to ctol in the engine's scaled kinetic-energy form (q|q|). *ok: 1 or 0. */
int sr_region_step_confirms(const sr_model *m, double s, const double *u, double q1,
                            const double *margins, double a, double b, double ctol, int *ok);

/* Shared with a caller's thread while a computation runs: read progress, set cancel = 1 to
 * stop it (the call then returns SR_EINTERRUPTED). The fields are volatile ints and longs,
 * not C11 atomics (the cffi bindings read them): a reader sees each value whole on the
 * platforms built here, but a strict C11 reading (ThreadSanitizer) calls it a race. */
typedef struct sr_progress {
  volatile int cancel;
  volatile int stage; /* 0 scan, 1 regions, 2 kernel */
  volatile int step;  /* current n */
  volatile long done; /* grid states done in this stage/step */
  volatile long total;
  volatile long evals; /* step-map evaluations so far (approximate while running) */
} sr_progress;

typedef struct sr_regions sr_regions;
int sr_regions_compute(const sr_model *m, const double *target, size_t ntarget,
                       const sr_region_opts *opts, sr_progress *progress, sr_regions **out);
void sr_regions_free(sr_regions *r);

/* Queries. Interval lists are pairs lo, hi (count intervals, 2*count doubles). */
int sr_regions_steps(const sr_regions *r, int *nsteps); /* C_0..C_nsteps were computed */
int sr_regions_grid(const sr_regions *r, const double **s, size_t *n);
int sr_regions_C(const sr_regions *r, int n, const double **iv, size_t *count);
/* extended region at step n in [1, nsteps], control c in [0, nu - 1], grid index i */
int sr_regions_extended(const sr_regions *r, int n, int c, size_t i, const double **iv,
                        size_t *count);
/* The witnesses of the same intervals' ends: u[4 k .. 4 k + 3] are the controls (u0, u1) of
 * a step from grid state i that the engine confirmed viable and landing in C_(n-1) (to ctol)
 * with control c at interval k's lower end, then at its upper end (u[4k + c] is that end). */
int sr_regions_extended_ends(const sr_regions *r, int n, int c, size_t i, const double **u,
                             size_t *count);
/* The ends of C_n (n in [0, nsteps]; the count intervals of sr_regions_C) and their witnesses:
 * for interval k's lower end (side 0), then its upper end (side 1), w[6 k + 3 side ..
 * 6 k + 3 side + 2] is the state (the end itself) and the controls (u0, u1; u1 = 0 for a model
 * with one control) of a step the engine confirmed viable from that state and landing in
 * C_(n-1) (to ctol: sr_region_step_confirms), and kind[2 k + side] what the end is (SR_END_*);
 * w is NaN where kind is not SR_END_WITNESS. An end of C_n that is an end of C_(n-1) keeps
 * C_(n-1)'s witness (it lands in C_(n-2), within C_(n-1)); C_inf's are those of the last C_n. */
#define SR_END_WITNESS 0 /* refined between grid states: its witness is in w */
#define SR_END_BOUND   1 /* the state interval's own bound (state_lo or state_hi), not refined */
#define SR_END_TARGET  2 /* an end of the target C_0 (given, not computed) */
#define SR_END_NONE    3 /* no confirmed step at the end was kept (an end not certified) */
int sr_regions_C_ends(const sr_regions *r, int n, const double **w, const int32_t **kind,
                      size_t *count);
/* The same for the kernel's ends (the count intervals of sr_regions_kernel; none when the kernel
 * was not computed): each witness lands in the previous kernel iterate K_(k-1)
 * (sr_regions_kernel_previous), of which the kernel K_k = K_(k-1) n pre(K_(k-1)) is a part (within
 * tol of it once converged). */
int sr_regions_kernel_ends(const sr_regions *r, const double **w, const int32_t **kind,
                           size_t *count);
int sr_regions_kernel_previous(const sr_regions *r, const double **iv, size_t *count);
/* converged[0]: the first n with C_{n+1} = C_n (to tol), so that C_inf = C_n; [1], [2]: the
 * same for the extended regions of control 0 and 1; -1 if not within nsteps (or, [2], for a
 * one-control model). */
int sr_regions_converged(const sr_regions *r, int converged[3]);
/* min_steps[i]: smallest n with grid state i in C_n (0 in the target), -1 if none (and for
 * every state of a sr_controls_compute result, which computes no C_n). */
int sr_regions_min_steps(const sr_regions *r, const int32_t **ms);
/* kernel intervals and the iterations it took (-1: not converged or not computed). */
int sr_regions_kernel(const sr_regions *r, const double **iv, size_t *count, int *iterations);
/* counters: step-map evaluations; endpoints decided (each end of each piece of an extended
 * region or of a C_n / kernel boundary, once per stage that sets it); of those, the ones no
 * step map confirmed (they fall back to the best confirmed point, an inner bound). */
int sr_regions_stats(const sr_regions *r, long *evals, long *endpoints, long *unconfirmed);

/* Feasible controls at n given states for one target (one step): with fixed_control = -1 the
 * projections onto each control (as the extended regions); with fixed_control = c (a model
 * with two controls only), the feasible values of the other control when control c is held
 * at fixed[i]. Read the results with sr_regions_extended(r, 1, control, i, ...); opts gives
 * tol, threads, scan, path and the state interval the target must lie in (grid, max_steps and
 * kernel are ignored). n in
 * [1, SR_MAX_CONTROL_STATES], n times the scan samples per state at most SR_MAX_SCAN_CELLS.
 * The result holds C_0 (the target) and an empty C_1. */
int sr_controls_compute(const sr_model *m, size_t n, const double *states, int fixed_control,
                        const double *fixed, const double *target, size_t ntarget,
                        const sr_region_opts *opts, sr_regions **out);

#ifdef __cplusplus
}
#endif
#endif
