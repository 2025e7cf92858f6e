/* The region engine through the C API on a tiny problem: C_1 against the closed-form value
 * (0.8204233481691572 for target 0.3, computed by stepreach.analytic_regions from eq. 5-6),
 * nesting, the kernel, refused options, and the controls query. Small so that it also runs
 * under valgrind and the sanitizers. */
#include <string.h>

#include "check.h"
#include "stepreach.h"

int main(void) {
  sr_model *m = paper_ip_or_exit();
  sr_region_opts o = opts_with(8, 3);
  o.scan[0] = o.scan[1] = 10;
  o.threads = 2;
  o.kernel_max_steps = 3;
  double target[2] = {0.3, 0.3};
  sr_regions *r = NULL;
  CHECK(sr_regions_compute(m, target, 1, &o, NULL, &r) == SR_OK, "%s", sr_errmsg());
  if (r) {
    int ns = 0, conv[3];
    CHECK(sr_regions_steps(r, &ns) == SR_OK && ns >= 2, "steps %d", ns);
    const double *c1, *c2, *kv;
    size_t n1, n2, nk;
    int kit;
    CHECK(sr_regions_C(r, 1, &c1, &n1) == SR_OK && n1 == 1, "C_1");
    CHECK(sr_regions_C(r, 2, &c2, &n2) == SR_OK && n2 == 1, "C_2");
    if (n1 == 1 && n2 == 1) {
      printf("C_1 = [%.12f, %.12f], C_2 = [%.3g, %.12f]\n", c1[0], c1[1], c2[0], c2[1]);
      CHECK(fabs(c1[1] - 0.8204233481691572) < 1e-7, "C_1 upper %.12f", c1[1]);
      CHECK(fabs(c1[0] - 0.1658312395177699) < 1e-7, "C_1 lower %.12f", c1[0]);
      CHECK(c2[0] <= c1[0] && c2[1] >= c1[1], "nesting");
    }
    CHECK(sr_regions_converged(r, conv) == SR_OK && conv[0] == 2, "C converged at %d", conv[0]);
    CHECK(sr_regions_kernel(r, &kv, &nk, &kit) == SR_OK && nk == 1 && kv[1] >= c2[1] - 1e-9,
          "kernel contains C_inf");
    const double *iv;
    size_t ni;
    CHECK(sr_regions_extended(r, 1, 0, 3, &iv, &ni) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_regions_extended(r, 0, 0, 3, &iv, &ni) == SR_EINVAL, "n = 0 refused");
    CHECK(sr_regions_extended(r, 1, 2, 3, &iv, &ni) == SR_EINVAL, "control 2 refused");
    CHECK(sr_regions_extended(r, 1, 0, 99, &iv, &ni) == SR_EINVAL, "index refused");
    long ev, ep, un;
    CHECK(sr_regions_stats(r, &ev, &ep, &un) == SR_OK && ev > 0 && un == 0, "unconfirmed %ld", un);
    sr_regions_free(r);
  }
  /* controls at two states, then with the step length fixed */
  double states[2] = {0.3, 0.6}, fixed[2] = {0.6, 0.8}, tg[2] = {0.2, 0.5};
  CHECK(sr_controls_compute(m, 2, states, -1, NULL, tg, 1, &o, &r) == SR_OK, "%s", sr_errmsg());
  if (r) {
    const double *iv;
    size_t ni;
    CHECK(sr_regions_extended(r, 1, 0, 1, &iv, &ni) == SR_OK && ni >= 1, "x_st set at 0.6");
    sr_regions_free(r);
  }
  CHECK(sr_controls_compute(m, 2, states, 0, fixed, tg, 1, &o, &r) == SR_OK, "%s", sr_errmsg());
  sr_regions_free(r);
  /* refused options name the parameter and the limit */
  sr_region_opts bad = o;
  bad.grid = 1000000000;
  CHECK(
      sr_regions_compute(m, target, 1, &bad, NULL, &r) == SR_EINVAL && strstr(sr_errmsg(), "grid"),
      "%s", sr_errmsg());
  bad = o;
  bad.max_steps = 10000000;
  CHECK(sr_regions_compute(m, target, 1, &bad, NULL, &r) == SR_EINVAL &&
            strstr(sr_errmsg(), "max_steps"),
        "%s", sr_errmsg());
  bad = o;
  bad.grid = 1000000;
  bad.scan[0] = bad.scan[1] = 100;
  CHECK(sr_regions_compute(m, target, 1, &bad, NULL, &r) == SR_EINVAL &&
            strstr(sr_errmsg(), "memory"),
        "%s", sr_errmsg());
  bad = o;
  bad.tol = 0.0;
  CHECK(sr_regions_compute(m, target, 1, &bad, NULL, &r) == SR_EINVAL && strstr(sr_errmsg(), "tol"),
        "%s", sr_errmsg());
  double badt[2] = {0.5, 0.2};
  CHECK(sr_regions_compute(m, badt, 1, &o, NULL, &r) == SR_EINVAL && strstr(sr_errmsg(), "target"),
        "%s", sr_errmsg());
  CHECK(sr_regions_compute(m, target, 0, &o, NULL, &r) == SR_EINVAL, "empty target");
  sr_progress prog;
  memset(&prog, 0, sizeof prog);
  prog.cancel = 1;
  CHECK(sr_regions_compute(m, target, 1, &o, &prog, &r) == SR_EINTERRUPTED && r == NULL, "cancel");
  sr_model_free(m);
  DONE();
}
