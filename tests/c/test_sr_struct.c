/* The structured path's primitives (csrc/step/sr_struct.c) on the IP, against its closed form
 * (tests/c/closed_forms.h, paper eqs 1, 2, 5) and the integrated step map:
 *  - the backward curves: one per section state (no duplicates), found by exact state, and
 *    their rate at stance angle x is the energy's sqrt(q^2 + 2 - 2 cos x);
 *  - a step from a recorded phase 0: the post-impact state is (-alpha, rate_plus(eq. 1)), the
 *    q1 estimate from the grid of curves is eq. 5's theta1 (exact for the IP: q1^2 is linear in
 *    rate^2), the margins (but the landing's) and the failure code are sr_step's (away from
 *    the constraints' boundaries), and the memo of phase 0's end gives the same bits as none;
 *  - a full step map with phase 0 from the record (sr_se_full) is sr_step's within 1e-12, and
 *    sr_step's itself where the record cannot answer or the structure is not proven;
 *  - the built-in models' END function alone (end_root) is roots()' g[0] of phase 0. */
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
                !memcmp(o.mg, o3.mg, sizeof(double) * d->ncon) &&
                !memcmp(o2.mg, o3.mg, sizeof(double) * d->ncon),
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

  /* full step maps with phase 0 from the record: sr_step's within 1e-12 (the same CVODE steps,
   * the END root located on the polynomial), the same failure codes; an answer the record
   * cannot give (beyond it, another state, an unproven structure) is sr_step's, bitwise */
  double fq = 0.0, fm = 0.0;
  int fsame = 1, exact = 1, nfull = 0;
  for (int si = 0; si < 3; ++si) {
    double s = 0.3 + 0.35 * si, uf2[2] = {1.25, 0.0};
    sr_rec r2 = {0};
    sr_se_memo memo = {0};
    CHECK(!sr_se_record(m, w, s, uf2, &r2), "record at %g: %s", s, sr_errmsg());
    for (int t = 0; t < 60; ++t) {
      double v[2] = {0.05 + 1.25 * urand(), 0.4 * urand()};
      double qa, qb, ma[SR_MAX_CON], mb[SR_MAX_CON];
      int32_t fa, fb;
      CHECK(!sr_se_full(m, w, &r2, s, v, &memo, &qa, ma, &fa), "%s", sr_errmsg());
      CHECK(!sr_step(m, w2, &s, v, &qb, NULL, mb, &fb), "%s", sr_errmsg());
      ++nfull;
      fsame = fsame && fa == fb;
      fq = fmax(fq, fabs(qa - qb));
      for (int k = 0; k < d->ncon; ++k) fm = fmax(fm, fabs(ma[k] - mb[k]));
      double u2[2] = {1.3 + 0.6 * urand(), v[1]}; /* beyond the record */
      CHECK(!sr_se_full(m, w, &r2, s, u2, &memo, &qa, ma, &fa), "%s", sr_errmsg());
      CHECK(!sr_step(m, w2, &s, u2, &qb, NULL, mb, &fb), "%s", sr_errmsg());
      exact = exact && !memcmp(&qa, &qb, sizeof qa) && fa == fb &&
              !memcmp(ma, mb, sizeof(double) * d->ncon);
    }
    /* the record is read: one of state s taken for state s2 gives the step from s */
    double s2 = s + 0.2, v[2] = {0.5, 0.1}, qa, qb, qc, ma[SR_MAX_CON];
    int32_t fa;
    r2.q0 = s2;
    CHECK(!sr_se_full(m, w, &r2, s2, v, NULL, &qa, ma, &fa), "%s", sr_errmsg());
    CHECK(!sr_step(m, w2, &s, v, &qb, NULL, ma, &fa) && !sr_step(m, w2, &s2, v, &qc, NULL, ma, &fa),
          "%s", sr_errmsg());
    CHECK(fabs(qa - qb) < 1e-12 && fabs(qa - qc) > 1e-3,
          "phase 0 not from the record: %.17g "
          "(from %g: %.17g, from %g: %.17g)",
          qa, s, qb, s2, qc);
    /* for another state than the record's, or a model whose structure is not proven: sr_step */
    CHECK(!sr_se_full(m, w, &r2, s, v, NULL, &qa, ma, &fa) && !memcmp(&qa, &qb, sizeof qa),
          "another state");
    sr_model_def d2 = *d;
    d2.phase0_proven = 0;
    sr_model *m2;
    CHECK(!sr_model_create_def(&m2, &d2, m->params, 0, &m->lim, &m->tol), "%s", sr_errmsg());
    sr_work *w3;
    CHECK(!sr_work_create(m2, &w3), "%s", sr_errmsg());
    r2.q0 = s;
    r2.m = m2;
    CHECK(!sr_se_full(m2, w3, &r2, s, v, NULL, &qa, ma, &fa) && !memcmp(&qa, &qb, sizeof qa),
          "a structure not proven");
    sr_work_free(w3);
    sr_model_free(m2);
    sr_rec_free(&r2);
  }
  fprintf(stderr, "full maps from records: q1 within %.3g, margins within %.3g\n", fq, fm);
  CHECK(fsame, "failure codes of full maps from records differ from sr_step's");
  CHECK(fq < 1e-12 && fm < 1e-12, "full maps from records off sr_step's: q1 %.3g, margins %.3g", fq,
        fm);
  CHECK(exact, "a step beyond the record is not sr_step's");

  /* a model's END function alone is its roots()' g[0] of phase 0, bitwise */
  const char *names[] = {"ip", "lip", "legmass"};
  for (int mi = 0; mi < 3; ++mi) {
    sr_model *mm = model_or_exit(names[mi]);
    const sr_model_def *dd = mm->def;
    CHECK(dd->end_root != NULL, "%s has no end_root", names[mi]);
    int same = 1;
    for (int t = 0; t < 200 && dd->end_root; ++t) {
      double q = 0.2 + urand(), v[2] = {0.1 + urand(), 0.1 + 0.5 * urand()};
      double y0[SR_MAX_Y], outv[SR_MAX_OUT], mgv[SR_MAX_CON], g[SR_MAX_ROOTS];
      sr_step_ctx c = {.m = mm, .params = mm->params, .lim = &mm->lim, .q0 = &q, .u = v};
      CHECK(!dd->begin(&c, y0, outv, mgv), "%s: begin", names[mi]);
      c.aux[1] = t % 2 && mi == 0 ? 1.0 : c.aux[1]; /* the IP's compression-limit root too */
      double y[2] = {-1.0 + 2.0 * urand(), 2.0 * urand()}, tt = 2.0 * urand();
      CHECK(!dd->roots(&c, 0, tt, y, g), "%s: roots", names[mi]);
      double e = dd->end_root(&c, tt, y);
      same = same && !memcmp(&e, &g[0], sizeof e);
    }
    CHECK(same, "%s: end_root differs from roots()' g[0]", names[mi]);
    sr_model_free(mm);
  }

  sr_curves_free(&G);
  sr_work_free(w);
  sr_work_free(w2);
  sr_model_free(m);
  DONE();
}
