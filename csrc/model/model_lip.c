/* The linear inverted pendulum (LIP): point-mass hip at constant height 1 over massless
 * telescopic legs, non-dimensional (m = g = 1, hip height 1; paper section V, ref. [18]).
 *
 * Section: mid-stance (hip above the stance foot, x = 0), state q = (v0 >= 0), hip speed.
 * Controls: u = (X, T): step length (new foot from the old foot) in [x_min, x_max] and step
 * time from mid-stance T >= t_min. p_max is not used.
 * ODE state y = (x, x'), x the hip position relative to the stance foot; x'' = x.
 * Phase 0: from mid-stance to t = T (a root of t - T).
 * Switch: the new foot lands at X: x -> x - X (must be < 0: ahead of the hip), x' unchanged.
 * Phase 1: to the next mid-stance x = 0 (root), or falls back (x' = 0 first).
 * The orbital energy (x'^2 - x^2) is never used here: rates come from the integration. */
#include <math.h>

#include "sr_ipfamily.h"

enum { M_X_LO, M_X_HI, M_TIME, M_PLACE, M_FALL, M_N };
enum { O_XT, O_VT, O_T2, O_N };

static const char *const state_names[] = {"v0"};
static const char *const control_names[] = {"X", "T"};
static const char *const output_names[] = {"x_T", "v_T", "t_2"};
static const char *const margin_names[] = {"step_length_min", "step_length_max", "step_time",
                                           "placement", "fall_back"};
static const unsigned char margin_box[] = {1, 1, 1, 0, 0};
static const unsigned char margin_landing[] = {0, 0, 0, 0, 1}; /* fall_back */
static const int margin_codes[] = {SR_FAIL_STEP_LENGTH, SR_FAIL_STEP_LENGTH, SR_FAIL_STEP_TIME,
                                   SR_FAIL_PLACEMENT, SR_FAIL_FALL_BACK};

#define LIP_T_MIN 1e-9 /* CVODE cannot place the switch root closer to t = 0 */
#define LIP_T_MAX 100.0

static int lip_check_control(const sr_step_ctx *c, char *msg) {
  if (sr_check_finite_range("X", c->u[0], 0.0, 2.0, 0, 0, msg)) return SR_EINVAL;
  return sr_check_finite_range("T", c->u[1], LIP_T_MIN, LIP_T_MAX, 0, 0, msg);
}

static int lip_rhs(const sr_step_ctx *c, int k, double t, const double *y, double *yd) {
  (void)c;
  (void)k;
  (void)t;
  yd[0] = y[1];
  yd[1] = y[0];
  return 0;
}

static double lip_end_root(const sr_step_ctx *c, double t, const double *y) {
  (void)y;
  return t - c->u[1];
}

static int lip_roots(const sr_step_ctx *c, int k, double t, const double *y, double *g) {
  if (k == 0) {
    g[0] = lip_end_root(c, t, y);
  } else {
    g[0] = y[0];
    g[1] = y[1];
  }
  return 0;
}

static int lip_begin(sr_step_ctx *c, double *y0, double *out, double *mg) {
  double X = c->u[0], T = c->u[1];
  (void)out;
  mg[M_X_LO] = X - c->lim->x_min;
  mg[M_X_HI] = c->lim->x_max - X;
  mg[M_TIME] = T - c->lim->t_min;
  y0[0] = 0.0;
  y0[1] = c->q0[0];
  return 0;
}

static int lip_transition(sr_step_ctx *c, int k, double t, const double *y, double *yn, double *out,
                          double *mg) {
  (void)k;
  (void)t;
  double X = c->u[0];
  out[O_XT] = y[0];
  out[O_VT] = y[1];
  mg[M_PLACE] = X - y[0];
  yn[0] = y[0] - X;
  yn[1] = y[1];
  /* the new foot at or behind the hip: the hip is at (or past) the next mid-stance already */
  if (yn[0] >= 0.0) { /* the margin says so too, also at equality */
    if (!(mg[M_PLACE] < 0.0)) mg[M_PLACE] = -1e-300;
    return SR_FAIL_PLACEMENT;
  }
  if (!(yn[1] > 0.0)) return SR_FAIL_FALL_BACK; /* at rest behind the new foot: turns at once */
  return 0;
}

static int lip_finish(sr_step_ctx *c, int k, int fail, double t, const double *y, double *q1,
                      double *out, double *mg) {
  (void)c;
  if (k == 0) { /* cannot happen (T <= LIP_T_MAX < horizon), but stay defined */
    q1[0] = 0.0;
    return 0;
  }
  out[O_T2] = t;
  if (fail == SR_FAIL_PLACEMENT) { /* continuous extension, the speed at the switch */
    q1[0] = y[1];
    mg[M_FALL] = SR_UNREACHED;
  } else {
    /* mid-stance, or as the IP a fall back (or a stall at the horizon) short of it, so that
     * q1 |q1| (and the margin) is the energy deficit */
    sr_ipf_land(fail, y, q1, &mg[M_FALL]);
  }
  return 0;
}

/* T from t_min up to the placement bound: beyond asinh(x_max / v0) the hip has passed the
 * farthest foothold at the switch. */
static int lip_control_bounds(sr_step_ctx *c, sr_work *w, double *lo, double *hi) {
  (void)w;
  double v = c->q0[0];
  lo[0] = c->lim->x_min;
  hi[0] = c->lim->x_max;
  lo[1] = fmax(c->lim->t_min, LIP_T_MIN);
  hi[1] = v > 0.0 ? fmin(LIP_T_MAX, asinh(c->lim->x_max / v)) : LIP_T_MAX;
  return 0;
}

/* Step times are in [LIP_T_MIN, LIP_T_MAX] (sinh overflows not far beyond): so is t_min
 * (the common row of the limits table, narrowed). */
static const sr_param_info lip_limits[] = {
    {"t_min", SR_PARAM_REAL, 0.0, 0.0, LIP_T_MAX, 0, 0, "smallest step time (from mid-stance)"},
};

const sr_model_def sr_model_lip = {
    .name = "lip",
    SR_IPF_DEF(lip),
    .phases =
        {
            {.nevents = 1, .events = {{SR_EV_END, +1, 0, 0}}},
            {.nevents = 2,
             .events = {{SR_EV_END, +1, 0, 0}, {SR_EV_FAIL, -1, SR_FAIL_FALL_BACK, 0}}},
        },
    /* no parameters; v0 = 0 or in [1e-200, 10] */
    .nlimit_table = 1,
    .limit_table = lip_limits,
    .check_control = lip_check_control,
    .scan_cap = {2.0, LIP_T_MAX},
    /* structure: phase 0 does not depend on (X, T) up to the switch at t = T; after it the
     * hip moves on x'' = x relative to the new foot, from x = x(T) - X >= -2, no path
     * constraint */
    .structured = 1,
    .phase0_proven = 1,
    .end_root = lip_end_root,
    .end_control = 1,
    .phase0_by_end_control = 1,
    .curve_config_min = -2.5,
    /* for q = 0 a point on the stable manifold v = -x of the equilibrium (exact: the
     * dynamics are linear) */
    .section_start = sr_ipf_section_start,
};
