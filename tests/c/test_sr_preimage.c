/* pre(T) as intervals and the kernel's membership test (csrc/regions/sr_preimage.c) on the LIP,
 * against its closed form (tests/c/closed_forms.h, analytic.lip_region_bounds): with step
 * time >= t_min and step length in [0, x_max], the states one step from a target [0, c] (c <=
 * x_max) are [0, c'] with c' = -x_max sinh t_min + sqrt(x_max^2 cosh^2 t_min + c^2).
 *  - On a grid of 9 states, c' for T = [0, 0.2] lies between two grid states: the refined and
 *    probed end of pre(T) u T must be c' to 1e-8, on both paths (the probes scan and project
 *    states of their own between the grid states);
 *  - the kernel's membership of each grid state (but s = 0, at rest) in pre(K), K = [0, 0.7],
 *    is s <= K's c', each member's witness, run again with sr_step, lands in K, and pre(K)
 *    covers K;
 *  - pre(T) between two grid states, neither of them in it, is found by probes (states of
 *    their own) next to T's ends, its ends the closed form's to 1e-8. */
#include "check.h"
#include "closed_forms.h"
#include "engine_fixture.h"
#include "sr_preimage.h"

#define T_MIN 0.3
#define X_MAX 0.8

static sr_model *lip(void) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.t_min = T_MIN;
  lim.x_max = X_MAX;
  return model_with_or_exit("lip", &lim);
}

/* the projection pass over the fixture's grid onto T, into outs */
static int project_all(fixture_t *F, const ivset *T, point_out_t *outs) {
  long ev = 0, ep = 0, un = 0;
  sre_project_args pa = {.T = T, .outs = outs, .need_p = 1};
  sre_pass_t proj = {.state = sre_project_state, .arg = &pa};
  int st = sre_se_target(&F->E, T);
  return st ? st : sre_run_grid(&F->E, &proj, &ev, &ep, &un);
}

/* pre(T) u T for T = [0, c] on the fixture's grid: one interval [0, c'] to 1e-8 */
static void check_pre(fixture_t *F, double c, const char *what) {
  ivset T = {0}, pre = {0}, U = {0};
  sr_ivs_push(&T, 0.0, c);
  point_out_t *outs = calloc(F->E.N, sizeof *outs);
  CHECK(!project_all(F, &T, outs), "%s", sr_errmsg());
  CHECK(!sre_pre_intervals(&F->E, &F->wk, &T, outs, 1, NULL, &pre), "%s: %s", what, F->wk.msg);
  CHECK(!sr_ivs_union(&T, &pre, &U), "union");
  sr_ivs_join_close(&U, F->E.tol);
  double want = lip_c_next(c, T_MIN, X_MAX);
  CHECK(U.n == 1 && fabs(U.v[0].lo) < 1e-12 && fabs(U.v[0].hi - want) < 1e-8,
        "%s: pre u T = [%.12g, %.12g] (%d pieces), closed form [0, %.12g]", what,
        U.n ? U.v[0].lo : NAN, U.n ? U.v[0].hi : NAN, U.n, want);
  for (size_t i = 0; i < F->E.N; ++i) sre_po_free(&outs[i]);
  free(outs);
  sr_ivs_free(&T);
  sr_ivs_free(&pre);
  sr_ivs_free(&U);
}

int main(void) {
  sr_model *m = lip();
  sr_work *w2;
  CHECK(!sr_work_create(m, &w2), "%s", sr_errmsg());
  for (int path = 0; path < 2; ++path) {
    fixture_t F;
    CHECK(!fixture_open_path(&F, m, path, 9, 0.0, 1.2, 15, 15, 1e-9), "%s", sr_errmsg());
    CHECK(F.E.se_on == !path, "path %d", path);
    double c1 = lip_c_next(0.2, T_MIN, X_MAX);
    CHECK(c1 > F.s[4] + 0.01 && c1 < F.s[5] - 0.01, "c' = %g between grid states", c1);
    check_pre(&F, 0.2, path ? "generic" : "structured");

    /* the kernel's membership test: K = [0, 0.7], members s <= c'(0.7) */
    ivset K = {0};
    sr_ivs_push(&K, 0.0, 0.7);
    double ck = lip_c_next(0.7, T_MIN, X_MAX);
    point_out_t *outs = calloc(F.E.N, sizeof *outs);
    CHECK(!sre_se_target(&F.E, &K), "%s", sr_errmsg());
    int right = 1, conf = 1;
    for (size_t i = 0; i < F.E.N; ++i) {
      fixture_at(&F, i);
      outs[i].wit.ok = 0;
      CHECK(!sre_kernel_point(&F.wk, i, &K, &outs[i]), "%s", F.wk.msg);
      int member = outs[i].X[0].n > 0;
      /* (at rest, s = 0, the LIP takes no step: 0 is in the closed form's sets as a limit) */
      if (F.s[i] > 0.0 && member != (F.s[i] <= ck))
        fprintf(stderr, "state %g: member %d\n", F.s[i], member), right = 0;
      if (member) {
        double q1, mg[SR_MAX_CON], s = F.s[i];
        int32_t f;
        CHECK(!sr_step(m, w2, &s, outs[i].wit.u, &q1, NULL, mg, &f), "%s", sr_errmsg());
        conf = conf && f == SR_FAIL_NONE && q1 >= -1e-9 && q1 <= 0.7 + 1e-9;
      }
    }
    CHECK(right, "%s: kernel membership is s <= %.6g", path ? "generic" : "structured", ck);
    CHECK(conf, "the members' witnesses land in K");
    /* and pre(K) for the kernel (not joined with K): it covers K */
    ivset pre = {0};
    fixture_at(&F, F.E.N);
    CHECK(!sre_pre_intervals(&F.E, &F.wk, &K, outs, 0, NULL, &pre), "%s", F.wk.msg);
    CHECK(sr_ivs_covers(&pre, 0.0, 0.7, 1e-9), "pre(K) covers K (%d pieces)", pre.n);
    for (size_t i = 0; i < F.E.N; ++i) sre_po_free(&outs[i]);
    free(outs);
    sr_ivs_free(&pre);
    sr_ivs_free(&K);
    fixture_close(&F);

    /* between two grid states, neither in it: T = [1, 1.01] on the grid {0.5, 1.1}. The
     * fastest landing from v0 is sqrt(v0^2 + x_max^2) (the foot at x_max as the hip gets
     * there), so pre(T) starts at sqrt(1 - x_max^2) = 0.6, and ends at c'(1.01): found by the
     * probes next to T's ends */
    CHECK(!fixture_open_path(&F, m, path, 2, 0.5, 1.1, 15, 15, 1e-9), "%s", sr_errmsg());
    ivset T = {0}, pre2 = {0}, U = {0};
    sr_ivs_push(&T, 1.0, 1.01);
    double lo = sqrt(1.0 - X_MAX * X_MAX), hi = lip_c_next(1.01, T_MIN, X_MAX);
    CHECK(lo > 0.5 && hi < 1.1, "pre(T) = [%g, %g] misses the grid states", lo, hi);
    point_out_t *o2 = calloc(F.E.N, sizeof *o2);
    CHECK(!project_all(&F, &T, o2), "%s", sr_errmsg());
    CHECK(o2[0].X[0].n == 0 && o2[1].X[0].n == 0, "the grid states are not in pre(T)");
    CHECK(!sre_pre_intervals(&F.E, &F.wk, &T, o2, 1, NULL, &pre2), "%s", F.wk.msg);
    CHECK(!sr_ivs_union(&T, &pre2, &U), "union");
    sr_ivs_join_close(&U, F.E.tol);
    CHECK(U.n == 1 && fabs(U.v[0].lo - lo) < 1e-8 && fabs(U.v[0].hi - hi) < 1e-8,
          "%s: pre u T = [%.12g, %.12g] (%d pieces), closed form [%.12g, %.12g]",
          path ? "generic" : "structured", U.n ? U.v[0].lo : NAN, U.n ? U.v[0].hi : NAN, U.n, lo,
          hi);
    for (size_t i = 0; i < F.E.N; ++i) sre_po_free(&o2[i]);
    free(o2);
    sr_ivs_free(&T);
    sr_ivs_free(&pre2);
    sr_ivs_free(&U);
    fixture_close(&F);
  }
  sr_work_free(w2);
  sr_model_free(m);
  DONE();
}
