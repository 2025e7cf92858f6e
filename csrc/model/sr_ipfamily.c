/* Shared pieces of the inverted-pendulum family of models (sr_ipfamily.h). */
#include <math.h>
#include <stdio.h>

#include "sr_ipfamily.h"

int sr_ipf_check_state(const sr_step_ctx *c, char *msg) {
  double v = c->q0[0];
  if (v == 0.0 || (v >= SR_IPF_STATE_MIN && v <= 10.0)) return 0;
  snprintf(msg, SR_MSG, "state %s must be 0 or finite in [%g, 10], got %.17g",
           c->m->def->state_names[0], SR_IPF_STATE_MIN, v);
  return SR_EINVAL;
}

int sr_ipf_check_control(const sr_step_ctx *c, char *msg) {
  if (sr_check_finite_range("x_st", c->u[0], SR_IPF_X_MIN, 2.0, 0, 1, msg)) return SR_EINVAL;
  return sr_check_finite_range("p", c->u[1], -1e3, 1e3, 0, 0, msg);
}

void sr_ipf_begin(sr_step_ctx *c, double *y0, double *mg) {
  double x = c->u[0], p = c->u[1];
  c->aux[0] = asin(0.5 * x);
  mg[SR_IPF_M_P_LO] = p;
  mg[SR_IPF_M_P_HI] = c->lim->p_max - p;
  mg[SR_IPF_M_X_LO] = x - c->lim->x_min;
  mg[SR_IPF_M_X_HI] = c->lim->x_max - x;
  y0[0] = 0.0;
  y0[1] = c->q0[0];
}

void sr_ipf_land(int fail, const double *y, double *q1, double *fall_margin) {
  if (fail) {
    q1[0] = -fabs(y[0]);
    *fall_margin = fail == SR_FAIL_FALL_BACK ? -(y[0] * y[0]) : SR_UNREACHED;
  } else {
    q1[0] = y[1];
    *fall_margin = y[1] * y[1];
  }
}

void sr_ipf_section_point(double q, double rate0, double *y) {
  y[0] = q > 0.0 ? 0.0 : -1e-6;
  y[1] = q > 0.0 ? q : rate0;
}

int sr_ipf_section_start(const sr_step_ctx *c, double q, double *y) {
  (void)c;
  sr_ipf_section_point(q, 1e-6, y);
  return 0;
}
