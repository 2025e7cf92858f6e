/* The step maps a grid state keeps (sr_worker.c) and their use by the confirmation
 * (sr_endpoint.c, docs/regions.md "Kept step maps"), on the IP:
 *  - a repeat of the same controls from the same state gives the same bits, uncounted; from
 *    another state, or once the ring has moved on, the step is integrated again;
 *  - a candidate is taken from a kept map only when that map is feasible for the problem and
 *    lies at the candidate's value or beyond it by at most 0.01 tol; else the candidate is
 *    confirmed by its own step map. */
#include <string.h>

#include "check.h"
#include "sr_endpoint.h"

int main(void) {
  sr_model *m = model_or_exit("ip");
  double s[2] = {0.5, 0.6};
  engine_t E = {.m = m, .nu = 2, .N = 2, .s = s, .tol = 1e-9, .ctol = 1e-10};
  E.maps = calloc(2, sizeof *E.maps);
  worker_t wk = {.E = &E};
  if (!E.maps || sr_work_create(m, &wk.w)) {
    printf("setup failed\n");
    return 1;
  }
  sre_maps_attach(&wk, 0);
  int nc = m->def->ncon;

  /* a repeat: the same bits, one step map counted */
  double q1a, q1b, mga[SR_MAX_CON], mgb[SR_MAX_CON], q1r, mgr[SR_MAX_CON];
  int32_t fa, fb, fr;
  const double x = 0.5, p = 0.1;
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[0], x, p, &q1a, mga, &fa), "%s", sr_errmsg());
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[0], x, p, &q1b, mgb, &fb), "%s", sr_errmsg());
  CHECK(wk.evals == 1, "evals %ld after a repeat", wk.evals);
  /* a kept answer is still a step map's (the searches tell it from a structured one) */
  CHECK(wk.full_calls == 2, "full calls %ld", wk.full_calls);
  CHECK(!memcmp(&q1a, &q1b, sizeof q1a) && fa == fb && !memcmp(mga, mgb, sizeof(double) * nc),
        "kept map differs: q1 %.17g vs %.17g", q1a, q1b);
  /* and they are the step map's own bits */
  sr_work *w2;
  CHECK(!sr_work_create(m, &w2), "%s", sr_errmsg());
  double u[2] = {x, p};
  CHECK(!sr_step(m, w2, &s[0], u, &q1r, NULL, mgr, &fr), "%s", sr_errmsg());
  CHECK(!memcmp(&q1a, &q1r, sizeof q1a) && fa == fr && !memcmp(mga, mgr, sizeof(double) * nc),
        "kept map is not the step map: %.17g vs %.17g", q1a, q1r);
  sr_work_free(w2);
  CHECK(q1a > 0.47 && q1a < 0.48, "q1 = %.17g", q1a);

  /* another state is integrated, and kept nowhere */
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[1], x, p, &q1b, mgb, &fb), "%s", sr_errmsg());
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[1], x, p, &q1b, mgb, &fb), "%s", sr_errmsg());
  CHECK(wk.evals == 3 && E.maps[0].n == 1, "evals %ld, kept %d", wk.evals, E.maps[0].n);

  /* the ring keeps the last SRE_KEEP: after as many others, the first is integrated again */
  for (int k = 1; k <= SRE_KEEP; ++k)
    CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[0], x, p + 1e-6 * k, &q1b, mgb, &fb), "%s",
          sr_errmsg());
  CHECK(E.maps[0].n == SRE_KEEP, "kept %d", E.maps[0].n);
  long ev = wk.evals;
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[0], x, p + 1e-6 * SRE_KEEP, &q1b, mgb, &fb), "%s",
        sr_errmsg());
  CHECK(wk.evals == ev, "the newest map was not kept");
  CHECK(!sre_eval_full(&wk, SRE_PK_OTHER, s[0], x, p, &q1b, mgb, &fb), "%s", sr_errmsg());
  CHECK(wk.evals == ev + 1, "the oldest map was still kept");
  CHECK(!memcmp(&q1a, &q1b, sizeof q1a), "integrated again: %.17g vs %.17g", q1a, q1b);

  /* candidates: the largest x (sign -1) landing in [0.3, 0.6]; (x, p) is kept and lands at
   * q1a inside it */
  prob_t P = {.wk = &wk, .nvar = 2, .s = s[0], .a = 0.3, .b = 0.6, .ncon = nc};
  P.lb[0] = 0.0;
  P.ub[0] = 1.2;
  P.lb[1] = 0.0;
  P.ub[1] = 1.0;
  struct {
    double dx, a, b, ub0, ps;
    int kept, ok;
  } cases[] = {
      /* the kept map is 0.5e-11 beyond the candidate: taken */
      {-0.5e-11, 0.3, 0.6, 1.2, s[0], 1, 1},
      {0.0, 0.3, 0.6, 1.2, s[0], 1, 1}, /* at it */
      /* inside it: the candidate is confirmed itself */
      {+0.5e-11, 0.3, 0.6, 1.2, s[0], 0, 1},
      {-5e-11, 0.3, 0.6, 1.2, s[0], 0, 1}, /* beyond it by more than 0.01 tol */
      /* the kept map does not land in the target (nor does the candidate) */
      {-0.5e-11, 0.3, 0.4, 1.2, s[0], 0, 0},
      /* the kept maps beyond it lie outside the problem's bounds (the cases above kept maps
       * at x - 0.5e-11, x and x + 0.5e-11) */
      {-0.65e-11, 0.3, 0.6, x - 0.6e-11, s[0], 0, 1},
      /* a problem at another state: its candidate is integrated from that state */
      {-0.5e-11, 0.3, 0.6, 1.2, 0.55, 0, 1},
  };
  for (size_t k = 0; k < sizeof cases / sizeof cases[0]; ++k) {
    cand_t cs[1];
    memset(cs, 0, sizeof cs);
    cs[0].v[0] = x + cases[k].dx;
    cs[0].v[1] = p;
    cs[0].a = cases[k].a;
    cs[0].b = cases[k].b;
    int n = 1;
    double best[3] = {0};
    P.ub[0] = cases[k].ub0;
    P.s = cases[k].ps;
    ev = wk.evals;
    int r = sre_cand_pick(&P, cs, &n, 0, -1.0, best);
    if (cases[k].kept) {
      /* any kept map at x will do: all of them (p + 1e-6 k) land inside */
      CHECK(
          r == 1 && best[0] == x && fabs(best[1] - p) <= 1e-6 * SRE_KEEP + 1e-15 && wk.evals == ev,
          "case %zu: r %d best %.17g evals +%ld (kept map expected)", k, r, best[0], wk.evals - ev);
    } else {
      CHECK(wk.evals == ev + 1, "case %zu: evals +%ld (a confirmation expected)", k, wk.evals - ev);
      CHECK(r == cases[k].ok && (!r || best[0] == x + cases[k].dx), "case %zu: r %d best %.17g", k,
            r, best[0]);
    }
  }
  sr_work_free(wk.w);
  sre_maps_free(&E);
  sr_model_free(m);
  DONE();
}
