/* The scan (csrc/regions/sr_scan.c): by hand, and on the IP against its closed form
 * (tests/c/closed_forms.h, paper eqs 1, 2, 5):
 *  - which samples count as viable (sre_scan_viable);
 *  - the starts of a line of samples written here (runs of hits, the last feasible sample of
 *    each run, then the first of runs with two or more), its hits (sre_line_hit) and whether a
 *    scan meets a set (sre_scan_meets), worked out by hand in the comments;
 *  - a grid state's scan: its box lies inside the model's control bounds, within 1e-9 of them,
 *    and each inner sample's q1 is eq. 5's theta1 at its controls, its viability sr_step's, on
 *    both paths; a line solve holds its control, and a value outside the bounds empties it. */
#include "check.h"
#include "closed_forms.h"
#include "engine_fixture.h"

static void hand_cases(sr_model *m) {
  const sr_model_def *d = m->def;
  double mg[SR_MAX_CON];
  for (int k = 0; k < d->ncon; ++k) mg[k] = 0.5;
  CHECK(sre_scan_viable(d, SR_FAIL_NONE, mg), "a viable step");
  int fall = -1;
  for (int k = 0; k < d->ncon; ++k)
    if (d->margin_landing[k]) fall = k;
  mg[fall] = -0.1; /* falls back: only the landing's margin fails */
  CHECK(sre_scan_viable(d, SR_FAIL_FALL_BACK, mg), "a fall back counts (q1 is continuous)");
  mg[0] = -1e-3;
  CHECK(!sre_scan_viable(d, SR_FAIL_PUSH_OFF, mg), "another margin fails");
  sr_model_def d2 = *d;
  d2.margin_landing = NULL;
  mg[0] = 0.5;
  CHECK(!sre_scan_viable(&d2, SR_FAIL_FALL_BACK, mg), "no landing margins: only viable steps");

  /* one line of 5 samples along control 0 over [0, 1] (control 1 held at 0); T = [0.3, 0.4]
   * sample  x     q1    viable   hit
   *   0     0     0.10  1        -
   *   1     0.25  0.35  1        sample; segment 0-1 enters T at 0.8 of it (x 0.2)
   *   2     0.5   0.38  1        sample; segments 1-2, 2-3 ([0.38, 0.5] meets T)
   *   3     0.75  0.50  1        -
   *   4     1     0.36  1        sample; segment 3-4 enters T at 5/7 of it
   * runs: positions 1-5 (samples 1, 2) and 7-8 (sample 4): first starts x 0.5 (run 1's last
   * feasible sample) and 1 (run 2's); second starts: run 1's first feasible sample, x 0.25 */
  engine_t E = {.m = m, .nu = 2, .M0 = 5, .M1 = 1};
  double box[4] = {0.0, 1.0, 0.0, 0.0}, q1[5] = {0.10, 0.35, 0.38, 0.50, 0.36};
  unsigned char via[5] = {1, 1, 1, 1, 1};
  sre_state_t g = {.s = 0.5, .box = box, .viable = via, .q1 = q1};
  ivset T = {0};
  sr_ivs_push(&T, 0.3, 0.4);
  int js[2 * NSTART], nf = -1;
  double st[4 * NSTART];
  int n = sre_line_starts(&E, &g, &T, 0, 0, 0, js, st, &nf);
  CHECK(n == 3 && nf == 2, "%d starts, %d first", n, nf);
  CHECK(n == 3 && st[0] == 0.5 && st[2] == 1.0 && st[4] == 0.25 && st[1] == 0.0 && js[0] == 0 &&
            js[1] == 0 && js[2] == 0,
        "starts x %g %g %g", st[0], st[2], st[4]);
  int j;
  double w;
  CHECK(sre_line_hit(&g, &T, 1, &j, &w) && j == 0 && fabs(w - 0.8) < 1e-15, "segment 0-1: %g", w);
  CHECK(sre_line_hit(&g, &T, 7, &j, &w) && fabs(w - 5.0 / 7.0) < 1e-15, "segment 3-4: %g", w);
  CHECK(sre_line_hit(&g, &T, 2, &j, &w) && w == 0.0, "sample 1");
  CHECK(!sre_line_hit(&g, &T, 6, &j, &w) && !sre_line_hit(&g, &T, 0, &j, &w), "samples 3, 0");
  /* sample 2 not viable: half = 0 needs both ends of a segment viable, so the run splits:
   * positions 1-2 (sample 1) and 7-8 (sample 4); no run has two feasible samples */
  via[2] = 0;
  n = sre_line_starts(&E, &g, &T, 0, 0, 0, js, st, &nf);
  CHECK(n == 2 && nf == 2 && st[0] == 0.25 && st[2] == 1.0, "%d starts: %g %g", n, st[0], st[2]);
  /* half = 1: one viable end will do, but sample 2 itself is no hit: runs 1-3 (sample 1,
   * x 0.25), 5 (segment 2-3, entering T at its start: x 0.5) and 7-8 (sample 4, x 1) */
  n = sre_line_starts(&E, &g, &T, 0, 0, 1, js, st, &nf);
  CHECK(n == 3 && nf == 3 && st[0] == 0.25 && st[2] == 0.5 && st[4] == 1.0,
        "half: %d starts: %g %g %g", n, st[0], st[2], st[4]);
  via[2] = 1;
  /* meets: D = [0.45, 0.47] lies inside segment 2-3's q1 range; [0.6, 0.7] inside none */
  ivset D = {0};
  sr_ivs_push(&D, 0.45, 0.47);
  CHECK(sre_scan_meets(&E, &g, &D), "meets [0.45, 0.47]");
  D.v[0].lo = 0.6;
  D.v[0].hi = 0.7;
  CHECK(!sre_scan_meets(&E, &g, &D), "misses [0.6, 0.7]");
  via[2] = via[3] = via[4] = 0; /* segments 2-3 and 3-4 have no viable end now */
  D.v[0].lo = 0.45;
  D.v[0].hi = 0.47;
  CHECK(!sre_scan_meets(&E, &g, &D), "no viable end");
  sr_ivs_free(&T);
  sr_ivs_free(&D);
}

/* The scans of a fixture's grid states against the closed form and sr_step. */
static void check_scans(sr_model *m, fixture_t *F, const char *what) {
  engine_t *E = &F->E;
  sr_work *w;
  CHECK(!sr_work_create(m, &w), "%s", sr_errmsg());
  double worst = 0.0, wbox = 0.0;
  int inner = 0, same_viable = 1, inside = 1;
  for (size_t i = 0; i < E->N; ++i) {
    sre_state_t g = sre_grid_state(E, i);
    double lo[2], hi[2];
    CHECK(!sr_control_bounds(m, w, &g.s, lo, hi), "%s", sr_errmsg());
    for (int c = 0; c < 2; ++c) {
      double h = fmin(hi[c], m->def->scan_cap[c]);
      inside = inside && g.box[2 * c] > lo[c] && g.box[2 * c + 1] < h;
      wbox = fmax(wbox, fmax(g.box[2 * c] - lo[c], h - g.box[2 * c + 1]));
    }
    for (int c = 1; c + 1 < E->M0; ++c)
      for (int r = 1; r + 1 < E->M1; ++r) {
        double u[2] = {sre_col_value(g.box, c, E->M0, 0), sre_col_value(g.box, r, E->M1, 1)};
        double q1, mg[SR_MAX_CON];
        int32_t f;
        CHECK(!sr_step(m, w, &g.s, u, &q1, NULL, mg, &f), "%s", sr_errmsg());
        int k = c * E->M1 + r;
        same_viable = same_viable && g.viable[k] == sre_scan_viable(m->def, f, mg);
        double th1 = ip_theta1(g.s, u[0], u[1]);
        if (f == SR_FAIL_NONE && !isnan(th1)) {
          worst = fmax(worst, fabs(g.q1[k] - th1));
          ++inner;
        }
      }
  }
  CHECK(inside && wbox < 1e-9, "%s: box inside the bounds, within %.3g", what, wbox);
  CHECK(same_viable, "%s: viability as sr_step's", what);
  CHECK(inner > 10 && worst < 1e-8, "%s: q1 of %d samples off eq. 5 by %.3g", what, inner, worst);
  sr_work_free(w);
}

int main(void) {
  sr_model *m = model_or_exit("ip");
  hand_cases(m);

  for (int path = 0; path < 2; ++path) {
    fixture_t F;
    CHECK(!fixture_open_path(&F, m, path, 4, 0.3, 1.2, 9, 7, 1e-9), "%s", sr_errmsg());
    CHECK(F.E.se_on == !path, "path %d: structured %d", path, F.E.se_on);
    for (size_t i = 0; path == 0 && i < F.E.N; ++i)
      CHECK(F.E.rec[i].n > 0, "state %zu: phase 0 recorded", i);
    check_scans(m, &F, path ? "generic" : "structured");

    /* a line solve: control 1 held at 0.1 (inside), then at -1 (outside: empty) */
    double fixed[4] = {0.1, 0.1, -1.0, 0.1};
    F.E.fixed_c = 1;
    F.E.fixed = fixed;
    worker_t sw = {.E = &F.E, .scan = 1, .w = F.wk.w, .cache = F.wk.cache};
    CHECK(!sr_work_create(m, &sw.wb), "%s", sr_errmsg());
    for (size_t i = 0; i < 3; ++i) {
      sre_state_t g = sre_grid_state(&F.E, i);
      CHECK(!sre_scan_point(&sw, &g), "%s", sr_errmsg());
      if (i < 2)
        CHECK(g.box[2] == 0.1 && g.box[3] == 0.1 && g.box[0] < g.box[1], "held at 0.1");
      else {
        int none = g.box[3] < g.box[2];
        for (int k = 0; k < F.E.M0 * F.E.M1; ++k) none = none && !g.viable[k];
        CHECK(none, "held outside the bounds: an empty box, nothing viable");
      }
    }
    sr_work_free(sw.wb);
    fixture_close(&F);
  }
  sr_model_free(m);
  DONE();
}
