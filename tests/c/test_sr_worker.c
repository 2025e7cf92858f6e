/* A worker's own bookkeeping (csrc/regions/sr_worker.c; its kept step maps are
 * test_kept_maps'), by hand and on the IP against its closed form (tests/c/closed_forms.h):
 *  - sre_fail keeps the first error and its message, sre_decided counts ends and unconfirmed
 *    ones, sre_prof_add sums breakdowns;
 *  - sre_eval_step answers from the grid state's record when one is at hand (counted in
 *    se_evals, no step map) and integrates the step otherwise (counted in evals); both land
 *    where eq. 5 says. */
#include "check.h"
#include "closed_forms.h"
#include "engine_fixture.h"

int main(void) {
  sr_model *m = model_or_exit("ip");
  worker_t wk = {0};
  sr_set_error(SR_EINVAL, "first");
  CHECK(sre_fail(&wk, SR_EINVAL) == SR_EINVAL, "returns the code");
  sr_set_error(SR_ENOMEM, "second");
  CHECK(sre_fail(&wk, SR_ENOMEM) == SR_ENOMEM, "returns the code");
  CHECK(wk.status == SR_EINVAL && !strcmp(wk.msg, "first"), "the first error stays: %d '%s'",
        wk.status, wk.msg);
  sre_decided(&wk, 1);
  sre_decided(&wk, 0);
  sre_decided(&wk, 1);
  CHECK(wk.endpoints == 3 && wk.unconfirmed == 1, "%ld ends, %ld unconfirmed", wk.endpoints,
        wk.unconfirmed);
  sre_prof_t a = {.maps = {1, 2}, .secs = {0.5}, .runs = {3, 4}, .run_maps = {5, 6}}, b = a;
  sre_prof_add(&a, &b);
  CHECK(
      a.maps[0] == 2 && a.maps[1] == 4 && a.secs[0] == 1.0 && a.runs[1] == 8 && a.run_maps[0] == 10,
      "sums");

  fixture_t F;
  CHECK(!fixture_open(&F, m, NULL, 2, 0.5, 0.6, 5, 5, 1e-9), "%s", sr_errmsg());
  CHECK(F.E.se_on, "structured");
  double mg[SR_MAX_CON], q1;
  int32_t f;
  fixture_at(&F, 0);
  long ev = F.wk.evals, se = F.wk.se_evals;
  CHECK(!sre_eval_step(&F.wk, SRE_PK_OTHER, F.s[0], 0.6, 0.1, &q1, mg, &f), "%s", sr_errmsg());
  CHECK(F.wk.evals == ev && F.wk.se_evals == se + 1, "from the record: %ld maps, %ld se",
        F.wk.evals - ev, F.wk.se_evals - se);
  CHECK(fabs(q1 - ip_theta1(F.s[0], 0.6, 0.1)) < 1e-8, "q1 %.12g vs %.12g", q1,
        ip_theta1(F.s[0], 0.6, 0.1));
  F.wk.cur = NULL; /* no record: integrated */
  CHECK(!sre_eval_step(&F.wk, SRE_PK_OTHER, F.s[0], 0.6, 0.1, &q1, mg, &f), "%s", sr_errmsg());
  CHECK(F.wk.evals == ev + 1 && F.wk.se_evals == se + 1, "integrated: %ld maps", F.wk.evals - ev);
  CHECK(f == SR_FAIL_NONE && fabs(q1 - ip_theta1(F.s[0], 0.6, 0.1)) < 1e-9, "q1 %.12g", q1);
  fixture_close(&F);
  sr_model_free(m);
  DONE();
}
