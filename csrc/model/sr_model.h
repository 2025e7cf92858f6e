/* Internal: the model interface. A model is data (dimensions, names) plus callbacks for its
 * state checks, stance ODE, events, collision maps and constraints. The step driver
 * (sr_step.c) and everything above it (the region engine) use only this interface.
 *
 * A step is a sequence of continuous phases. Each phase has root functions of kind
 *   SR_EV_END   the phase ends successfully when this root is crossed in its direction;
 *   SR_EV_FAIL  the step ends as failed (code) when it is crossed;
 *   SR_EV_PATH  a path constraint c(t, y) >= 0: two consecutive root slots, c then dc/dt.
 *               The driver records the first crossing of c into negative as a failure (code)
 *               and tracks min c over the phase (at both ends and at interior minima, the
 *               roots of dc/dt) into margins[margin], so the margin is continuous. */
#ifndef SR_MODEL_H
#define SR_MODEL_H

#include "stepreach.h"

#define SR_PI         3.14159265358979323846 /* M_PI is not C11 */
#define SR_MAX_Y      16
#define SR_MAX_Q      8
#define SR_MAX_U      8
#define SR_MAX_ROOTS  16
#define SR_MAX_CON    24
#define SR_MAX_OUT    16
#define SR_MAX_PHASES 4
#define SR_MSG        512

enum { SR_EV_END = 1, SR_EV_FAIL = 2, SR_EV_PATH = 3 };

typedef struct sr_event_def {
  int kind;      /* SR_EV_* */
  int direction; /* END/FAIL: +1 rising, -1 falling, 0 both (PATH: ignored) */
  int code;      /* FAIL/PATH: SR_FAIL_* */
  int margin;    /* PATH: index of the margin that receives min c */
} sr_event_def;

typedef struct sr_phase_def {
  int nevents;
  sr_event_def events[SR_MAX_ROOTS];
} sr_phase_def;

/* What a step's callbacks see: the model, the step's inputs and scratch for derived values. */
typedef struct sr_step_ctx {
  const sr_model *m;
  const void *params; /* the model's parameter block */
  const sr_limits *lim;
  const double *q0, *u;
  double aux[16]; /* model scratch, filled by begin() (e.g. the step angle) */
} sr_step_ctx;

typedef struct sr_model_def {
  const char *name;
  int nq, nu, ny, nout, ncon, nphases;
  const char *const *state_names, *const *control_names, *const *output_names, *const *margin_names;
  /* margin_codes[i]: the SR_FAIL_* code reported when margin i is the first negative one.
   * Margins are ordered as the step meets them (static limits first), so the failure of a
   * step is the first constraint it violated. */
  const int *margin_codes;
  /* margin_box[i] = 1: margin i only restates a bound of the control box (control_bounds),
   * which the region engine enforces as variable bounds; it leaves such margins out of its
   * NLopt constraints (duplicate active constraints stall SLSQP). May be NULL. */
  const unsigned char *margin_box;
  /* margin_landing[i] = 1: margin i holds iff the step reaches the section, and the state q1
   * is a continuous extension that is < 0 exactly when it does not (a fall back: minus the
   * distance short of the section, scaled so that q1 |q1|, which the region engine constrains,
   * is continuously differentiable across 0). For landing sets in q1 >= 0 such a margin restates
   * "q1 >= 0", so the region engine leaves it out like a box margin: a target on that
   * boundary (stopping, v = 0 reached in the limit) is then inside the feasible set, not at
   * its edge. Every other margin still decides viability. May be NULL. */
  const unsigned char *margin_landing;
  sr_phase_def phases[SR_MAX_PHASES];
  /* The model's own parameters (nparam_table rows; may be 0) and the limits whose range it
   * narrows (nlimit_table rows replacing rows of the common "limits" table by name; may be
   * 0): their defaults and ranges, which init_params and check_limits apply through
   * sr_param_check. */
  int nparam_table, nlimit_table;
  const sr_param_info *param_table, *limit_table;
  size_t params_size;
  /* Fill the parameter block from user values; message on error. */
  int (*init_params)(void *params, const double *values, size_t n, char *msg);
  /* (May be NULL.) Limits the model cannot honour beyond the common ranges (sr_core.c), at
   * model creation; message naming the limit and its range. */
  int (*check_limits)(const sr_limits *lim, char *msg);
  /* Input validation (errors, not failures), message naming the parameter and range. */
  int (*check_state)(const sr_step_ctx *c, char *msg);
  int (*check_control)(const sr_step_ctx *c, char *msg);
  /* Before phase 0: static margins (control limits), aux, the phase-0 ODE state y0. */
  int (*begin)(sr_step_ctx *c, double *y0, double *out, double *margins);
  /* End of phase k (k < nphases-1) at local time t: the collision map to phase k+1's y0,
   * outputs and margins. Returns 0 to go on, a SR_FAIL_* code (> 0) when the step cannot
   * go on (finish() is then called for phase k+1 with ynext at t = 0), < 0 on error. */
  int (*transition)(sr_step_ctx *c, int k, double t, const double *y, double *ynext, double *out,
                    double *margins);
  /* End of the step: last phase ended (fail_code 0) or a terminal event of phase k fired
   * (fail_code != 0), at local time t and state y. Fill q1, outputs, terminal margins. */
  int (*finish)(sr_step_ctx *c, int k, int fail_code, double t, const double *y, double *q1,
                double *out, double *margins);
  /* ODE right-hand side and root functions of phase k. Return 0, or nonzero to abort. */
  int (*rhs)(const sr_step_ctx *c, int k, double t, const double *y, double *ydot);
  int (*roots)(const sr_step_ctx *c, int k, double t, const double *y, double *g);
  /* Optional: phase 0's END function alone, the same value as roots()' g[0] for phase 0 (the
   * structured path locates phase 0's end on its record with it; NULL: roots()). */
  double (*end_root)(const sr_step_ctx *c, double t, const double *y);
  /* Finite caps on the control box for the region scan, beyond which the model has no
   * viable step (so an unlimited control can be scanned). */
  double scan_cap[SR_MAX_U];
  /* State-dependent control bounds (may use sr_integrate_to); values inside them must be
   * valid controls for check_control. */
  int (*control_bounds)(sr_step_ctx *c, sr_work *w, double *lo, double *hi);
  /* Optional diagnostics at ODE state y of phase k (after begin() filled aux): nprobe values
   * named probe_names. */
  int nprobe;
  const char *const *probe_names;
  int (*probe)(const sr_step_ctx *c, int k, const double *y, double *vals);
  /* The step's structure, for the region engine's structured path (docs/regions.md);
   * structured = 0: the generic path only. structured = 1 promises:
   *  - two phases; phase 0's ODE, its PATH/FAIL events and path margins do not depend on
   *    the controls; its END root (event 0) depends on the controls only through control
   *    end_control and rises through 0 once, at a time that grows with that control (the
   *    box's upper end of that control ends phase 0 last);
   *  - phase 1 is autonomous and planar, y = (configuration, rate): it reaches the section
   *    when y[0] rises through 0, with section state q1 = y[1]; a trajectory that reaches
   *    the section has rate > 0 on the way and its path margins are smallest at its start;
   *    every configuration a step can start phase 1 at is in [curve_config_min, 0);
   *  - section_start(q1, y): the phase-1 state at the section with state q1 > 0, and for
   *    q1 = 0 (an equilibrium) a point on its stable manifold next to it, from which the
   *    states that reach the section in the limit are integrated backward. */
  int structured;
  int end_control;
  /* phase0_by_end_control = 1 promises (for any model, structured or not): phase 0 (begin's
   * y0 and aux, the phase's ODE, its events and path margins) depends on the controls only
   * through control end_control, and begin() sets none of phase 0's path margins. sr_step
   * then keeps the last two ends of phase 0 in its work and does not integrate one again
   * for the same model, section state and value of that control. */
  int phase0_by_end_control;
  double curve_config_min;
  int (*section_start)(const sr_step_ctx *c, double q1, double *y);
  /* Optional, for a definition whose structure holds only for some parameters and limits:
   * nonzero if this instance keeps the promises above (NULL: every instance does). */
  int (*has_structure)(const void *params, const sr_limits *lim);
  /* phase0_proven = 1: the promise on phase 0 above holds by the model's equations for every
   * instance that has the structure (the built-in models; sr_model_structured), so a step map
   * confirming an endpoint on the structured path takes phase 0 from the state's record, which is
   * CVODE's own integration of it (sr_se_full). A user model's claim is checked on samples only:
   * its step maps integrate phase 0. */
  int phase0_proven;
  /* Optional: turns path margins the model tracks in a raw form (e.g. minus a squared peak)
   * into the ones finish() reports. finish() calls it itself; the structured path calls it
   * for a step that reaches phase 1, whose finish() it does not call. */
  void (*path_margins)(const sr_step_ctx *c, double *margins);
} sr_model_def;

/* Whether model m has the structure of the structured path (sr_model_def.structured and, if
 * the definition has it, has_structure). */
int sr_model_structured(const sr_model *m);

/* A trajectory of one phase recorded with CVODE's own interpolating polynomials: step k is
 * valid between te[k-1] (t0 for k = 0) and te[k], as the Taylor polynomial about tc[k] with
 * coefficients d[k][j] = y^(j)(tc[k]) / j!, j <= ord[k] (what CVodeGetDky evaluates). Time
 * runs backward when te decreases. Checkpoints: the path margins' running minima at the
 * start and at every path root (cpm[i * SR_MAX_CON + margin]; NAN: not met yet). */
#define SR_REC_ORD 13
typedef struct sr_rec {
  int ny, n, cap, ncp, cpcap;
  double t0;
  double *tc, *te, *d;
  int *ord;
  double *cpt, *cpm;
  double *ye;          /* ye[k * ny + i]: y[i] at te[k] on step k's polynomial (filled when done) */
  double y0[SR_MAX_Y]; /* y at t0 on step 0's polynomial (filled when done) */
  int end;             /* 0: ended by the phase's END event; else SR_FAIL_* that ended it */
  unsigned long stamp; /* unique per recording (a record's storage may be recorded again) */
  const struct sr_model *m; /* a record of phase 0 (sr_se_record): its model and section */
  double q0;                /* state (else NULL and 0) */
} sr_rec;

void sr_rec_free(sr_rec *r);
/* y (and ydot, if not NULL) at time t of step k of the record (t may be outside the step). */
void sr_rec_eval(const sr_rec *r, int k, double t, double *y, double *ydot);

struct sr_model {
  const sr_model_def *def;
  sr_limits lim;
  sr_tolerances tol;
  double params[32];
  int bdf; /* integrate with CVODE's BDF method (a re-check model, sr_model_recheck_create) */
};

/* Registry of models (sr_models.c). */
const sr_model_def *sr_find_model(const char *name);

/* Create a model from a definition (used by the registry and by C tests' own models). */
int sr_model_create_def(sr_model **out, const sr_model_def *def, const double *params,
                        size_t nparams, const sr_limits *lim, const sr_tolerances *tol);

/* Driver services for models (sr_step.c). */
/* Integrate phase k from (0, y0) to stop time t_stop exactly, or until an END root of
 * phase k fires first; y receives the state there, *t_end the time reached, *hit_end 1 if
 * an END root ended it. */
int sr_integrate_to(sr_work *w, sr_step_ctx *c, int k, const double *y0, double t_stop, double *y,
                    double *t_end, int *hit_end);

/* Integrate phase k from (0, y0) as sr_step would (END, FAIL and PATH events, the horizon),
 * recording its polynomials and path minima in rec. */
int sr_record_phase(sr_work *w, sr_step_ctx *c, int k, const double *y0, sr_rec *rec);
/* Integrate phase k's ODE backward in time from (0, y0) until y[0] falls to ymin (or the
 * rate leaves (0, rmax), or the horizon), recording it in rec. */
int sr_record_backward(sr_work *w, sr_step_ctx *c, int k, const double *y0, double ymin,
                       double rmax, sr_rec *rec);

/* Error helpers (sr_core.c). */
int sr_set_error(int status, const char *fmt, ...);
/* v against a parameter table's row: SR_OK, or SR_EINVAL with a message naming the
 * parameter and its range. */
int sr_param_check(const sr_param_info *p, double v, char *msg);
/* The common "limits" and "tolerances" tables (sr_params.c), SR_NLIMITS / SR_NTOLS rows. */
#define SR_NLIMITS 4
#define SR_NTOLS   4
extern const sr_param_info sr_limit_table[SR_NLIMITS], sr_tol_table[SR_NTOLS];
int sr_check_finite_range(const char *name, double v, double lo, double hi, int lo_open,
                          int hi_open, char *msg);

#endif
