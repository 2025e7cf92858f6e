/* The engine's structured path (csrc/regions/sr_structpath.c) on the IP, against its closed
 * form (tests/c/closed_forms.h, paper eqs 1, 2, 5) and by hand:
 *  - sre_se_init turns it on for a structured model on path 0 (not on path 1), with a grid of
 *    curves from section state 0 to state_hi;
 *  - sre_se_target adds one curve per distinct target end, once;
 *  - sre_target_rates gives the energy's rate at x on the curves of a and b, NAN for an end
 *    with no curve, and is asked again once the curves change;
 *  - sre_eval_se answers only with a record at hand, counts its answers, and its q1 estimate
 *    and margins are the closed form's and the integrated step map's. */
#include "check.h"
#include "closed_forms.h"
#include "sr_structpath.h"

int main(void) {
  sr_model *m = model_or_exit("ip");
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.state_hi = 1.4;
  double s[3] = {0.3, 0.6, 0.9};
  engine_t E = {
      .m = m, .nu = 2, .o = &o, .N = 3, .s = s, .tol = 1e-9, .ctol = 1e-10, .fixed_c = -1};
  CHECK(!sre_se_init(&E) && E.se_on && E.rec, "%s", sr_errmsg());
  int inc = E.cg.n >= 16 && E.cg.q[0] == 0.0 && E.cg.q[E.cg.n - 1] == o.state_hi;
  for (int k = 1; k < E.cg.n; ++k) inc = inc && E.cg.q[k] > E.cg.q[k - 1];
  CHECK(inc, "grid of %d curves over [0, state_hi]", E.cg.n);

  /* the generic path: off */
  engine_t G = E;
  sr_region_opts og = o;
  og.path = 1;
  G.o = &og;
  G.se_on = 0;
  G.rec = NULL;
  G.cg = G.ct = (sr_curves){0};
  CHECK(!sre_se_init(&G) && !G.se_on && !G.rec && G.cg.n == 0, "path 1");
  /* target ends: one curve each */
  ivset T = {0};
  sr_ivs_push(&T, 0.3, 0.4);
  sr_ivs_push(&T, 0.55, 0.55);
  CHECK(!sre_se_target(&E, &T) && E.ct.n == 3, "%d target curves", E.ct.n);
  CHECK(!sre_se_target(&E, &T) && E.ct.n == 3, "again: %d target curves", E.ct.n);

  worker_t wk = {.E = &E};
  double cache[128];
  wk.cache = cache;
  cache[0] = NAN;
  double Ra, Rb, x = -0.35;
  sre_target_rates(&wk, 0.3, 0.4, x, &Ra, &Rb);
  CHECK(fabs(Ra - ip_rate_at(0.3, x)) < 1e-9 && fabs(Rb - ip_rate_at(0.4, x)) < 1e-9,
        "rates %.12g %.12g vs %.12g %.12g", Ra, Rb, ip_rate_at(0.3, x), ip_rate_at(0.4, x));
  sre_target_rates(&wk, 0.55, 0.7, x, &Ra, &Rb);
  CHECK(fabs(Ra - ip_rate_at(0.55, x)) < 1e-9 && isnan(Rb), "no curve at 0.7: %g", Rb);
  ivset T2 = {0};
  sr_ivs_push(&T2, 0.55, 0.7);
  CHECK(!sre_se_target(&E, &T2) && E.ct.n == 4, "%d curves", E.ct.n);
  sre_target_rates(&wk, 0.55, 0.7, x, &Ra, &Rb);
  CHECK(fabs(Rb - ip_rate_at(0.7, x)) < 1e-9, "the new curve at 0.7: %g", Rb);

  /* structured evaluations at grid state 1, recorded up to step length 1.2 */
  sr_se_out so;
  CHECK(sre_eval_se(&wk, s[1], 0.5, 0.1, 1, &so) == 1, "no record at hand: no answer");
  sr_work *w;
  CHECK(!sr_work_create(m, &w), "%s", sr_errmsg());
  double uf[2] = {1.2, 0.0};
  CHECK(!sr_se_record(m, w, s[1], uf, &E.rec[1]), "%s", sr_errmsg());
  wk.cur = &E.rec[1];
  double wq = 0.0, wm = 0.0;
  int n = 0;
  for (int t = 0; t < 50; ++t) {
    double x0 = 0.1 + 1.0 * urand(), p = 0.3 * urand(), q1, mg[SR_MAX_CON];
    int32_t f;
    if (sre_eval_se(&wk, s[1], x0, p, 1, &so) != 0 || !so.landed) continue;
    ++n;
    double th1 = ip_theta1(s[1], x0, p);
    if (!isnan(th1)) wq = fmax(wq, fabs(so.q1 - th1));
    double u[2] = {x0, p};
    CHECK(!sr_step(m, w, &s[1], u, &q1, NULL, mg, &f), "%s", sr_errmsg());
    for (int k = 0; k < m->def->ncon; ++k)
      if (!m->def->margin_landing[k]) wm = fmax(wm, fabs(so.mg[k] - mg[k]));
  }
  CHECK(n > 25 && wk.se_evals == n, "%d landed answers, %ld counted", n, wk.se_evals);
  CHECK(wq < 1e-8, "q1 estimate off eq. 5 by %.3g", wq);
  CHECK(wm < 1e-8, "margins off sr_step's by %.3g", wm);

  sr_work_free(w);
  sr_ivs_free(&T);
  sr_ivs_free(&T2);
  sre_se_free(&E);
  CHECK(E.rec == NULL && E.cg.n == 0 && E.ct.n == 0, "freed");
  sr_model_free(m);
  DONE();
}
