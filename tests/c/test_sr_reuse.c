/* Reuse across steps (csrc/regions/sr_reuse.c): which noted ends stand for a grown target
 * (against the rule written out by hand: the landing lies in the target, and at each end of
 * the search's interval either q|q| differs by more than the margin or the end did not move),
 * the lookup by bracket, the starts noted bitwise, the carry-over from one projection of a
 * state to the next, and that one state's notes never show at another. */
#include "check.h"
#include "sr_reuse.h"

static double sq(double q) {
  return q * fabs(q);
}

/* The rule, written independently of sr_reuse.c: the index of T's interval holding q1 if the
 * end found for [a, b] stands, else -1. */
static int stands(const ivset *T, double q1, double a, double b, double margin) {
  for (int j = 0; j < T->n; ++j) {
    double A = T->v[j].lo, B = T->v[j].hi;
    if (q1 < A || q1 > B) continue;
    int lo_ok = sq(q1) - sq(a) > margin || A == a;
    int hi_ok = sq(b) - sq(q1) > margin || B == b;
    return lo_ok && hi_ok ? j : -1;
  }
  return -1;
}

int main(void) {
  /* the search was for [0.25, 0.5]; the grown target moved 0.25 out to 0.125 and kept 0.5 */
  double t[] = {0.0, 0.0625, 0.125, 0.5, 0.75, 1.0};
  ivset T = {0};
  CHECK(!sr_ivs_from_pairs(t, 3, &T), "target");
  double m = 1e-3;
  /* by hand: inside by more than the margin at both ends: stands, in interval 1 */
  CHECK(sre_reuse_valid(&T, 0.375, 0.25, 0.5, m) == 1, "inactive landing stands");
  /* at the end 0.25, which moved: the landing was active there */
  CHECK(sre_reuse_valid(&T, 0.25, 0.25, 0.5, m) == -1, "active at a moved end");
  CHECK(sre_reuse_valid(&T, 0.25 + 1e-4, 0.25, 0.5, m) == -1, "within the margin of a moved end");
  /* at the end 0.5, which did not move: stands */
  CHECK(sre_reuse_valid(&T, 0.5, 0.25, 0.5, m) == 1, "active at an end that stayed");
  /* a landing outside the target (never, for a grown one) does not stand */
  CHECK(sre_reuse_valid(&T, 0.6, 0.25, 0.5, m) == -1, "outside the target");
  /* a point target that grew: the landing was active at both ends, which moved */
  CHECK(sre_reuse_valid(&T, 0.3, 0.3, 0.3, m) == -1, "point target");
  /* against the rule, on a grid of landings and intervals */
  int agree = 1;
  for (int k = 0; k <= 64; ++k)
    for (int ia = 0; ia <= 8; ++ia)
      for (int ib = ia; ib <= 8; ++ib) {
        double q1 = k / 64.0, a = ia / 8.0, b = ib / 8.0;
        if (q1 < a || q1 > b) continue;
        agree &= sre_reuse_valid(&T, q1, a, b, m) == stands(&T, q1, a, b, m);
      }
  CHECK(agree, "sre_reuse_valid follows the rule on the grid");

  sre_reuse_t R;
  CHECK(!sre_reuse_alloc(&R, 3), "alloc");
  double st[4] = {0.1, 0.2, 0.3, 0.4}, u[2] = {0.15, 0.35};
  int j = -7;
  /* a first projection of state 1 notes an end; nothing can be taken before the next one */
  sre_reuse_begin(&R, 1);
  CHECK(!sre_reuse_note(&R, 1, 0, 1, 5, 2, st, u, 0.375, 0.25, 0.5), "note");
  CHECK(!sre_reuse_get(&R, 1, 0, 1, 5, &T, m, &j), "not before the next projection");
  /* the same bracket noted twice: the first answer stands */
  double u2[2] = {9.0, 9.0};
  CHECK(!sre_reuse_note(&R, 1, 0, 1, 5, 2, st, u2, 0.375, 0.25, 0.5), "note again");
  /* the next projection of state 1 finds it by its bracket only */
  sre_reuse_begin(&R, 1);
  const sre_endrec_t *r = sre_reuse_get(&R, 1, 0, 1, 5, &T, m, &j);
  CHECK(r && r->u[0] == 0.15 && r->u[1] == 0.35 && j == 1, "found with its interval in T");
  CHECK(!sre_reuse_get(&R, 1, 1, 1, 5, &T, m, &j), "another control");
  CHECK(!sre_reuse_get(&R, 1, 0, 0, 5, &T, m, &j), "another side");
  CHECK(!sre_reuse_get(&R, 1, 0, 1, 6, &T, m, &j), "another bracket");
  CHECK(!sre_reuse_get(&R, 0, 0, 1, 5, &T, m, &j) && !sre_reuse_get(&R, 2, 0, 1, 5, &T, m, &j),
        "another state");
  CHECK(!sre_reuse_get(&R, 3, 0, 1, 5, &T, m, &j), "beyond the states");
  /* the starts bitwise: 0.1 + tiny is another start */
  double other[2] = {0.1, nextafter(0.2, 1.0)};
  CHECK(r && sre_reuse_had_start(r, &st[0]) && sre_reuse_had_start(r, &st[2]) &&
            !sre_reuse_had_start(r, other),
        "starts bitwise");
  /* a noted end whose landing was active at a moved end is not given */
  sre_reuse_begin(&R, 2);
  CHECK(!sre_reuse_note(&R, 2, 1, 0, 3, 1, st, u, 0.25, 0.25, 0.5), "note active");
  sre_reuse_begin(&R, 2);
  CHECK(!sre_reuse_get(&R, 2, 1, 0, 3, &T, m, &j), "active at a moved end: not given");
  /* margin < 0: landing in T is enough (a point that confirms a box edge) */
  CHECK(sre_reuse_get(&R, 2, 1, 0, 3, &T, -1.0, &j) && j == 1, "edge: lands in T");
  /* a projection of state 2 that notes nothing leaves nothing for the one after it */
  sre_reuse_begin(&R, 2);
  CHECK(!sre_reuse_get(&R, 2, 1, 0, 3, &T, -1.0, &j), "gone after a projection without it");
  /* state 1 not projected again: its notes are kept (its result stands as it was) */
  CHECK(sre_reuse_get(&R, 1, 0, 1, 5, &T, m, &j) != NULL, "kept while not projected");
  /* too many starts: not noted */
  double many[2 * (SRE_REUSE_STARTS + 1)] = {0};
  sre_reuse_begin(&R, 0);
  CHECK(!sre_reuse_note(&R, 0, 0, 0, 0, SRE_REUSE_STARTS + 1, many, u, 0.375, 0.25, 0.5),
        "too many starts");
  sre_reuse_begin(&R, 0);
  CHECK(!sre_reuse_get(&R, 0, 0, 0, 0, &T, m, &j), "too many starts: nothing noted");
  sre_reuse_free(&R);
  sr_ivs_free(&T);
  DONE();
}
