/* The join with the previous step (sre_po_union_prev, csrc/regions/sr_repair.c) on random
 * per-state results with dyadic ends, against an independent oracle: each projection becomes
 * the union of this step's and the previous step's pieces (membership point by point), every
 * end of the result carries the confirmed controls of a piece that ends there (each piece's
 * controls are made to name its end and its step), the previous step's target intervals are
 * renumbered in the new target, and a missing witness is taken from the previous step. */
#include "check.h"
#include "sr_project.h"
#include "sr_repair.h"

#define NP 5

typedef struct {
  double lo[NP], hi[NP];
  int n;
} pieces_t;

/* n sorted disjoint pieces with ends k/16 */
static pieces_t rand_pieces(void) {
  pieces_t p = {.n = 0};
  double at = floor(urand() * 8.0) / 16.0;
  int n = (int)(urand() * NP);
  for (int k = 0; k < n; ++k) {
    double lo = at, hi = lo + floor(urand() * 8.0) / 16.0;
    p.lo[p.n] = lo;
    p.hi[p.n++] = hi;
    at = hi + (1.0 + floor(urand() * 8.0)) / 16.0;
  }
  return p;
}

static int pieces_hold(const pieces_t *p, double q) {
  for (int k = 0; k < p->n; ++k)
    if (p->lo[k] <= q && q <= p->hi[k]) return 1;
  return 0;
}

/* control c's pieces into o; the controls at an end are (end, step), its interval j */
static void fill(point_out_t *o, int c, const pieces_t *p, double step, int j) {
  for (int k = 0; k < p->n; ++k) {
    double ulo[2] = {p->lo[k], step}, uhi[2] = {p->hi[k], step};
    CHECK(!sre_po_push(o, c, p->lo[k], p->hi[k], ulo, uhi, j, j), "push");
  }
}

int main(void) {
  /* Tp within Tn: Tp's interval 0 lies in Tn's 0, its interval 1 in Tn's 2 */
  double tp[] = {1.0, 2.0, 4.0, 5.0}, tn[] = {0.0, 2.5, 3.0, 3.5, 3.875, 6.0};
  ivset Tp = {0}, Tn = {0};
  CHECK(!sr_ivs_from_pairs(tp, 2, &Tp) && !sr_ivs_from_pairs(tn, 3, &Tn), "targets");
  for (int trial = 0; trial < 400; ++trial) {
    point_out_t o = {0}, pv = {0};
    pieces_t a[2], b[2];
    int jprev = (int)(urand() * 2.0); /* the previous step's interval, in Tp */
    for (int c = 0; c < 2; ++c) {
      a[c] = rand_pieces();
      b[c] = rand_pieces();
      fill(&o, c, &a[c], 0.0, 1);
      fill(&pv, c, &b[c], 1.0, jprev);
    }
    int own_wit = trial % 3 == 0;
    o.wit.ok = own_wit;
    o.wit.j = 1;
    pv.wit = (witness_t){.u = {0.25, 0.5}, .j = trial % 5 == 1 ? 7 : jprev, .ok = 1};
    CHECK(!sre_po_union_prev(&o, &pv, &Tp, &Tn), "union");
    int jnew = jprev ? 2 : 0;
    for (int c = 0; c < 2; ++c) {
      int bad = 0;
      for (int k = -16; k <= 160; ++k) {
        double q = k / 32.0;
        bad += sr_ivs_contains(&o.X[c], q) != (pieces_hold(&a[c], q) || pieces_hold(&b[c], q));
      }
      CHECK(bad == 0, "trial %d control %d: the joined set is off at %d samples", trial, c, bad);
      int ends_ok = 1;
      for (int k = 0; k < o.X[c].n; ++k)
        for (int e = 0; e < 2; ++e) {
          double end = e ? o.X[c].v[k].hi : o.X[c].v[k].lo;
          const double *u = &o.eu[c][4 * k + 2 * e];
          int j = o.ej[c][2 * k + e];
          const pieces_t *from = u[1] == 0.0 ? &a[c] : &b[c];
          int found = 0;
          for (int r = 0; r < from->n && !found; ++r)
            found = (e ? from->hi[r] : from->lo[r]) == end;
          /* the end's controls name it, and a previous end's interval is renumbered in Tn */
          ends_ok = ends_ok && u[0] == end && found && j == (u[1] == 0.0 ? 1 : jnew);
        }
      CHECK(ends_ok, "trial %d control %d: an end carries another end's controls or interval",
            trial, c);
    }
    if (own_wit)
      CHECK(o.wit.ok && o.wit.j == 1, "trial %d: the own witness stays", trial);
    else if (trial % 5 == 1) /* an interval that is not in Tp: no witness */
      CHECK(!o.wit.ok, "trial %d: a witness whose interval does not map is dropped", trial);
    else
      CHECK(o.wit.ok && o.wit.j == jnew && o.wit.u[0] == 0.25,
            "trial %d: the previous witness, renumbered", trial);
    sre_po_free(&o);
    sre_po_free(&pv);
  }
  sr_ivs_free(&Tp);
  sr_ivs_free(&Tn);
  DONE();
}
