/* The structured path's primitives (csrc/step/sr_struct.c) on the IP, against its closed form
 * (tests/c/closed_forms.h, paper eqs 1, 2, 5) and the integrated step map:
 *  - the backward curves: one per section state (no duplicates), found by exact state, and
 *    their rate at stance angle x is the energy's sqrt(q^2 + 2 - 2 cos x);
 *  - a step from a recorded phase 0: the post-impact state is (-alpha, rate_plus(eq. 1)), the
 *    q1 estimate from the grid of curves is eq. 5's theta1 (exact for the IP: q1^2 is linear in
 *    rate^2), the margins (but the landing's) and the failure code are sr_step's (away from
 *    the constraints' boundaries), and the memo of phase 0's end gives the same bits as none. */
#include "check.h"
#include "closed_forms.h"
#include "sr_struct.h"

#define NQ 17

int main(void) {
  sr_model *m = model_or_exit("ip");
  const sr_model_def *d = m->def;
  sr_work *w, *w2;
  CHECK(!sr_work_create(m, &w) && !sr_work_create(m, &w2), "%s", sr_errmsg());

  /* the grid of curves: section states 0 .. 1.6 */
  sr_curves G = {0};
  for (int k = 0; k < NQ; ++k)
    CHECK(!sr_curves_add(&G, m, w, 1.6 * k / (NQ - 1.0)), "curve %d: %s", k, sr_errmsg());
  CHECK(G.n == NQ, "%d curves", G.n);
  CHECK(!sr_curves_add(&G, m, w, 0.8) && G.n == NQ, "a curve added twice: %d curves", G.n);
  CHECK(sr_curves_find(&G, 0.8) == &G.rec[8] && sr_curves_find(&G, 0.8 + 1e-12) == NULL,
        "found by exact state only");

  /* rates on the curves: the energy */
  double worst = 0.0;
  for (int k = 0; k < NQ; ++k)
    for (int t = 0; t < 40; ++t) {
      double x = -0.02 - 1.3 * urand(), r = sr_curve_rate(&G.rec[k], x);
      worst = fmax(worst, fabs(r - ip_rate_at(G.q[k], x)));
    }
  CHECK(worst < 1e-9, "curve rates off the energy by %.3g", worst);
  CHECK(isnan(sr_curve_rate(&G.rec[3], 0.1)), "no rate at x >= 0");

  /* structured steps from recorded phase 0s */
  double cache[NQ + 1];
  cache[0] = NAN;
  int answered = 0, asked = 0, fails_same = 1, landed = 0;
  double wr = 0.0, wa = 0.0, wq = 0.0, wm = 0.0;
  for (int si = 0; si < 3; ++si) {
    double s = 0.3 + 0.35 * si, uf[2] = {1.25, 0.0};
    sr_rec rec = {0};
    CHECK(!sr_se_record(m, w, s, uf, &rec), "record at %g: %s", s, sr_errmsg());
    sr_se_memo memo = {0};
    for (int t = 0; t < 60; ++t) {
      double u[2] = {0.05 + 1.15 * urand(), 0.4 * urand()};
      sr_se_out o, o2, o3;
      ++asked;
      int st = sr_se_step(m, &rec, s, u, &G, cache, &memo, 1, &o);
      if (st != 0) continue;
      ++answered;
      CHECK(!sr_se_step(m, &rec, s, u, &G, cache, &memo, 1, &o2) &&
                !sr_se_step(m, &rec, s, u, &G, cache, NULL, 1, &o3),
            "again");
      CHECK(!memcmp(&o.q1, &o2.q1, sizeof o.q1) && !memcmp(&o.q1, &o3.q1, sizeof o.q1) &&
                !memcmp(o.mg, o3.mg, sizeof(double) * d->ncon),
            "the memo changes the answer at s %g u (%g, %g)", s, u[0], u[1]);
      double q1, mg[SR_MAX_CON];
      int32_t f;
      CHECK(!sr_step(m, w2, &s, u, &q1, NULL, mg, &f), "%s", sr_errmsg());
      double near = INFINITY;
      for (int k = 0; k < d->ncon; ++k) near = fmin(near, fabs(mg[k]));
      if (near > 1e-6 && o.failure != f) {
        fails_same = 0;
        fprintf(stderr, "s %g u (%g, %g): failure %d, sr_step %d\n", s, u[0], u[1], o.failure, f);
      }
      if (o.landed) {
        ++landed;
        for (int k = 0; k < d->ncon; ++k) /* margins other than the landing's: sr_step's */
          if (!d->margin_landing[k]) wm = fmax(wm, fabs(o.mg[k] - mg[k]));
        wa = fmax(wa, fabs(o.config + ip_alpha(u[0])));
        wr = fmax(wr, fabs(o.rate - ip_rate_plus(s, u[0], u[1])));
        double th1 = ip_theta1(s, u[0], u[1]);
        if (!isnan(th1) && th1 < 1.6) wq = fmax(wq, fabs(o.q1 - th1));
      }
    }
    sr_rec_free(&rec);
  }
  CHECK(answered > asked / 2 && landed > answered / 2, "answered %d, landed %d of %d", answered,
        landed, asked);
  CHECK(fails_same, "failure codes differ from sr_step's");
  CHECK(wa < 1e-12, "post-impact angle off -alpha by %.3g", wa);
  CHECK(wr < 1e-9, "post-impact rate off eq. 1 by %.3g", wr);
  CHECK(wq < 1e-8, "q1 estimate off eq. 5 by %.3g", wq);
  CHECK(wm < 1e-8, "margins off sr_step's by %.3g", wm);

  /* the record ends where the far step length ends phase 0: beyond it, no answer */
  sr_rec rec = {0};
  double uf[2] = {0.6, 0.0}, u[2] = {0.9, 0.1};
  sr_se_out o;
  CHECK(!sr_se_record(m, w, 0.5, uf, &rec), "%s", sr_errmsg());
  CHECK(sr_se_step(m, &rec, 0.5, u, &G, cache, NULL, 1, &o) == 1, "beyond the record");
  sr_rec_free(&rec);

  sr_curves_free(&G);
  sr_work_free(w);
  sr_work_free(w2);
  sr_model_free(m);
  DONE();
}
