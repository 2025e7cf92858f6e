/* The IP step map (CVODE) against the paper's energy closed form (eq. 5) and the step time
 * against an independent quadrature of dt = dtheta / theta'(theta). */
#include <string.h>

#include "check.h"
#include "stepreach.h"

static double rate_at(double th0, double th) {
  return sqrt(th0 * th0 + 2.0 - 2.0 * cos(th));
}

/* Time from theta = 0 to a, t = int_0^a dtheta / theta'(theta), by an independent route:
 * substitute theta = th0 sinh(s), which makes the integrand smooth and O(1) even for small
 * th0, then composite Simpson with 4000 panels (error far below 1e-12 here). */
static double step_time_quad(double th0, double a) {
  const int n = 4000;
  double S = asinh(a / th0), h = S / n, sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    double s = i * h, th = th0 * sinh(s);
    double f = th0 * cosh(s) / rate_at(th0, th);
    sum += f * (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0));
  }
  return sum * h / 3.0;
}

int main(void) {
  sr_model *m = NULL;
  CHECK(sr_model_create(&m, "ip", NULL, 0, NULL, NULL) == SR_OK, "%s", sr_errmsg());
  sr_model_info info;
  CHECK(sr_model_info_get(m, &info) == SR_OK && info.nq == 1 && info.nu == 2 && info.ncon == 9,
        "info");
  sr_work *w = NULL;
  CHECK(sr_work_create(m, &w) == SR_OK, "%s", sr_errmsg());
  double amax = acos(2.0 / 3.0), err1 = 0, errt = 0;
  int nviable = 0, nfail_agree = 0;
  for (int i = 0; i < 2000; ++i) {
    double th0 = 0.02 + 0.96 * urand();
    double a = amax * urand();
    double rm = rate_at(th0, a);
    double pmax6b = cos(2 * a) > 0 ? rm * tan(2 * a) : 3.0;
    double p = fmin(pmax6b, 3.0) * urand();
    double u[2] = {2 * sin(a), p}, q1, out[4], mg[9];
    int32_t fail;
    int st = sr_step(m, w, &th0, u, &q1, out, mg, &fail);
    CHECK(st == SR_OK, "step failed: %s", sr_errmsg());
    double rp = rm * cos(2 * a) + p * sin(2 * a);
    double e1 = rp * rp - 2.0 + 2.0 * cos(a);
    int viable_cf = e1 > 0 && fmax(th0 * th0, e1) <= 3 * cos(a) - 2;
    double dist = fmin(fabs(e1), fabs(3 * cos(a) - 2 - fmax(th0 * th0, e1)));
    if (viable_cf && fail == SR_FAIL_NONE) {
      ++nviable;
      err1 = fmax(err1, fabs(q1 - sqrt(e1)));
      errt = fmax(errt, fabs(out[0] - step_time_quad(th0, a)));
    }
    if (dist > 1e-8) {
      CHECK(viable_cf == (fail == SR_FAIL_NONE), "viability differs th0=%g a=%g p=%g fail=%d", th0,
            a, p, fail);
      nfail_agree++;
    }
  }
  printf("viable %d, max |dtheta1| = %.3g, max |dt_st| = %.3g\n", nviable, err1, errt);
  CHECK(nviable > 500, "too few viable samples: %d", nviable);
  CHECK(err1 <= 1e-9, "theta1 error %g", err1);
  CHECK(errt <= 1e-9, "t_st error %g", errt);

  /* batch equals single, for 1 and 2 threads, bitwise */
  enum { N = 300 };
  double q0[N], u[2 * N], r1[N], r2[N], o1[4 * N], o2[4 * N];
  int32_t f1[N], f2[N];
  for (int i = 0; i < N; ++i) {
    q0[i] = 0.05 + 0.9 * urand();
    u[2 * i] = 2 * sin(amax * urand());
    u[2 * i + 1] = 0.3 * urand();
  }
  CHECK(sr_step_batch(m, N, q0, u, 1, r1, o1, NULL, f1) == SR_OK, "%s", sr_errmsg());
  CHECK(sr_step_batch(m, N, q0, u, 2, r2, o2, NULL, f2) == SR_OK, "%s", sr_errmsg());
  CHECK(memcmp(r1, r2, sizeof r1) == 0 && memcmp(o1, o2, sizeof o1) == 0 &&
            memcmp(f1, f2, sizeof f1) == 0,
        "threads change results");
  double qs;
  int32_t fs;
  CHECK(sr_step(m, w, &q0[7], &u[14], &qs, NULL, NULL, &fs) == SR_OK && qs == r1[7] && fs == f1[7],
        "single differs from batch");

  /* falling back: no push-off and a long step */
  {
    double th0 = 0.2, uu[2] = {2 * sin(0.6), 0.0}, q, mg[9];
    int32_t f;
    CHECK(sr_step(m, w, &th0, uu, &q, NULL, mg, &f) == SR_OK, "%s", sr_errmsg());
    CHECK(f == SR_FAIL_FALL_BACK && q < 0.0 && mg[8] < 0 && fabs(q * fabs(q) - mg[8]) < 1e-15,
          "expected fall back, got %d (%s), q1 %g", f, sr_failure_name(f), q);
  }
  /* the compression bound on x_st: leg compression 3 cos(a) - 2 - theta0^2 (energy, eq. 3) is
   * 0 at the angle acos((2 + theta0^2) / 3); the bound is that angle's step length, where
   * compression_1 (margin 4) is 0 to roundoff; 1e-9 (relative) inside it the step is viable,
   * 1e-7 beyond it the leg leaves the ground */
  {
    double emax = 0;
    for (int i = 0; i < 200; ++i) {
      double th0 = i == 0 ? 1e-6 : (i == 1 ? 0.999999 : 0.99 * urand() + 0.005), lo[2], hi[2];
      CHECK(sr_control_bounds(m, w, &th0, lo, hi) == SR_OK, "%s", sr_errmsg());
      double xc = 2.0 * sin(acos((2.0 + th0 * th0) / 3.0));
      emax = fmax(emax, fabs(hi[0] - xc));
      double uu[2] = {hi[0], 0.0}, mg[9], q;
      int32_t f;
      CHECK(sr_step(m, w, &th0, uu, &q, NULL, mg, &f) == SR_OK, "%s", sr_errmsg());
      CHECK(fabs(mg[4]) < 1e-12, "compression_1 margin at the bound %g (theta0 %g)", mg[4], th0);
      double ui[2] = {hi[0] * (1.0 - 1e-9), 0.0};
      CHECK(sr_step(m, w, &th0, ui, &q, NULL, mg, &f) == SR_OK, "%s", sr_errmsg());
      CHECK(mg[4] > 0.0 && f != SR_FAIL_FLIGHT,
            "inside the compression bound: margin %g, "
            "failure %d (theta0 %g)",
            mg[4], f, th0);
      double ux[2] = {xc * (1.0 + 1e-7), 0.0};
      CHECK(sr_step(m, w, &th0, ux, &q, NULL, mg, &f) == SR_OK, "%s", sr_errmsg());
      CHECK(f == SR_FAIL_FLIGHT, "beyond the compression bound: failure %d (theta0 %g)", f, th0);
    }
    printf("compression bound: max |x_hi - x_c| = %.3g\n", emax);
    CHECK(emax < 2e-10, "compression bound error %g", emax);
    double th1 = 1.0, lo[2], hi[2];
    CHECK(sr_control_bounds(m, w, &th1, lo, hi) == SR_OK && hi[0] == 2.0,
          "theta0 = 1: no compression bound expected, got %g", hi[0]);
  }
  /* the t_min bound: t_st at the bound equals t_min */
  {
    sr_limits lim;
    sr_limits_default(&lim);
    lim.t_min = 0.5;
    sr_model *mt = NULL;
    sr_work *wt = NULL;
    CHECK(sr_model_create(&mt, "ip", NULL, 0, &lim, NULL) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_work_create(mt, &wt) == SR_OK, "%s", sr_errmsg());
    double emax = 0;
    for (int i = 0; i < 50; ++i) {
      double th0 = 0.05 + 0.9 * urand(), lo[2], hi[2];
      CHECK(sr_control_bounds(mt, wt, &th0, lo, hi) == SR_OK, "%s", sr_errmsg());
      double a = asin(lo[0] / 2);
      emax = fmax(emax, fabs(step_time_quad(th0, a) - 0.5));
      double uu[2] = {lo[0], 0.0}, mg[9], out[4], q;
      int32_t f;
      CHECK(sr_step(mt, wt, &th0, uu, &q, out, mg, &f) == SR_OK, "%s", sr_errmsg());
      CHECK(fabs(mg[5]) < 1e-9, "step_time margin at the bound %g", mg[5]);
    }
    printf("t_min bound: max |T(alpha_lo) - t_min| = %.3g\n", emax);
    CHECK(emax < 1e-10, "t_min bound error %g", emax);
    sr_work_free(wt);
    sr_model_free(mt);
  }
  sr_work_free(w);
  sr_model_free(m);

  { /* sr_step keeps the last ends of phase 0 in its work (models whose phase 0 depends on
     * the controls only through the step length): steps that reuse one, and steps of another
     * model with the same definition and tolerances through the same work, must equal steps
     * on a fresh work bit for bit */
    double pa[5] = {0.3, 0.5, 0.28867513459481287, 1.0, 0.5}, pb[5] = {0.1, 0.5, 0.3, 1.0, 0.5};
    sr_model *ma = NULL, *mb = NULL;
    CHECK(sr_model_create(&ma, "legmass", pa, 5, NULL, NULL) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_model_create(&mb, "legmass", pb, 5, NULL, NULL) == SR_OK, "%s", sr_errmsg());
    sr_work *ws = NULL;
    CHECK(sr_work_create(ma, &ws) == SR_OK, "%s", sr_errmsg());
    int nsame = 0, ncase = 0;
    for (int i = 0; i < 12; ++i) {
      double th0 = 0.1 + 0.8 * urand(), x = 0.1 + 0.9 * urand();
      for (int k = 0; k < 4; ++k) {
        const sr_model *mm = k == 3 ? mb : ma; /* the last one: the other model */
        double u[2] = {x, k == 2 ? 0.0 : 0.4 * urand()};
        double q1a, q1b, oa[5], ob[5], ga[11], gb[11];
        int32_t fa, fb;
        sr_work *wf = NULL;
        CHECK(sr_work_create(mm, &wf) == SR_OK, "%s", sr_errmsg());
        CHECK(sr_step(mm, ws, &th0, u, &q1a, oa, ga, &fa) == SR_OK, "%s", sr_errmsg());
        CHECK(sr_step(mm, wf, &th0, u, &q1b, ob, gb, &fb) == SR_OK, "%s", sr_errmsg());
        sr_work_free(wf);
        ++ncase;
        int same = !memcmp(&q1a, &q1b, sizeof q1a) && !memcmp(oa, ob, sizeof oa) &&
                   !memcmp(ga, gb, sizeof ga) && fa == fb;
        nsame += same;
        CHECK(same, "shared work differs: th0 %.17g x %.17g p %.17g model %d", th0, u[0], u[1],
              k == 3);
      }
    }
    /* a trajectory through the same work is integrated, not taken from the memo */
    double th0 = 0.5, u[2] = {0.6, 0.1}, q1, o[5], g[11], tt[4000], yy[8000];
    int32_t f, ph[4000];
    size_t na = 0, nb = 0;
    CHECK(sr_step(ma, ws, &th0, u, &q1, o, g, &f) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_step_trajectory(ma, ws, &th0, u, 4000, tt, ph, yy, &na) == SR_OK, "%s", sr_errmsg());
    sr_work *wf = NULL;
    CHECK(sr_work_create(ma, &wf) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_step_trajectory(ma, wf, &th0, u, 4000, tt, ph, yy, &nb) == SR_OK, "%s", sr_errmsg());
    CHECK(na == nb && na > 10, "trajectory points %zu vs %zu", na, nb);
    printf("phase-0 memo: %d of %d steps equal to a fresh work's, trajectory %zu points\n", nsame,
           ncase, na);
    sr_work_free(wf);
    sr_work_free(ws);
    sr_model_free(ma);
    sr_model_free(mb);
  }
  DONE();
}
