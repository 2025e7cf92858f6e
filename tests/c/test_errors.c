/* Every refused input gets SR_EINVAL and a message naming the parameter and its range. */
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "stepreach.h"

int main(void) {
  sr_model *m = NULL;
  sr_limits lim;
  sr_tolerances tol;
  REFUSED(sr_model_create(&m, "nope", NULL, 0, NULL, NULL), "unknown model");
  /* the registry: every name it lists creates a model, the list ends with NULL, and the
   * message for an unknown name lists them all */
  size_t nmodels = 0;
  for (const char *k; (k = sr_model_name_at(nmodels)) != NULL; ++nmodels) {
    char quoted[80];
    snprintf(quoted, sizeof quoted, "\"%s\"", k);
    REFUSED(sr_model_create(&m, "nope", NULL, 0, NULL, NULL), quoted);
    int st = sr_model_create(&m, k, NULL, 0, NULL, NULL);
    CHECK(st == SR_OK && m != NULL, "registered model '%s' -> %d (%s)", k, st, sr_errmsg());
    sr_model_info info;
    CHECK(sr_model_info_get(m, &info) == SR_OK && strcmp(info.name, k) == 0,
          "model '%s' calls itself '%s'", k, info.name);
    sr_model_free(m);
    m = NULL;
  }
  const char *want[] = {"ip", "lip", "legmass"};
  for (int i = 0; i < 3; ++i) {
    int found = 0;
    for (size_t j = 0; j < nmodels; ++j) found |= strcmp(sr_model_name_at(j), want[i]) == 0;
    CHECK(found, "model '%s' is not registered", want[i]);
  }
  CHECK(sr_model_name_at((size_t)-1) == NULL, "sr_model_name_at(SIZE_MAX) is not NULL");
  REFUSED(sr_model_create(&m, NULL, NULL, 0, NULL, NULL), "name");
  REFUSED(sr_model_create(NULL, "ip", NULL, 0, NULL, NULL), "out");
  double one = 1.0;
  REFUSED(sr_model_create(&m, "ip", &one, 1, NULL, NULL), "no parameters");

  const double bad_pmax[] = {-1.0, NAN, -INFINITY};
  for (int i = 0; i < 3; ++i) {
    sr_limits_default(&lim);
    lim.p_max = bad_pmax[i];
    REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "p_max");
  }
  const double bad_tmin[] = {-0.1, NAN, INFINITY};
  for (int i = 0; i < 3; ++i) {
    sr_limits_default(&lim);
    lim.t_min = bad_tmin[i];
    REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "t_min");
  }
  sr_limits_default(&lim);
  lim.x_min = -0.1;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "x_min");
  sr_limits_default(&lim);
  lim.x_max = 2.5;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "x_max");
  sr_limits_default(&lim);
  lim.x_max = 0.0;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "x_max");
  sr_limits_default(&lim);
  lim.x_min = 1.0;
  lim.x_max = 0.5;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, &lim, NULL), "x_min must be < x_max");

  const double bad_tol[] = {0.0, -1e-9, NAN, 1e-20, 1.0};
  for (int i = 0; i < 5; ++i) {
    sr_tolerances_default(&tol);
    tol.rtol = bad_tol[i];
    REFUSED(sr_model_create(&m, "ip", NULL, 0, NULL, &tol), "rtol");
    sr_tolerances_default(&tol);
    tol.atol = bad_tol[i];
    REFUSED(sr_model_create(&m, "ip", NULL, 0, NULL, &tol), "atol");
  }
  sr_tolerances_default(&tol);
  tol.max_steps = 0;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, NULL, &tol), "max_steps");
  sr_tolerances_default(&tol);
  tol.horizon = -1;
  REFUSED(sr_model_create(&m, "ip", NULL, 0, NULL, &tol), "horizon");
  CHECK(m == NULL, "no model on error");

  CHECK(sr_model_create(&m, "ip", NULL, 0, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  sr_work *w = NULL;
  CHECK(sr_work_create(m, &w) == SR_OK, "%s", sr_errmsg());
  double q1, u[2] = {0.5, 0.1};
  int32_t f;
  const double bad_theta[] = {NAN, INFINITY, -INFINITY, -0.1, 11.0, 1e-310};
  for (int i = 0; i < 6; ++i)
    REFUSED(sr_step(m, w, &bad_theta[i], u, &q1, NULL, NULL, &f), "theta0");
  double th = 0.3;
  const double bad_x[] = {0.0, 2.0, -0.5, 3.0, NAN, INFINITY, 1e-300, 9e-311};
  for (int i = 0; i < 8; ++i) {
    double uu[2] = {bad_x[i], 0.1};
    REFUSED(sr_step(m, w, &th, uu, &q1, NULL, NULL, &f), "x_st");
  }
  const double bad_p[] = {NAN, INFINITY, -INFINITY, 1e6};
  for (int i = 0; i < 4; ++i) {
    double uu[2] = {0.5, bad_p[i]};
    REFUSED(sr_step(m, w, &th, uu, &q1, NULL, NULL, &f), "p must");
  }
  REFUSED(sr_step(m, NULL, &th, u, &q1, NULL, NULL, &f), "work");
  REFUSED(sr_step(NULL, w, &th, u, &q1, NULL, NULL, &f), "model");
  REFUSED(sr_step(m, w, NULL, u, &q1, NULL, NULL, &f), "q0");
  REFUSED(sr_step_batch(m, 0, &th, u, 1, &q1, NULL, NULL, &f), "empty");
  REFUSED(sr_step_batch(m, 1, &th, u, 0, &q1, NULL, NULL, &f), "threads");
  REFUSED(sr_step_batch(m, 1, &th, u, 1000, &q1, NULL, NULL, &f), "threads");
  REFUSED(sr_step_batch(m, 1, NULL, u, 1, &q1, NULL, NULL, &f), "q0");
  /* an error inside a batch names the index */
  double qs[3] = {0.3, -1.0, 0.3}, us[6] = {0.5, 0.1, 0.5, 0.1, 0.5, 0.1}, r[3];
  int32_t fs[3];
  REFUSED(sr_step_batch(m, 3, qs, us, 2, r, NULL, NULL, fs), "at index 1");
  double lo[2], hi[2];
  REFUSED(sr_control_bounds(m, w, &bad_theta[0], lo, hi), "theta0");
  REFUSED(sr_control_bounds_batch(m, 0, &th, 1, lo, hi), "empty");
  /* work of another model (different tolerances) */
  sr_model *m2 = NULL;
  sr_tolerances_default(&tol);
  tol.rtol = 1e-8;
  CHECK(sr_model_create(&m2, "ip", NULL, 0, NULL, &tol) == SR_OK, "%s", sr_errmsg());
  REFUSED(sr_step(m2, w, &th, u, &q1, NULL, NULL, &f), "different model");
  /* valid zero rate: a stall, not an error, all outputs finite */
  double zero = 0.0, out[4], mg[9];
  CHECK(sr_step(m, w, &zero, u, &q1, out, mg, &f) == SR_OK && f == SR_FAIL_STALL, "stall: %d %s", f,
        sr_errmsg());
  CHECK(isfinite(q1) && isfinite(out[0]), "stall outputs finite");
  CHECK(strcmp(sr_failure_name(SR_FAIL_FLIGHT), "flight") == 0 &&
            strcmp(sr_failure_name(99), "unknown") == 0,
        "failure names");
  sr_model_free(m2);
  sr_work_free(w);
  sr_model_free(m);

  /* the LIP and the IP with leg mass: parameters, states and controls */
  REFUSED(sr_model_create(&m, "lip", &one, 1, NULL, NULL), "no parameters");
  const struct {
    double v[7];
    size_t n;
    const char *word;
  } badp[] = {{{-0.1}, 1, "mass_ratio"},
              {{NAN}, 1, "mass_ratio"},
              {{0.2, 1.5}, 2, "b"},
              {{0.2, 0.5, -1}, 3, "gyration"},
              {{0.2, 0.5, 0.3, 0.5}, 4, "law"},
              {{0.2, 0.5, 0.3, 1, 2.0}, 5, "lead"},
              {{0.2, 0.5, 0.3, 1, 0.5, 0.0}, 6, "tau_max"},
              {{10, 1, 1, 1, 1}, 5, "lead"},
              {{0, 0, 0, 0, 0, 1, 7}, 7, "at most 6"}};
  for (size_t i = 0; i < sizeof badp / sizeof badp[0]; ++i)
    REFUSED(sr_model_create(&m, "legmass", badp[i].v, badp[i].n, NULL, NULL), badp[i].word);
  CHECK(sr_model_create(&m, "lip", NULL, 0, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  CHECK(sr_work_create(m, &w) == SR_OK, "%s", sr_errmsg());
  double v = 0.5, uX[2] = {0.5, 0.0}, uT[2] = {2.5, 0.5}, vneg = -0.1, uok[2] = {0.6, 0.7};
  REFUSED(sr_step(m, w, &v, uX, &q1, NULL, NULL, &f), "T");
  REFUSED(sr_step(m, w, &v, uT, &q1, NULL, NULL, &f), "X");
  REFUSED(sr_step(m, w, &vneg, uok, &q1, NULL, NULL, &f), "v0");
  double yy[2] = {0.0, 0.5}, pv[16];
  REFUSED(sr_model_probe(m, &v, uok, 0, yy, pv), "no probe");
  size_t cnt = 0;
  REFUSED(sr_step_trajectory(m, w, &v, uok, 4, NULL, NULL, NULL, &cnt), "NULL");
  double tt[2], ty[4];
  int32_t tp[2];
  CHECK(sr_step_trajectory(m, w, &v, uok, 2, tt, tp, ty, &cnt) == SR_OK && cnt > 2,
        "a trajectory longer than the buffer reports its length: %zu", cnt);
  sr_work_free(w);
  sr_model_free(m);
  const double lp[2] = {0.3, 0.5};
  CHECK(sr_model_create(&m, "legmass", lp, 2, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  REFUSED(sr_model_probe(m, &v, uok, 2, yy, pv), "phase");
  yy[1] = NAN;
  REFUSED(sr_model_probe(m, &v, uok, 0, yy, pv), "y[1]");
  sr_model_free(m);
  DONE();
}
