/* The driver's path-constraint monitor (used for leg compression) must catch a dip below zero
 * in the middle of a phase, where both phase ends are fine. A test model with
 *   s' = v (v = q0), the phase ends at s = 1, c(s) = (s - 1/2)^2 - delta:
 * c = 1/4 - delta at both ends and min c = -delta at s = 1/2. Checking only the ends would call
 * every delta < 1/4 viable. */
#include <math.h>

#include "check.h"
#include "sr_model.h"

static const char *const sn[] = {"v"}, *const un[] = {"unused"}, *const on[] = {"t"},
                         *const mn[] = {"dip"};
static const int mc[] = {SR_FAIL_FLIGHT};

static int dip_init(void *params, const double *v, size_t n, char *msg) {
  if (n != 1) {
    snprintf(msg, SR_MSG, "dip model takes 1 parameter (delta), got %zu", n);
    return -1;
  }
  ((double *)params)[0] = v[0];
  return 0;
}
static int ok_state(const sr_step_ctx *c, char *msg) {
  return sr_check_finite_range("state v", c->q0[0], 0.0, 10.0, 1, 0, msg);
}
static int ok_control(const sr_step_ctx *c, char *msg) {
  (void)c;
  (void)msg;
  return 0;
}
static int dip_begin(sr_step_ctx *c, double *y0, double *out, double *mg) {
  (void)out;
  (void)mg;
  (void)c;
  y0[0] = 0.0;
  return 0;
}
static int dip_rhs(const sr_step_ctx *c, int k, double t, const double *y, double *yd) {
  (void)k;
  (void)t;
  (void)y;
  yd[0] = c->q0[0];
  return 0;
}
static int dip_roots(const sr_step_ctx *c, int k, double t, const double *y, double *g) {
  (void)k;
  (void)t;
  double delta = ((const double *)c->params)[0];
  g[0] = y[0] - 1.0;
  g[1] = (y[0] - 0.5) * (y[0] - 0.5) - delta;
  g[2] = 2.0 * (y[0] - 0.5) * c->q0[0];
  return 0;
}
static int dip_finish(sr_step_ctx *c, int k, int fail, double t, const double *y, double *q1,
                      double *out, double *mg) {
  (void)k;
  (void)fail;
  (void)y;
  (void)mg;
  q1[0] = c->q0[0];
  out[0] = t;
  return 0;
}

static const sr_model_def dip = {
    .name = "dip",
    .nq = 1,
    .nu = 1,
    .ny = 1,
    .nout = 1,
    .ncon = 1,
    .nphases = 1,
    .state_names = sn,
    .control_names = un,
    .output_names = on,
    .margin_names = mn,
    .margin_codes = mc,
    .phases = {{.nevents = 3,
                .events = {{SR_EV_END, +1, 0, 0}, {SR_EV_PATH, 0, SR_FAIL_FLIGHT, 0}, {0}}}},
    .params_size = sizeof(double),
    .init_params = dip_init,
    .check_state = ok_state,
    .check_control = ok_control,
    .begin = dip_begin,
    .finish = dip_finish,
    .rhs = dip_rhs,
    .roots = dip_roots};

int main(void) {
  const double deltas[] = {0.01, 0.2, 1e-6, -0.01, -0.3};
  for (int i = 0; i < 5; ++i) {
    double d = deltas[i];
    sr_model *m = NULL;
    sr_work *w = NULL;
    CHECK(sr_model_create_def(&m, &dip, &d, 1, NULL, NULL) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_work_create(m, &w) == SR_OK, "%s", sr_errmsg());
    for (int j = 0; j < 3; ++j) {
      double v = 0.3 + j, u = 0, q1, out, mg;
      int32_t f;
      CHECK(sr_step(m, w, &v, &u, &q1, &out, &mg, &f) == SR_OK, "%s", sr_errmsg());
      double want = fmin(-d, 0.25 - d);
      CHECK(fabs(mg - want) < 1e-10, "delta %g: margin %.17g, want %.17g", d, mg, want);
      CHECK((f == SR_FAIL_FLIGHT) == (d > 0), "delta %g: failure %s", d, sr_failure_name(f));
      CHECK(fabs(out - 1.0 / v) < 1e-10, "phase time %.17g", out);
    }
    sr_work_free(w);
    sr_model_free(m);
  }

  /* The IP at the leg-compression limit (theta0 -> 1, where theta'^2 = cos theta at
   * mid-stance) with steps of 1e-7: the compression and its rate stay 0.0 in floating point
   * past their roots, and CVODE refuses to go on from such a root ("root found at and very
   * near t"). The driver restarts there; the step must still end where the energy closed form
   * says (rate^2 / 2 + cos theta conserved in stance, rate+ = rate- cos 2a + p sin 2a). */
  const double cases[][3] = {{0.99999999999999456, 2.0645958318809421e-07, 1.2e-12},
                             {0.99999999999999667, 1.5176143610573157e-07, 1.2e-12},
                             {0.99999999999999456, 1.2064595831880941e-06, 1.2e-12}};
  sr_model *ip = NULL;
  sr_work *w = NULL;
  CHECK(sr_model_create(&ip, "ip", NULL, 0, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  CHECK(sr_work_create(ip, &w) == SR_OK, "%s", sr_errmsg());
  for (int i = 0; i < 3; ++i) {
    double q0 = cases[i][0], u[2] = {cases[i][1], cases[i][2]}, q1, out[8], mg[16];
    int32_t f;
    CHECK(sr_step(ip, w, &q0, u, &q1, out, mg, &f) == SR_OK, "case %d: %s", i, sr_errmsg());
    double a = asin(0.5 * u[0]), rm = sqrt(q0 * q0 + 2.0 * (1.0 - cos(a)));
    double rp = rm * cos(2.0 * a) + u[1] * sin(2.0 * a);
    double want = sqrt(rp * rp - 2.0 * (1.0 - cos(a)));
    CHECK(fabs(q1 - want) < 1e-12, "case %d: q1 %.17g, closed form %.17g", i, q1, want);
  }
  sr_work_free(w);
  sr_model_free(ip);
  DONE();
}
