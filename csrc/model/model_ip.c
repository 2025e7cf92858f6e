/* The paper's inverted-pendulum (IP) biped: point-mass hip, massless rigid legs of length 1,
 * non-dimensional (m = l = g = 1).
 *
 * Section: mid-stance (stance angle theta = 0), state q = (theta0' > 0).
 * Controls: u = (x_st, p): step length in (0, 2) and push-off impulse along the trailing leg.
 * ODE state y = (theta, theta'), stance dynamics theta'' = sin(theta).
 * Phase 0: mid-stance -> heel-strike at theta = alpha = asin(x_st / 2) (root).
 * Collision (push-off then plastic heel-strike, eq. 1 with theta_sw = -alpha):
 *   theta'+ = theta'- cos(2 alpha) + p sin(2 alpha), new stance angle -alpha.
 * Phase 1: theta = -alpha -> next mid-stance theta = 0 (root), or falls back (theta' = 0).
 * No energy formula is used here: all rates come from the integration. */
#include <math.h>

#include "sr_ipfamily.h"

enum {
  M_P_LO = SR_IPF_M_P_LO,
  M_P_HI,
  M_X_LO,
  M_X_HI,
  M_COMP1,
  M_TIME,
  M_IMPULSE,
  M_COMP2,
  M_FALL,
  M_N
};
enum { O_TST, O_T2, O_RMINUS, O_RPLUS, O_N };

static const char *const state_names[] = {"theta0"};
static const char *const control_names[] = {"x_st", "p"};
static const char *const output_names[] = {"t_st", "t_2", "rate_minus", "rate_plus"};
static const char *const margin_names[] = {"push_off_min",    "push_off_max",  "step_length_min",
                                           "step_length_max", "compression_1", "step_time",
                                           "impulse",         "compression_2", "fall_back"};
static const unsigned char margin_box[] = {1, 1, 1, 1, 0, 0, 0, 0, 0};
static const unsigned char margin_landing[] = {0, 0, 0, 0, 0, 0, 0, 0, 1}; /* fall_back */
static const int margin_codes[] = {SR_FAIL_PUSH_OFF,    SR_FAIL_PUSH_OFF, SR_FAIL_STEP_LENGTH,
                                   SR_FAIL_STEP_LENGTH, SR_FAIL_FLIGHT,   SR_FAIL_STEP_TIME,
                                   SR_FAIL_IMPULSE,     SR_FAIL_FLIGHT,   SR_FAIL_FALL_BACK};

/* aux[0] = alpha (step angle); aux[1] = 1 while control_bounds looks for the compression
 * limit (then phase 0's END root is leg compression reaching 0) */

static int ip_rhs(const sr_step_ctx *c, int k, double t, const double *y, double *yd) {
  (void)c;
  (void)k;
  (void)t;
  yd[0] = y[1];
  yd[1] = sin(y[0]);
  return 0;
}

/* Leg compression F = cos(theta) - theta'^2 (eq. 3) and its rate
 * dF/dt = -theta' sin(theta) - 2 theta' theta'' = -3 theta' sin(theta). */
static double ip_end_root(const sr_step_ctx *c, double t, const double *y) {
  (void)t;
  return c->aux[1] != 0.0 ? y[1] * y[1] - cos(y[0]) : y[0] - c->aux[0];
}

static int ip_roots(const sr_step_ctx *c, int k, double t, const double *y, double *g) {
  if (k == 0)
    g[0] = ip_end_root(c, t, y);
  else
    g[0] = y[0];
  g[1] = cos(y[0]) - y[1] * y[1];
  g[2] = -3.0 * y[1] * sin(y[0]);
  if (k == 1) g[3] = y[1];
  return 0;
}

static int ip_begin(sr_step_ctx *c, double *y0, double *out, double *mg) {
  (void)out;
  sr_ipf_begin(c, y0, mg);
  return 0;
}

static int ip_transition(sr_step_ctx *c, int k, double t, const double *y, double *yn, double *out,
                         double *mg) {
  (void)k;
  double a = c->aux[0], p = c->u[1];
  double rm = y[1];
  double s2 = sin(2.0 * a), c2 = cos(2.0 * a);
  double rp = rm * c2 + p * s2;
  out[O_TST] = t;
  out[O_RMINUS] = rm;
  out[O_RPLUS] = rp;
  mg[M_TIME] = t - c->lim->t_min;
  /* Hip velocity after push-off, component along the new leg (foot to hip):
   * p cos 2a - theta'- sin 2a; the heel-strike impulse is its negative (eq. 4b). */
  mg[M_IMPULSE] = rm * s2 - p * c2;
  yn[0] = -a;
  yn[1] = rp;
  if (!(rp > 0.0)) { /* moves backward from the start of the new stance */
    mg[M_COMP2] = cos(a) - rp * rp;
    return SR_FAIL_FALL_BACK;
  }
  return 0;
}

static int ip_finish(sr_step_ctx *c, int k, int fail, double t, const double *y, double *q1,
                     double *out, double *mg) {
  if (k == 0) { /* stalled before heel-strike */
    out[O_TST] = t;
    mg[M_TIME] = t - c->lim->t_min;
    q1[0] = 0.0;
    return 0;
  }
  out[O_T2] = t;
  /* a fall back: q1 |q1| (like the fall_back margin) is about twice the energy surplus on
   * both sides of the boundary; the step is not viable */
  sr_ipf_land(fail, y, q1, &mg[M_FALL]);
  return 0;
}

/* Smallest step length the time limit allows: the stance angle at t = t_min, integrated to
 * that stop time (so t_st >= t_min holds at the bound to integrator accuracy).
 * Longest step length leg compression allows: compression F = cos(theta) - theta'^2 falls
 * along the first stance (dF/dt = -3 theta' sin(theta) < 0), so a heel-strike beyond the
 * angle where F reaches 0 follows a flight (compression_1 < 0): no viable step has a longer
 * step length. That angle is found as phase 0's END root (theta'^2 - cos(theta) rising
 * through 0), integrated by CVODE. The region scan then spends its samples on viable step
 * lengths (next to theta0 = 1 the bound is 0.3 of the geometric 2: 7x finer lines, which
 * found a largest push-off 6e-3 beyond what the scan over (0, 2) saw). The bound is that
 * angle's step length itself, where compression_1 is 0 to roundoff (either sign): the region
 * engine's endpoint solver handles a bound and a constraint active together. */
static int ip_control_bounds(sr_step_ctx *c, sr_work *w, double *lo, double *hi) {
  double y0[2] = {0.0, c->q0[0]}, y[2], t;
  int hit = 0;
  c->aux[0] = 0.5 * SR_PI; /* the END root: leg horizontal, no step length left */
  int st = sr_integrate_to(w, c, 0, y0, c->lim->t_min, y, &t, &hit);
  if (st) return st;
  double xt = hit ? 2.0 : 2.0 * sin(y[0]);
  lo[0] = fmax(fmax(c->lim->x_min, xt), SR_IPF_X_MIN);
  hi[0] = c->lim->x_max;
  if (c->q0[0] > 0.0 && c->q0[0] < 1.0) { /* F(0) = 1 - theta0^2 > 0: the limit exists */
    c->aux[1] = 1.0;
    st = sr_integrate_to(w, c, 0, y0, c->m->tol.horizon, y, &t, &hit);
    c->aux[1] = 0.0;
    if (st) return st;
    if (hit) hi[0] = fmin(hi[0], 2.0 * sin(y[0]));
  }
  lo[1] = 0.0;
  hi[1] = c->lim->p_max;
  return 0;
}

const sr_model_def sr_model_ip = {
    .name = "ip",
    SR_IPF_DEF(ip),
    .phases =
        {
            {.nevents = 3,
             .events = {{SR_EV_END, +1, 0, 0}, {SR_EV_PATH, 0, SR_FAIL_FLIGHT, M_COMP1}, {0}}},
            {.nevents = 4,
             .events = {{SR_EV_END, +1, 0, 0},
                        {SR_EV_PATH, 0, SR_FAIL_FLIGHT, M_COMP2},
                        {0},
                        {SR_EV_FAIL, -1, SR_FAIL_FALL_BACK, 0}}},
        },
    /* no parameters; theta0 = 0 (standing: a stall) or in [1e-200, 10]; x_st in [1e-9, 2) */
    .check_control = sr_ipf_check_control,
    /* Scan caps: x_st < 2 by geometry; no viable step has p > 1.12, because leg compression
     * keeps rate_plus <= sqrt(cos a) <= 1 with rate_plus = rate_minus cos 2a + p sin 2a,
     * (6b) gives p <= rate_minus tan 2a for 2a < pi/2, and a <= arccos(2/3) otherwise. */
    .scan_cap = {2.0, 1.2},
    /* structure: the first stance does not depend on (x_st, p) up to heel-strike at
     * theta = alpha(x_st), which comes later for a longer step; the second stance is planar
     * and autonomous, starts at theta = -alpha > -pi/2, and its leg compression grows up to
     * mid-stance (dF/dt = -3 theta' sin theta > 0 for theta < 0 < theta') */
    .structured = 1,
    .phase0_proven = 1,
    .end_root = ip_end_root,
    .end_control = 0,
    .phase0_by_end_control = 1,
    .curve_config_min = -1.571,
    /* for q = 0 a point on the stable manifold of the upright equilibrium,
     * theta' = -theta (1 - theta^2 / 24 + ...), 4e-20 off at 1e-6 */
    .section_start = sr_ipf_section_start,
};
