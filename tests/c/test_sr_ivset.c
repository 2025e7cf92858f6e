/* Interval sets (csrc/regions/sr_ivset.c) against an independent oracle: random sets of
 * intervals with dyadic ends (exact in binary), membership tested point by point against the
 * list of pairs they were made from, lengths by inclusion-exclusion, and hand-computed sets. */
#include "check.h"
#include "sr_ivset.h"

#define NP 6 /* pairs per random set */

typedef struct {
  double t[2 * NP];
  size_t n;
} pairs_t;

/* n random pairs with ends k/16, k in [0, 64], each lo <= hi, in random order */
static pairs_t rand_pairs(void) {
  pairs_t p;
  p.n = 1 + (size_t)(urand() * NP);
  for (size_t k = 0; k < p.n; ++k) {
    double a = floor(urand() * 65.0) / 16.0, b = floor(urand() * 65.0) / 16.0;
    p.t[2 * k] = fmin(a, b);
    p.t[2 * k + 1] = fmax(a, b);
  }
  return p;
}

static int pairs_hold(const pairs_t *p, double q) {
  for (size_t k = 0; k < p->n; ++k)
    if (p->t[2 * k] <= q && q <= p->t[2 * k + 1]) return 1;
  return 0;
}

/* sorted, disjoint (with a gap), each lo <= hi */
static int well_formed(const ivset *s) {
  for (int i = 0; i < s->n; ++i) {
    if (!(s->v[i].lo <= s->v[i].hi)) return 0;
    if (i > 0 && !(s->v[i - 1].hi < s->v[i].lo)) return 0;
  }
  return 1;
}

static double length(const ivset *s) {
  double L = 0.0;
  for (int i = 0; i < s->n; ++i) L += s->v[i].hi - s->v[i].lo;
  return L;
}

/* membership at every end k/16 and every midpoint (2k + 1)/32 of [-1, 5] */
#define FOR_SAMPLES(q)                \
  for (int k_ = -64; k_ <= 320; ++k_) \
    for (double q = k_ / 64.0; q == k_ / 64.0; q = 1e9)

static void test_from_pairs_and_membership(void) {
  for (int trial = 0; trial < 300; ++trial) {
    pairs_t p = rand_pairs();
    ivset s = {0};
    CHECK(sr_ivs_from_pairs(p.t, p.n, &s) == 0, "from_pairs");
    CHECK(well_formed(&s), "trial %d: from_pairs gives sorted disjoint intervals", trial);
    int bad = 0;
    FOR_SAMPLES(q) bad += sr_ivs_contains(&s, q) != pairs_hold(&p, q);
    CHECK(bad == 0, "trial %d: membership differs from the pairs' at %d samples", trial, bad);
    sr_ivs_free(&s);
  }
}

/* two random pair lists and their sets */
static void two_random_sets(pairs_t *pa, ivset *a, pairs_t *pb, ivset *b) {
  *pa = rand_pairs();
  *pb = rand_pairs();
  CHECK(!sr_ivs_from_pairs(pa->t, pa->n, a) && !sr_ivs_from_pairs(pb->t, pb->n, b), "sets");
}

static void test_union_intersection(void) {
  for (int trial = 0; trial < 300; ++trial) {
    pairs_t pa, pb;
    ivset a = {0}, b = {0}, u = {0}, x = {0};
    two_random_sets(&pa, &a, &pb, &b);
    CHECK(!sr_ivs_union(&a, &b, &u) && !sr_ivs_intersect(&a, &b, &x), "union, intersection");
    CHECK(well_formed(&u) && well_formed(&x), "trial %d: results well formed", trial);
    int bu = 0, bx = 0;
    FOR_SAMPLES(q) {
      int ia = pairs_hold(&pa, q), ib = pairs_hold(&pb, q);
      bu += sr_ivs_contains(&u, q) != (ia || ib);
      bx += sr_ivs_contains(&x, q) != (ia && ib);
    }
    CHECK(bu == 0 && bx == 0, "trial %d: union off at %d, intersection at %d samples", trial, bu,
          bx);
    /* inclusion-exclusion, exact with dyadic ends */
    CHECK(length(&u) + length(&x) == length(&a) + length(&b),
          "trial %d: |a u b| + |a n b| = %g, |a| + |b| = %g", trial, length(&u) + length(&x),
          length(&a) + length(&b));
    sr_ivs_free(&a);
    sr_ivs_free(&b);
    sr_ivs_free(&u);
    sr_ivs_free(&x);
  }
}

static void test_new_part(void) {
  for (int trial = 0; trial < 300; ++trial) {
    pairs_t pn, pc;
    ivset tn = {0}, c = {0}, tp = {0}, d = {0};
    two_random_sets(&pn, &tn, &pc, &c);
    CHECK(!sr_ivs_intersect(&tn, &c, &tp), "Tp within Tn");
    CHECK(!sr_ivs_new_part(&tn, &tp, &d), "new part");
    CHECK(well_formed(&d), "trial %d: new part well formed", trial);
    int bad = 0;
    /* off the ends (midpoints of the 1/64 cells): in D iff in Tn and not in Tp */
    for (int k = -64; k < 320; ++k) {
      double q = (k + 0.5) / 64.0;
      bad += sr_ivs_contains(&d, q) != (sr_ivs_contains(&tn, q) && !sr_ivs_contains(&tp, q));
    }
    CHECK(bad == 0, "trial %d: new part off at %d samples", trial, bad);
    CHECK(length(&d) + length(&tp) == length(&tn), "trial %d: |D| + |Tp| = %g != |Tn| = %g", trial,
          length(&d) + length(&tp), length(&tn));
    sr_ivs_free(&tn);
    sr_ivs_free(&c);
    sr_ivs_free(&tp);
    sr_ivs_free(&d);
  }
}

/* The join's sources: each joined interval's lo and hi are those of the input intervals it
 * names, its lo source is the first input it covers and its hi source the one reaching
 * furthest; with a gap of 0 only overlapping or touching inputs join. */
static void test_join_close_src(void) {
  for (int trial = 0; trial < 300; ++trial) {
    pairs_t p = rand_pairs();
    ivset a = {0}, b = {0};
    double g = floor(urand() * 8.0) / 16.0;
    CHECK(!sr_ivs_from_pairs(p.t, p.n, &a) && !sr_ivs_copy(&a, &b), "set");
    int lo[64], hi[64], ok = a.n <= 64;
    if (!ok) continue;
    sr_ivs_join_close_src(&b, g, lo, hi);
    ivset c = {0};
    CHECK(!sr_ivs_copy(&a, &c), "copy");
    sr_ivs_join_close(&c, g);
    ok = sr_ivs_close(&b, &c, 0.0);
    ok = ok && (b.n == 0 || lo[0] == 0);
    for (int k = 0; ok && k < b.n; ++k) {
      int end = k + 1 < b.n ? lo[k + 1] : a.n; /* inputs lo[k] .. end - 1 joined into k */
      ok = b.v[k].lo == a.v[lo[k]].lo && b.v[k].hi == a.v[hi[k]].hi && lo[k] <= hi[k];
      ok = ok && hi[k] < end;
      for (int i = lo[k]; ok && i < end; ++i) ok = a.v[i].lo >= b.v[k].lo && a.v[i].hi <= b.v[k].hi;
    }
    CHECK(ok, "trial %d: the sources of the join within %g", trial, g);
    sr_ivs_free(&a);
    sr_ivs_free(&b);
    sr_ivs_free(&c);
  }
  ivset e = {0};
  sr_ivs_join_close_src(&e, 1.0, NULL, NULL);
  CHECK(e.n == 0, "an empty set stays empty");
}

static void test_join_close(void) {
  double t[] = {0.0, 1.0, 1.0625, 2.0, 3.0, 4.0, 4.25, 5.0};
  ivset s = {0}, j = {0};
  CHECK(!sr_ivs_from_pairs(t, 4, &s), "set");
  CHECK(!sr_ivs_copy(&s, &j), "copy");
  sr_ivs_join_close(&j, 0.125); /* joins the 1/16 gap only */
  CHECK(j.n == 3 && j.v[0].lo == 0.0 && j.v[0].hi == 2.0 && j.v[1].lo == 3.0 && j.v[2].lo == 4.25,
        "join within 1/8: n = %d", j.n);
  CHECK(!sr_ivs_copy(&s, &j), "copy");
  sr_ivs_join_close(&j, 0.25); /* a gap of exactly the tolerance is joined too */
  CHECK(j.n == 2 && j.v[1].lo == 3.0 && j.v[1].hi == 5.0, "join within 1/4: n = %d", j.n);
  CHECK(!sr_ivs_copy(&s, &j), "copy");
  sr_ivs_join_close(&j, 0.03125);
  CHECK(sr_ivs_close(&j, &s, 0.0), "no gap within 1/32: unchanged");
  /* random sets: after joining within g every gap is wider than g, the set only grows, and by
   * exactly the gaps it closed */
  for (int trial = 0; trial < 300; ++trial) {
    pairs_t p = rand_pairs();
    ivset a = {0}, b = {0};
    double g = floor(urand() * 8.0) / 16.0, closed = 0.0;
    CHECK(!sr_ivs_from_pairs(p.t, p.n, &a) && !sr_ivs_copy(&a, &b), "set");
    for (int i = 1; i < a.n; ++i)
      if (a.v[i].lo - a.v[i - 1].hi <= g) closed += a.v[i].lo - a.v[i - 1].hi;
    sr_ivs_join_close(&b, g);
    int ok = well_formed(&b);
    for (int i = 1; i < b.n; ++i) ok = ok && b.v[i].lo - b.v[i - 1].hi > g;
    int lost = 0;
    FOR_SAMPLES(q) lost += pairs_hold(&p, q) && !sr_ivs_contains(&b, q);
    CHECK(ok && lost == 0, "trial %d: joined set keeps gaps > %g and every member", trial, g);
    CHECK(length(&b) == length(&a) + closed, "trial %d: grew by %g, closed gaps %g", trial,
          length(&b) - length(&a), closed);
    sr_ivs_free(&a);
    sr_ivs_free(&b);
  }
  sr_ivs_free(&s);
  sr_ivs_free(&j);
}

static void test_queries(void) {
  double t[] = {3.0, 4.0, 0.0, 1.0}; /* pairs out of order */
  ivset s = {0}, p = {0};
  CHECK(!sr_ivs_from_pairs(t, 2, &s) && s.n == 2 && s.v[0].lo == 0.0, "sorted by from_pairs");
  /* push merges what meets the last interval, keeps a gap apart */
  CHECK(!sr_ivs_push(&p, 0.0, 1.0) && !sr_ivs_push(&p, 1.0, 2.0) && p.n == 1 && p.v[0].hi == 2.0,
        "push: [0,1] and [1,2] are [0,2]");
  CHECK(!sr_ivs_push(&p, 2.5, 3.0) && p.n == 2, "push: [2.5,3] apart");
  CHECK(sr_ivs_meets(&s, 1.0, 2.0) == 0 && sr_ivs_meets(&s, 1.5, 2.5) == -1 &&
            sr_ivs_meets(&s, 2.0, 3.5) == 1,
        "meets (closed)");
  CHECK(sr_ivs_covers(&s, 3.1, 3.9, 0.0) && !sr_ivs_covers(&s, 0.5, 3.5, 0.0) &&
            !sr_ivs_covers(&s, 2.875, 4.0, 0.0625) && sr_ivs_covers(&s, 2.875, 4.0, 0.125),
        "covers: one interval, up to tol at the ends");
  CHECK(!sr_ivs_meets_open(&s, 1.0, 3.0, 0.0) && sr_ivs_meets_open(&s, 0.5, 3.0, 0.0) &&
            !sr_ivs_meets_open(&s, 0.5, 3.0, 0.6),
        "meets_open: touching ends do not meet");
  /* remap: the interval of the larger set that holds one of the smaller's */
  double tn[] = {0.0, 2.0, 3.0, 5.0}, tp[] = {3.5, 4.0, 0.5, 1.0};
  ivset n = {0}, q = {0};
  CHECK(!sr_ivs_from_pairs(tn, 2, &n) && !sr_ivs_from_pairs(tp, 2, &q), "sets");
  CHECK(sr_ivs_remap(0, &q, &n) == 0 && sr_ivs_remap(1, &q, &n) == 1 &&
            sr_ivs_remap(2, &q, &n) == -1 && sr_ivs_remap(-1, &q, &n) == -1,
        "remap");
  /* close: as many intervals, each end within tol */
  ivset one = {0};
  CHECK(!sr_ivs_push(&one, 0.0, 5.0), "push");
  CHECK(sr_ivs_close(&n, &n, 0.0) && !sr_ivs_close(&n, &one, 10.0) && !sr_ivs_close(&n, &s, 0.5) &&
            sr_ivs_close(&n, &s, 1.0),
        "close");
  sr_ivs_free(&one);
  sr_ivs_free(&s);
  sr_ivs_free(&p);
  sr_ivs_free(&n);
  sr_ivs_free(&q);
}

int main(void) {
  test_from_pairs_and_membership();
  test_union_intersection();
  test_new_part();
  test_join_close();
  test_join_close_src();
  test_queries();
  DONE();
}
