/* Internal: what the inverted-pendulum family of models (ip, lip, legmass) shares. Each has
 * one section state (a rate at mid-stance), a stance ODE state y = (configuration, rate) and
 * a second phase that ends at the next mid-stance (y[0] rising through 0) or falls back
 * (y[1] falling through 0). The models with the IP's controls (x_st, p: ip, legmass) also
 * share their input checks and the static margins of begin(). */
#ifndef SR_IPFAMILY_H
#define SR_IPFAMILY_H

#include "sr_model.h"

/* Smallest positive section state accepted (0 is accepted too: standing, a stall). */
#define SR_IPF_STATE_MIN 1e-200
/* Smallest step length x_st of the IP's controls (a step angle below 5e-10 is no step, and
 * CVODE cannot place a root that close to t = 0). */
#define SR_IPF_X_MIN 1e-9

/* Margins every model with the IP's controls puts first, in this order. */
enum { SR_IPF_M_P_LO, SR_IPF_M_P_HI, SR_IPF_M_X_LO, SR_IPF_M_X_HI };

/* The section state must be 0 or finite in [SR_IPF_STATE_MIN, 10]; the message names it by
 * the model's state_names[0]. */
int sr_ipf_check_state(const sr_step_ctx *c, char *msg);

/* The IP's controls: x_st in [SR_IPF_X_MIN, 2), p finite in [-1e3, 1e3]. */
int sr_ipf_check_control(const sr_step_ctx *c, char *msg);

/* begin() for the IP's controls: aux[0] = alpha = asin(x_st / 2), the push-off and
 * step-length margins (SR_IPF_M_*), y0 = (0, q0). */
void sr_ipf_begin(sr_step_ctx *c, double *y0, double *margins);

/* The end of the second stance (fail: 0 at mid-stance, else the code that ended it) at ODE
 * state y: the section state q1 and the fall_back margin. At mid-stance q1 = y[1] and the
 * margin y[1]^2 (twice the energy surplus over the summit); otherwise q1 = -|y[0]|, minus the
 * distance short of mid-stance where it turned back (a continuous extension, < 0 exactly when
 * the step does not reach the section; a stall at the horizon too), and the margin minus
 * y[0]^2 for a fall back (about linear in the energy deficit), SR_UNREACHED for any other
 * failure. */
void sr_ipf_land(int fail, const double *y, double *q1, double *fall_margin);

/* section_start for the family: (0, q) for q > 0; for q = 0 the point (-1e-6, 1e-6) on the
 * stable manifold of the upright equilibrium (exact for the LIP, 4e-20 off for the IP). */
int sr_ipf_section_start(const sr_step_ctx *c, double q, double *y);
/* The same with the rate at theta = -1e-6 for q = 0 given: omega 1e-6 for a stance
 * theta'' = omega^2 sin theta, next to its stable manifold. */
void sr_ipf_section_point(double q, double rate0, double *y);

/* The fields of an sr_model_def that every model of the family fills the same way: one
 * section state, two controls, two phases with ODE state (configuration, rate), the check of
 * the section state; the tables by the names each model file gives them (state_names,
 * control_names, output_names, margin_names, margin_codes, margin_box, margin_landing; the
 * counts O_N and M_N) and the callbacks prefix_begin, prefix_transition, prefix_finish,
 * prefix_rhs, prefix_roots and prefix_control_bounds. The model adds the rest (name, phases,
 * parameters, check_control, scan caps, structure, probes). */
#define SR_IPF_DEF(prefix)                                                                       \
  .nq = 1, .nu = 2, .ny = 2, .nout = O_N, .ncon = M_N, .nphases = 2, .state_names = state_names, \
  .control_names = control_names, .output_names = output_names, .margin_names = margin_names,    \
  .margin_codes = margin_codes, .margin_box = margin_box, .margin_landing = margin_landing,      \
  .check_state = sr_ipf_check_state, .begin = prefix##_begin, .transition = prefix##_transition, \
  .finish = prefix##_finish, .rhs = prefix##_rhs, .roots = prefix##_roots,                       \
  .control_bounds = prefix##_control_bounds

#endif
