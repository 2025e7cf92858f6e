/* The endpoint problem (csrc/regions/sr_endpoint.c) on the IP, against its closed form
 * (tests/c/closed_forms.h, paper eqs 1, 2, 5): with the push-off held at 0 the next speed
 * theta1 falls as the step length grows, so the longest (shortest) step from theta0 landing in
 * [a, b] is where theta1 = a (b); with the push-off free in [0, p_hi] the longest is where
 * theta1(x, p_hi) = a. With the state a variable (3 variables), the slowest state that lands
 * in [a, b] with a step of at least x_lo is where theta1(s, x_lo, 0) = a. Every answer is
 * confirmed: sr_step run again at it lands in [a, b] (to ctol) and holds every constraint;
 * the secant method along a line finds the same ends, and a point target's, from either side,
 * and from the slopes of an earlier search with fewer step maps;
 * the most extreme of several starts (target intervals) is taken; sre_prob_confirm accepts a
 * step that lands and refuses one that falls back. */
#include "check.h"
#include "closed_forms.h"
#include "sr_endpoint.h"

static sr_model *m;
static sr_work *w2;

/* sr_step at v (nvar 2: at state s; 3: (s, x, p)): lands in [a, b] to 1e-9, every other
 * constraint holds to 1e-9 */
static int confirmed(const prob_t *P, const double *v) {
  double s = P->nvar == 3 ? v[0] : P->s, u[2] = {v[P->nvar - 2], v[P->nvar - 1]}, q1;
  double mg[SR_MAX_CON];
  int32_t f;
  if (sr_step(m, w2, &s, u, &q1, NULL, mg, &f)) return 0;
  for (int k = 0; k < m->def->ncon; ++k)
    if (!m->def->margin_landing[k] && mg[k] < -1e-9) return 0;
  return q1 >= P->a - 1e-9 && q1 <= P->b + 1e-9;
}

int main(void) {
  m = model_or_exit("ip");
  double s0 = 0.5;
  engine_t E = {.m = m, .nu = 2, .N = 1, .s = &s0, .tol = 1e-9, .ctol = 1e-10, .fixed_c = -1};
  worker_t wk = {.E = &E};
  CHECK(!sr_work_create(m, &wk.w) && !sr_work_create(m, &w2), "%s", sr_errmsg());
  int nc = m->def->ncon;

  /* push-off held at 0: the longest and the shortest step landing in [0.3, 0.4] */
  prob_t P = {.wk = &wk, .nvar = 2, .s = s0, .a = 0.3, .b = 0.4, .ncon = nc};
  P.lb[0] = 0.05;
  P.ub[0] = 1.2;
  P.lb[1] = P.ub[1] = 0.0;
  double start[2] = {0.6, 0.0}, best[3];
  const double *sp[1] = {start};
  for (int side = 0; side < 2; ++side) {
    double want = ip_x_landing(s0, 0.0, side ? 0.3 : 0.4, 0.05, 1.2);
    int ok = sre_solve_endpoint(&P, 0, side, sp, 1, NULL, best);
    CHECK(ok == 1 && fabs(best[0] - want) < 1e-8, "p = 0, side %d: %d, x %.12g, closed form %.12g",
          side, ok, best[0], want);
    CHECK(ok == 1 && confirmed(&P, best), "side %d: not confirmed by sr_step", side);
  }

  /* the secant method along the same line (sre_secant_end): both ends of [0.3, 0.4] from a
   * start inside, and from one beyond, each against the closed form and confirmed; a point
   * target (0.35: one equality) from either side; a start where nothing holds the step length
   * back towards the box edge is left to the searches */
  for (int side = 0; side < 2; ++side)
    for (int from = 0; from < 2; ++from) {
      double want = ip_x_landing(s0, 0.0, side ? 0.3 : 0.4, 0.05, 1.2), gv[SR_MAX_CON + 2];
      double st[2] = {from ? want + (side ? 0.02 : -0.02) : 0.5 * (want + 0.6), 0.0};
      int ok = sre_secant_end(&P, 0, side, 0, st, NULL, best, gv);
      CHECK(ok == 1 && fabs(best[0] - want) < 1e-9 && confirmed(&P, best),
            "secant, side %d, start %s: %d, x %.12g, closed form %.12g", side,
            from ? "beyond" : "inside", ok, best[0], want);
    }
  {
    /* the slopes of one search given to the next: no forward differences, fewer step maps, the
     * same end */
    double want = ip_x_landing(s0, 0.0, 0.3, 0.05, 1.2), gv[SR_MAX_CON + 2], g0[SR_MAX_CON + 2];
    double st[2] = {want - 0.01, 0.0}, b0[3];
    long e0 = wk.evals;
    int ok0 = sre_secant_end(&P, 0, 1, 0, st, NULL, b0, g0);
    long e1 = wk.evals;
    int ok1 = sre_secant_end(&P, 0, 1, 0, st, g0, best, gv);
    long e2 = wk.evals;
    CHECK(ok0 == 1 && ok1 == 1 && fabs(best[0] - want) < 1e-9 && e2 - e1 < e1 - e0,
          "secant from given slopes: %d %d, x %.12g, closed form %.12g, %ld step maps against %ld",
          ok0, ok1, best[0], want, e2 - e1, e1 - e0);
  }
  {
    /* slopes inherited from the state before that are stale (1e12 times too steep): the
     * start, 0.01 short of the end, looks converged on them; the step tol beyond it is
     * feasible, so the end is not taken there (left to the searches, or found) */
    double want = ip_x_landing(s0, 0.0, 0.3, 0.05, 1.2), gv[SR_MAX_CON + 2], g0[SR_MAX_CON + 2];
    double st[2] = {want - 0.01, 0.0}, b0[3];
    int ok0 = sre_secant_end(&P, 0, 1, 0, st, NULL, b0, g0);
    for (int k = 0; k < nc + 2; ++k) g0[k] *= 1e12;
    best[0] = st[0];
    int ok1 = sre_secant_end(&P, 0, 1, 0, st, g0, best, gv);
    CHECK(ok0 == 1 && ok1 >= 0 && (ok1 == 0 || fabs(best[0] - want) < 1e-9),
          "secant on stale slopes: %d %d, x %.12g, closed form %.12g", ok0, ok1, best[0], want);
  }
  {
    prob_t Q = P;
    Q.a = Q.b = 0.35;
    double want = ip_x_landing(s0, 0.0, 0.35, 0.05, 1.2), gv[SR_MAX_CON + 2];
    for (int side = 0; side < 2; ++side) {
      double st[2] = {want + (side ? -0.03 : 0.03), 0.0};
      int ok = sre_secant_end(&Q, 0, side, 1, st, NULL, best, gv);
      CHECK(ok == 1 && fabs(best[0] - want) < 1e-9 && confirmed(&Q, best),
            "secant, point target, side %d: %d, x %.12g, closed form %.12g", side, ok, best[0],
            want);
    }
    /* a start on the far side of the point target's landing, with only the box edge beyond */
    Q.a = Q.b = 2.0;
    double st[2] = {0.6, 0.0};
    CHECK(sre_secant_end(&Q, 0, 1, 1, st, NULL, best, gv) == 0,
          "no root in the box: left to search");
    /* both controls free: not a line */
    Q = P;
    Q.ub[1] = 0.2;
    CHECK(sre_secant_end(&Q, 0, 1, 0, st, NULL, best, gv) == 0, "two free controls: not a line");
  }

  /* push-off free in [0, 0.2]: the longest step lands at 0.3 with p = 0.2 */
  P.ub[1] = 0.2;
  start[1] = 0.1;
  int ok = sre_solve_endpoint(&P, 0, 1, sp, 1, NULL, best);
  double want = ip_x_landing(s0, 0.2, 0.3, 0.05, 1.2);
  CHECK(ok == 1 && fabs(best[0] - want) < 1e-8 && fabs(best[1] - 0.2) < 1e-8,
        "p free: %d, (%.12g, %.12g), closed form (%.12g, 0.2)", ok, best[0], best[1], want);
  CHECK(ok == 1 && confirmed(&P, best), "p free: not confirmed by sr_step");

  /* confirmation: a step that lands inside, and one that falls back (theta1(1, 0) is NAN) */
  double in[2] = {0.6, 0.0}, back[2] = {1.0, 0.0};
  CHECK(!isnan(ip_theta1(s0, 0.6, 0.0)) && isnan(ip_theta1(s0, 1.0, 0.0)), "closed form");
  CHECK(sre_prob_confirm(&P, in, E.ctol) == 1 && !P.err, "x 0.6 lands in [0.3, 0.4]");
  CHECK(sre_prob_confirm(&P, back, E.ctol) == 0 && !P.err, "x 1 falls back");

  /* several starts in two target intervals: the longest step lands in [0.1, 0.15] (index 0) */
  ivset T = {0};
  sr_ivs_push(&T, 0.1, 0.15);
  sr_ivs_push(&T, 0.3, 0.4);
  P.ub[1] = 0.0;
  double starts[4] = {0.6, 0.0, ip_x_landing(s0, 0.0, 0.12, 0.05, 1.2), 0.0};
  int js[2] = {1, 0}, jb = -1;
  ok = sre_best_endpoint(&P, &T, 0, 1, 2, starts, js, best, &jb, NULL, NULL, NULL);
  want = ip_x_landing(s0, 0.0, 0.1, 0.05, 1.2);
  CHECK(ok == 1 && jb == 0 && fabs(best[0] - want) < 1e-8, "two starts: %d, j %d, x %.12g vs %.12g",
        ok, jb, best[0], want);
  /* and the shortest lands in [0.3, 0.4] at 0.4 */
  ok = sre_best_endpoint(&P, &T, 0, 0, 2, starts, js, best, &jb, NULL, NULL, NULL);
  want = ip_x_landing(s0, 0.0, 0.4, 0.05, 1.2);
  CHECK(ok == 1 && jb == 1 && fabs(best[0] - want) < 1e-8, "shortest: %d, j %d, x %.12g vs %.12g",
        ok, jb, best[0], want);

  /* the state a variable: the slowest state in [0.25, 0.45] that lands in [0.3, 0.4] with a
   * step of at least 0.05 and no push-off: theta1(s, 0.05, 0) = 0.3 (theta1 grows with s) */
  prob_t Q = {.wk = &wk, .nvar = 3, .a = 0.3, .b = 0.4, .ncon = nc};
  Q.lb[0] = 0.25;
  Q.ub[0] = 0.45;
  Q.lb[1] = 0.05;
  Q.ub[1] = 1.2;
  Q.lb[2] = Q.ub[2] = 0.0;
  double s_lo = 0.3, s_hi = 0.45;
  for (int it = 0; it < 200; ++it) {
    double sm = 0.5 * (s_lo + s_hi);
    if (ip_theta1(sm, 0.05, 0.0) < 0.3)
      s_lo = sm;
    else
      s_hi = sm;
  }
  double st3[3] = {0.4, 0.3, 0.0};
  const double *sp3[1] = {st3};
  ok = sre_solve_endpoint(&Q, 0, 0, sp3, 1, NULL, best);
  CHECK(ok == 1 && fabs(best[0] - s_hi) < 1e-8, "slowest state: %d, s %.12g, closed form %.12g", ok,
        best[0], s_hi);
  CHECK(ok == 1 && confirmed(&Q, best), "state variable: not confirmed by sr_step");
  ok = sre_solve_endpoint(&Q, 0, 1, sp3, 1, NULL, best); /* the fastest: the bound */
  CHECK(ok == 1 && fabs(best[0] - 0.45) < 1e-8 && confirmed(&Q, best), "fastest: %d, s %.12g", ok,
        best[0]);

  sr_ivs_free(&T);
  sr_work_free(wk.w);
  sr_work_free(w2);
  sr_model_free(m);
  DONE();
}
