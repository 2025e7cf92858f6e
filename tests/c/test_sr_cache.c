/* The kept probe scans (csrc/regions/sr_cache.c): a scan comes back bitwise as it was put,
 * found by its state's bits only (not by a state equal in value, -0.0 for 0.0, nor by a
 * neighbour one ulp away), the ring keeps the last ones (the oldest makes room), and its size
 * follows the memory bound. */
#include "check.h"
#include "sr_cache.h"

#define CELLS 6

static void fill(double s, double *box, unsigned char *v, double *q) {
  for (int k = 0; k < 4; ++k) box[k] = s + k;
  for (int k = 0; k < CELLS; ++k) {
    v[k] = (unsigned char)(((int)(s * 8.0) + k) % 2);
    q[k] = s * 10.0 + k / 7.0;
  }
}

static int same_as_put(const sre_scans_t *C, double s) {
  double box[4], q[CELLS], box2[4], q2[CELLS];
  unsigned char v[CELLS], v2[CELLS];
  int k = sre_scans_find(C, s);
  if (k < 0) return 0;
  fill(s, box, v, q);
  sre_scans_get(C, k, box2, v2, q2);
  return !memcmp(box, box2, sizeof box) && !memcmp(v, v2, sizeof v) && !memcmp(q, q2, sizeof q);
}

int main(void) {
  sre_scans_t C;
  CHECK(!sre_scans_init(&C, CELLS), "init");
  CHECK(C.most == SRE_PROBE_SCANS, "a small scan: the ring holds %d, got %d", SRE_PROBE_SCANS,
        C.most);
  CHECK(sre_scans_find(&C, 0.5) < 0, "empty");
  double box[4], q[CELLS];
  unsigned char v[CELLS];
  fill(0.0, box, v, q);
  CHECK(!sre_scans_put(&C, 0.0, box, v, q), "put 0");
  CHECK(same_as_put(&C, 0.0), "0.0 back bitwise");
  CHECK(sre_scans_find(&C, -0.0) < 0, "-0.0 is another state's bits");
  CHECK(sre_scans_find(&C, nextafter(0.0, 1.0)) < 0, "one ulp away: not found");
  /* the ring: after SRE_PROBE_SCANS more, the first is gone and the last ones are kept */
  int ok = 1;
  for (int k = 1; k <= SRE_PROBE_SCANS; ++k) {
    double s = k / 1024.0;
    fill(s, box, v, q);
    ok &= !sre_scans_put(&C, s, box, v, q);
  }
  CHECK(ok, "puts");
  CHECK(C.n == SRE_PROBE_SCANS, "full ring: %d", C.n);
  CHECK(sre_scans_find(&C, 0.0) < 0, "the oldest made room");
  int all = 1;
  for (int k = 1; k <= SRE_PROBE_SCANS; ++k) all &= same_as_put(&C, k / 1024.0);
  CHECK(all, "the last %d kept, bitwise", SRE_PROBE_SCANS);
  /* one more: the next oldest (1/1024) goes */
  fill(2.0, box, v, q);
  CHECK(!sre_scans_put(&C, 2.0, box, v, q) && same_as_put(&C, 2.0), "put 2");
  CHECK(sre_scans_find(&C, 1.0 / 1024.0) < 0 && same_as_put(&C, 2.0 / 1024.0), "ring order");
  sre_scans_free(&C);
  /* a scan of a million cells: the ring holds what fits in the memory bound, at least one */
  CHECK(!sre_scans_init(&C, 1000000), "init big");
  int fit = (int)(SRE_PROBE_SCANS_MB * 1048576.0 / (1000000.0 * 9.0 + 40.0));
  CHECK(C.most == (fit >= 1 ? fit : 1), "big: %d, want %d", C.most, fit);
  sre_scans_free(&C);
  CHECK(!sre_scans_init(&C, (size_t)1 << 40) && C.most == 1, "huge: one at least");
  sre_scans_free(&C);
  DONE();
}
