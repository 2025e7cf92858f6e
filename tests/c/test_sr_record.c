/* Recorded polynomials (csrc/step/sr_record.c) against closed forms of the IP's stance
 * phase, theta'' = sin(theta) (non-dimensional, m = l = g = 1):
 *  - the energy theta'^2 / 2 + cos(theta) stays its initial value along every recorded step;
 *  - each step's polynomial derivative is the ODE's right side (theta', sin theta);
 *  - neighbouring steps meet at their common time, and the record's end is where a separate
 *    integration (sr_integrate_to) gets to at that time;
 *  - a backward curve from the phase's end back to theta = 0 reaches the initial rate (energy). */
#include <string.h>

#include "check.h"
#include "sr_model.h"

static double energy(const double *y) {
  return 0.5 * y[1] * y[1] + cos(y[0]);
}

int main(void) {
  sr_model *m = model_or_exit("ip");
  sr_work *w;
  if (sr_work_create(m, &w)) {
    printf("%s\n", sr_errmsg());
    return 1;
  }
  const double qs[3] = {0.4, 0.8, 1.2};
  for (int iq = 0; iq < 3; ++iq) {
    double q0 = qs[iq], u[2] = {0.5, 0.1}, y0[SR_MAX_Y], out[SR_MAX_OUT], mg[SR_MAX_CON];
    sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = &q0, .u = u};
    CHECK(!m->def->begin(&c, y0, out, mg), "begin at q0 %g", q0);
    double E0 = energy(y0);
    sr_rec r;
    CHECK(!sr_record_phase(w, &c, 0, y0, &r), "record: %s", sr_errmsg());
    CHECK(r.n > 0 && r.end == 0, "q0 %g: %d steps, ended by %d", q0, r.n, r.end);
    double de = 0.0, dr = 0.0, gap = 0.0;
    for (int k = 0; k < r.n; ++k) {
      double ta = k ? r.te[k - 1] : r.t0, tb = r.te[k];
      for (int q = 0; q <= 16; ++q) {
        double t = ta + (tb - ta) * q / 16.0, y[SR_MAX_Y], yd[SR_MAX_Y];
        sr_rec_eval(&r, k, t, y, yd);
        de = fmax(de, fabs(energy(y) - E0));
        dr = fmax(dr, fmax(fabs(yd[0] - y[1]), fabs(yd[1] - sin(y[0]))));
      }
      if (k + 1 < r.n) {
        double a[SR_MAX_Y], b[SR_MAX_Y];
        sr_rec_eval(&r, k, r.te[k], a, NULL);
        sr_rec_eval(&r, k + 1, r.te[k], b, NULL);
        gap = fmax(gap, fmax(fabs(a[0] - b[0]), fabs(a[1] - b[1])));
      }
    }
    CHECK(de < 1e-7, "q0 %g: energy drifts by %.3g along the record", q0, de);
    CHECK(dr < 1e-6, "q0 %g: polynomial derivative off the ODE by %.3g", q0, dr);
    CHECK(gap < 1e-9, "q0 %g: neighbouring steps apart by %.3g", q0, gap);
    /* the record's end against a separate integration to the same time */
    double tend = r.te[r.n - 1], ye[SR_MAX_Y], yi[SR_MAX_Y], ti;
    int hit;
    sr_rec_eval(&r, r.n - 1, tend, ye, NULL);
    CHECK(!sr_integrate_to(w, &c, 0, y0, 0.999999 * tend, yi, &ti, &hit), "%s", sr_errmsg());
    double yr[SR_MAX_Y];
    int kk = r.n - 1;
    while (kk > 0 && r.te[kk - 1] >= ti) --kk;
    sr_rec_eval(&r, kk, ti, yr, NULL);
    CHECK(fabs(yr[0] - yi[0]) < 1e-7 && fabs(yr[1] - yi[1]) < 1e-7,
          "q0 %g: record (%.10g, %.10g) vs integration (%.10g, %.10g) at t %.6g", q0, yr[0], yr[1],
          yi[0], yi[1], ti);
    /* backward from the end to theta = 0: the rate there is q0 (energy) */
    sr_rec b;
    CHECK(!sr_record_backward(w, &c, 0, ye, 0.0, 10.0, &b), "backward: %s", sr_errmsg());
    double yb[SR_MAX_Y];
    sr_rec_eval(&b, b.n - 1, b.te[b.n - 1], yb, NULL);
    CHECK(b.te[b.n - 1] < 0.0, "q0 %g: backward in time (t %.3g)", q0, b.te[b.n - 1]);
    CHECK(fabs(yb[0]) < 1e-8 && fabs(yb[1] - q0) < 1e-7,
          "q0 %g: backward curve ends at theta %.3g rate %.10g, want 0 and %.10g", q0, yb[0], yb[1],
          q0);
    sr_rec_free(&r);
    sr_rec_free(&b);
  }
  sr_work_free(w);
  sr_model_free(m);
  DONE();
}
