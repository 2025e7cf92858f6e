/* Continuation in blocks (csrc/regions/sr_contin.c): one state continued from its neighbour's
 * projection against the IP's closed form (tests/c/closed_forms.h) with every end's controls
 * landing in the target, the rule that two pieces continued into each other are another
 * structure, the comparison of two results to tol by hand; and the whole engine on the
 * generic path (Fig. 3's limits): blocks of 8 and of 5 give the regions of no continuation to
 * tol with fewer step maps, and the same bits on 1 and 2 threads; the active sets of ends
 * compared by hand; the rule that keeps an end searched along a bound and the trend of an end,
 * by hand. */
#include "check.h"
#include "closed_forms.h"
#include "engine_fixture.h"
#include "sr_contin.h"

static sr_work *w2;

static void same_by_hand(void) {
  point_out_t a = {0}, b = {0};
  double u[2] = {0, 0};
  sre_po_push(&a, 0, 0.1, 0.2, u, u, 0, 0);
  sre_po_push(&b, 0, 0.1 + 5e-10, 0.2 - 5e-10, u, u, 0, 0);
  CHECK(sre_contin_same(&a, &b, 1, 1e-9), "ends within tol are the same");
  CHECK(!sre_contin_same(&a, &b, 1, 1e-10), "ends beyond tol differ");
  sre_po_push(&b, 1, 0.0, 0.1, u, u, 0, 0);
  CHECK(sre_contin_same(&a, &b, 1, 1e-9) && !sre_contin_same(&a, &b, 2, 1e-9),
        "control 1 compared only when asked");
  sre_po_push(&a, 0, 0.3, 0.4, u, u, 0, 0);
  CHECK(!sre_contin_same(&a, &b, 1, 1e-9), "another number of pieces");
  sre_po_free(&a);
  sre_po_free(&b);
}

/* One state continued from the full projection at its neighbour (the generic path). */
static void one_state(void) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.p_max = 0.2;
  sr_model *m = model_with_or_exit("ip", &lim);
  CHECK(!sr_work_create(m, &w2), "%s", sr_errmsg());
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.path = 1;
  fixture_t F;
  CHECK(!fixture_open(&F, m, &o, 2, 0.5, 0.51, 21, 9, 1e-9), "%s", sr_errmsg());
  ivset T = {0};
  sr_ivs_push(&T, 0.3, 0.4);
  fixture_at(&F, 0);
  sre_state_t g = sre_grid_state(&F.E, 0);
  point_out_t nb = {0}, po = {0}, two = {0};
  nb.wit.ok = 0;
  CHECK(!sre_project(&F.wk, &g, &T, 0, NULL, &nb, &nb.wit, 0), "%s", sr_errmsg());
  CHECK(!sre_project(&F.wk, &g, &T, 1, NULL, &nb, NULL, 0), "%s", sr_errmsg());
  CHECK(nb.X[0].n == 1 && nb.X[1].n == 1, "the neighbour's pieces: %d, %d", nb.X[0].n, nb.X[1].n);
  fixture_at(&F, 1);
  long ev = F.wk.evals;
  CHECK(sre_contin_state(&F.wk, 1, &T, &nb, NULL, NULL, NULL, 1, &po) == 1, "continued: %s",
        sr_errmsg());
  double s = F.s[1];
  double xlo = ip_x_landing(s, 0.0, 0.4, 0.01, 1.5), xhi = ip_x_landing(s, 0.2, 0.3, 0.01, 1.5);
  CHECK(po.X[0].n == 1 && fabs(po.X[0].v[0].lo - xlo) < 1e-8 && fabs(po.X[0].v[0].hi - xhi) < 1e-8,
        "x [%.12g, %.12g], closed form [%.12g, %.12g]", po.X[0].n ? po.X[0].v[0].lo : NAN,
        po.X[0].n ? po.X[0].v[0].hi : NAN, xlo, xhi);
  CHECK(po.X[1].n == 1 && fabs(po.X[1].v[0].lo) < 1e-9 && fabs(po.X[1].v[0].hi - 0.2) < 1e-9,
        "p [%.12g, %.12g], want [0, 0.2]", po.X[1].n ? po.X[1].v[0].lo : NAN,
        po.X[1].n ? po.X[1].v[0].hi : NAN);
  int conf = fixture_ends_land(m, w2, s, &po, &T);
  CHECK(conf, "the witness and the ends' controls land in T");
  CHECK(F.wk.evals - ev > 0 && F.wk.evals - ev < F.E.M0 * F.E.M1,
        "fewer step maps than a scan: %ld", F.wk.evals - ev);
  /* the active sets of the ends, by hand on the two states' boxes: the neighbour's result
   * against itself moved to state 1 (box edges carried along) has none changed; an end moved
   * onto the box edge, the other control at an end moved off its bound, or another target
   * interval changes one */
  {
    const double *b0 = &F.E.box[0], *b1 = &F.E.box[4];
    point_out_t a = {0}, b = {0};
    double ulo[2] = {0.5 * (b0[0] + b0[1]), b0[2]}, uhi[2] = {0.6 * (b0[0] + b0[1]), b0[3]};
    sre_po_push(&a, 0, ulo[0], uhi[0], ulo, uhi, 0, 0);
    double vlo[2] = {ulo[0], b1[2]}, vhi[2] = {uhi[0], b1[3]};
    sre_po_push(&b, 0, vlo[0], vhi[0], vlo, vhi, 0, 0);
    CHECK(!sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "the same active sets");
    b.eu[0][3] = 0.5 * (b1[2] + b1[3]); /* the other control leaves its upper bound */
    CHECK(sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "the other control off its bound");
    b.eu[0][3] = b1[3];
    b.X[0].v[0].hi = b1[1]; /* the upper end meets the box edge */
    CHECK(sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "an end on the box edge");
    /* on the box edge, the other control leaving its bound there changes nothing: the end
     * is the edge */
    a.X[0].v[0].hi = b0[1];
    CHECK(!sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "on the edge with the other at its bound");
    b.eu[0][3] = 0.5 * (b1[2] + b1[3]);
    CHECK(!sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "on the edge, the other off its bound");
    b.eu[0][3] = b1[3];
    a.X[0].v[0].hi = uhi[0];
    b.X[0].v[0].hi = vhi[0];
    b.ej[0][1] = 1; /* another piece of the target */
    CHECK(sre_contin_kinds_change(&F.E, 1, &a, &b, 1), "another target interval");
    sre_po_free(&a);
    sre_po_free(&b);
  }
  /* two pieces whose ends start from the same controls continue into one another: the
   * structure did not persist */
  const double *e = nb.eu[0];
  sre_po_push(&two, 0, nb.X[0].v[0].lo, nb.X[0].v[0].hi, e, e + 2, nb.ej[0][0], nb.ej[0][1]);
  sre_po_push(&two, 0, nb.X[0].v[0].hi + 1.0, nb.X[0].v[0].hi + 2.0, e, e + 2, nb.ej[0][0],
              nb.ej[0][1]);
  CHECK(sre_contin_state(&F.wk, 1, &T, &two, NULL, NULL, NULL, 0, &po) == 0, "pieces that meet");
  /* an end whose target interval is not in T: not confirmed */
  nb.ej[0][1] = 5;
  CHECK(sre_contin_state(&F.wk, 1, &T, &nb, NULL, NULL, NULL, 0, &po) == 0, "an end not confirmed");
  sre_po_free(&nb);
  sre_po_free(&po);
  sre_po_free(&two);
  sr_ivs_free(&T);
  fixture_close(&F);
  sr_work_free(w2);
  sr_model_free(m);
}

/* The largest difference between the C_n and extended sets of a and b, or INFINITY where
 * their steps or pieces differ in number. */
static double regions_diff(const sr_regions *a, const sr_regions *b) {
  int na, nb;
  sr_regions_steps(a, &na);
  sr_regions_steps(b, &nb);
  if (na != nb) return INFINITY;
  const double *s;
  size_t N;
  sr_regions_grid(a, &s, &N);
  double d = 0.0;
  for (int n = 0; n <= na; ++n) {
    const double *x, *y;
    size_t cx, cy;
    sr_regions_C(a, n, &x, &cx);
    sr_regions_C(b, n, &y, &cy);
    if (cx != cy) return INFINITY;
    for (size_t k = 0; k < 2 * cx; ++k) d = fmax(d, fabs(x[k] - y[k]));
    for (int c = 0; c < 2 && n >= 1; ++c)
      for (size_t i = 0; i < N; ++i) {
        sr_regions_extended(a, n, c, i, &x, &cx);
        sr_regions_extended(b, n, c, i, &y, &cy);
        if (cx != cy) return INFINITY;
        for (size_t k = 0; k < 2 * cx; ++k) d = fmax(d, fabs(x[k] - y[k]));
      }
  }
  return d;
}

static void whole_engine(void) {
  sr_model *m = paper_ip_or_exit();
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.path = 1;
  o.grid = 25;
  o.kernel = 0;
  o.max_steps = 3;
  double t[2] = {0.3, 0.3};
  sr_regions *r0 = NULL, *r8 = NULL, *r5 = NULL, *r8t = NULL;
  CHECK(!sre_regions_compute_k(m, t, 1, &o, NULL, 0, &r0), "%s", sr_errmsg());
  CHECK(!sre_regions_compute_k(m, t, 1, &o, NULL, 8, &r8), "%s", sr_errmsg());
  CHECK(!sre_regions_compute_k(m, t, 1, &o, NULL, 5, &r5), "%s", sr_errmsg());
  o.threads = 2;
  CHECK(!sre_regions_compute_k(m, t, 1, &o, NULL, 8, &r8t), "%s", sr_errmsg());
  if (r0 && r8 && r5 && r8t) {
    long e0, e8, ep, un, b0, f0, b8, f8;
    sr_regions_stats(r0, &e0, &ep, &un);
    sr_regions_stats(r8, &e8, &ep, &un);
    sre_regions_contin(r0, &b0, &f0);
    sre_regions_contin(r8, &b8, &f8);
    printf("step maps: no continuation %ld, blocks of 8 %ld (%ld blocks continued, %ld in full)\n",
           e0, e8, b8, f8);
    CHECK(b0 == 0 && f0 == 0, "no blocks without continuation");
    CHECK(b8 > 0 && e8 < e0, "blocks continued (%ld) and fewer step maps (%ld vs %ld)", b8, e8, e0);
    double d8 = regions_diff(r0, r8), d5 = regions_diff(r0, r5), d85 = regions_diff(r8, r5);
    CHECK(d8 <= o.tol && d5 <= o.tol && d85 <= o.tol,
          "blocks of 8, 5 and none agree to tol: %g, %g, %g", d8, d5, d85);
    CHECK(regions_diff(r8, r8t) == 0.0, "the same bits on 1 and 2 threads");
    long e8t;
    sr_regions_stats(r8t, &e8t, &ep, &un);
    CHECK(e8t == e8, "the same step maps on 1 and 2 threads: %ld, %ld", e8, e8t);
  }
  sr_regions_free(r0);
  sr_regions_free(r8);
  sr_regions_free(r5);
  sr_regions_free(r8t);
  sr_model_free(m);
}

/* The default block: at most 32 grid states and at most 1/32 of the state interval. */
static void block_sizes(void) {
  CHECK(sre_contin_block(2001) == 32 && sre_contin_block(1000) == 31, "large grids");
  CHECK(sre_contin_block(300) == 9 && sre_contin_block(100) == 3, "a block spans <= 1/32");
  CHECK(sre_contin_block(65) == 2 && sre_contin_block(64) == 1 && sre_contin_block(0) == 0,
        "below 65 states no block of two");
}

/* The rule that keeps a continued end searched along the other control's bound, by hand: two
 * margins and the landing pair (NLopt's c <= 0 form), the step length's largest end (c 0, side
 * 1) with the push-off on its upper bound (q 1, at 1). Along the active constraint, moving the
 * push-off down takes the step length back when the constraint grows as the push-off falls. */
static void bound_by_hand(void) {
  double cv[4] = {-1.0, -1.0, 0.0, -0.1}, g[12] = {0};
  double margin = 1e-6, step = 1e-7, rate = SRE_CONTIN_RATE;
  g[3 * 2 + 0] = 1.0;  /* the landing's lower constraint grows with the step length */
  g[3 * 2 + 1] = -0.5; /* and as the push-off falls */
  CHECK(sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate), "the bound holds");
  g[3 * 2 + 1] = 0.5;
  CHECK(!sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate),
        "off the bound the step length grows: the whole box is searched");
  g[3 * 2 + 1] = -1e-5;
  CHECK(!sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate), "a gain below rate");
  g[3 * 2 + 1] = -0.5;
  /* a second active constraint: the compression margin, 0 along the whole bound (its rate
   * along the step length roundoff), growing off it: the bound still holds */
  cv[0] = -1e-12;
  g[0] = 1e-9;
  g[1] = 2.0;
  CHECK(sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate),
        "a second constraint that lets go off the bound");
  g[0] = 1.0; /* a second constraint that allows more off the bound than the first */
  g[1] = 0.3;
  CHECK(sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate),
        "the tighter one decides");
  g[1] = -2.0; /* one that forbids the step off the bound that the landing allows */
  g[3 * 2 + 1] = 0.5;
  CHECK(sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate),
        "the tighter one forbids what the other allows");
  g[1] = 0.0;
  g[0] = 0.0;
  g[3 * 2 + 1] = -0.5;
  cv[0] = -1.0;
  cv[2] = -1.0;
  CHECK(!sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate), "none active");
  cv[2] = 0.0;
  g[3 * 2 + 0] = -1.0;
  CHECK(!sre_contin_bound_holds(cv, g, 2, 0, 0, 1, 1, 1, margin, step, rate),
        "an inequality that does not hold the objective back");
  /* the smallest step length (side 0) with the push-off on its lower bound (at 0) */
  g[3 * 2 + 1] = 0.5;
  CHECK(sre_contin_bound_holds(cv, g, 2, 0, 0, 0, 1, 0, margin, step, rate),
        "the lower bound holds");
  g[3 * 2 + 1] = -0.5;
  CHECK(!sre_contin_bound_holds(cv, g, 2, 0, 0, 0, 1, 0, margin, step, rate),
        "the lower bound lets go");
  /* a point target: the landing is one equality, active whatever its gradient's sign */
  double pv[4] = {-1.0, -1.0, 0.0, 0.0};
  g[3 * 2 + 0] = -1.0;
  g[3 * 2 + 1] = 0.5;
  CHECK(sre_contin_bound_holds(pv, g, 2, 1, 0, 1, 1, 1, margin, step, rate), "point target: holds");
  g[3 * 2 + 1] = -0.5;
  CHECK(!sre_contin_bound_holds(pv, g, 2, 1, 0, 1, 1, 1, margin, step, rate),
        "point target: lets go");
  /* a constraint near active but with slack does not hold the end back: the landing lets
   * the step length grow off the bound, and a margin 0.05 from its bound (within a margin of
   * 0.1), growing as fast off the bound, leaves that room (without its slack it would forbid
   * the step: the bound would hold) */
  double sv[4] = {-0.05, -1.0, 0.0, -1.0}, h[12] = {0};
  h[3 * 2 + 0] = 1.0;
  h[3 * 2 + 1] = 1.0; /* the landing: the step length grows as the push-off falls */
  h[0] = 1.0;
  h[1] = -1.0; /* margin 0: it grows with the step length and as the push-off falls */
  CHECK(!sre_contin_bound_holds(sv, h, 2, 0, 0, 1, 1, 1, 0.1, 1e-3, rate),
        "a constraint with slack lets go");
  sv[0] = 0.0;
  CHECK(sre_contin_bound_holds(sv, h, 2, 0, 0, 1, 1, 1, 0.1, 1e-3, rate),
        "the same constraint active holds");
}

/* The trend of an end from the two states before, by hand. */
static void predict_by_hand(void) {
  double s[3] = {0.0, 0.1, 0.3}, box[12] = {0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1};
  engine_t E = {.s = s, .box = box, .N = 3};
  point_out_t a = {0}, b = {0};
  double u2[2] = {0.50, 0.20}, u1[2] = {0.51, 0.21}, up[2];
  sre_po_push(&b, 0, 0.1, u2[0], u2, u2, 0, 0); /* state 0 */
  sre_po_push(&a, 0, 0.1, u1[0], u1, u1, 0, 0); /* state 1 */
  CHECK(sre_contin_predict(&E, 2, &a, &b, 0, 0, 1, up) == 1 && fabs(up[0] - 0.53) < 1e-15 &&
            fabs(up[1] - 0.23) < 1e-15,
        "linear in the state: (%.17g, %.17g)", up[0], up[1]);
  CHECK(sre_contin_predict(&E, 2, &a, NULL, 0, 0, 1, up) == 0 && up[0] == u1[0] && up[1] == u1[1],
        "no state before: the neighbour's own");
  b.ej[0][1] = 1;
  CHECK(sre_contin_predict(&E, 2, &a, &b, 0, 0, 1, up) == 0 && up[0] == u1[0],
        "another target interval: no trend");
  b.ej[0][1] = 0;
  b.eu[0][2] = 0.4; /* a jump over 1/32 of the box */
  CHECK(sre_contin_predict(&E, 2, &a, &b, 0, 0, 1, up) == 0 && up[0] == u1[0], "a jump: no trend");
  sre_po_free(&a);
  sre_po_free(&b);
}

int main(void) {
  block_sizes();
  bound_by_hand();
  predict_by_hand();
  same_by_hand();
  one_state();
  whole_engine();
  DONE();
}
