/* The certificates through the C API: every extended region end has a witness at the end
 * (sr_regions_extended_ends) whose step, integrated again by sr_step, the engine's own rule
 * (sr_region_step_confirms) counts as landing in C_(n-1); the same step with the control moved
 * tol beyond the end does not, or leaves the control box; every end of C_n and of the kernel
 * (sr_regions_C_ends, sr_regions_kernel_ends) has a witness at the end landing in C_(n-1) (the
 * kernel's: in sr_regions_kernel_previous), or is the target's end, and the same controls
 * (clipped into the control box) from the state tol beyond it fail; the re-check model
 * (sr_model_recheck_create) gives the IP's closed-form step (eq. 5) on one step and refuses a
 * tolerance factor out of range. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "stepreach.h"

/* Whether the step (s, u) confirms a point of the set C (nc intervals) by the engine's rule. */
static int confirms(const sr_model *m, sr_work *w, double s, const double *u, const double *C,
                    size_t nc, double ctol, int *viable) {
  double q1, out[8], mg[16];
  int32_t fail;
  CHECK(sr_step(m, w, &s, u, &q1, out, mg, &fail) == SR_OK, "%s", sr_errmsg());
  *viable = fail == 0;
  for (size_t k = 0; k < nc; ++k) {
    int ok = 0;
    CHECK(sr_region_step_confirms(m, s, u, q1, mg, C[2 * k], C[2 * k + 1], ctol, &ok) == SR_OK,
          "%s", sr_errmsg());
    if (ok) return 1;
  }
  return 0;
}

static void check_brackets(const sr_model *m, sr_regions *r, double tol) {
  sr_work *w = NULL;
  CHECK(sr_work_create(m, &w) == SR_OK, "%s", sr_errmsg());
  int ns = 0, ends = 0, out_box = 0;
  sr_regions_steps(r, &ns);
  const double *s;
  size_t N;
  sr_regions_grid(r, &s, &N);
  double ctol = sr_region_ctol(tol);
  for (int n = 1; n <= ns; ++n) {
    const double *C;
    size_t nc;
    sr_regions_C(r, n - 1, &C, &nc);
    for (int c = 0; c < 2; ++c)
      for (size_t i = 0; i < N; ++i) {
        const double *iv, *u;
        size_t k, ku;
        CHECK(sr_regions_extended(r, n, c, i, &iv, &k) == SR_OK, "%s", sr_errmsg());
        CHECK(sr_regions_extended_ends(r, n, c, i, &u, &ku) == SR_OK && ku == k, "ends");
        double lo[2], hi[2];
        CHECK(sr_control_bounds(m, w, &s[i], lo, hi) == SR_OK, "%s", sr_errmsg());
        for (size_t p = 0; p < k; ++p)
          for (int side = 0; side < 2; ++side) {
            const double *uw = &u[4 * p + 2 * side];
            int viable;
            ++ends;
            CHECK(uw[c] == iv[2 * p + side], "n %d c %d i %zu: witness %.17g at end %.17g", n, c, i,
                  uw[c], iv[2 * p + side]);
            CHECK(confirms(m, w, s[i], uw, C, nc, ctol, &viable), "n %d c %d i %zu: witness", n, c,
                  i);
            double v[2] = {uw[0], uw[1]};
            v[c] += side ? tol : -tol;
            if (v[c] < lo[c] || v[c] > hi[c] || v[c] < 1e-9) {
              ++out_box;
              continue;
            }
            int in = confirms(m, w, s[i], v, C, nc, 0.0, &viable);
            CHECK(!(in && viable), "n %d c %d i %zu side %d: tol beyond the end still works", n, c,
                  i, side);
          }
      }
  }
  printf("%d ends, %d outside the control box\n", ends, out_box);
  CHECK(ends > 50 && out_box < ends, "ends %d", ends);
  sr_work_free(w);
}

/* The ends of one set S (ns intervals, ends w and kinds k, sr_regions_C_ends' layout): each
 * witness at its end lands in L (nl intervals) by the engine's rule; from the state tol beyond
 * the end, the same controls clipped into the box there are no viable step into L. */
static int check_set(const sr_model *m, sr_work *wk, const double *S, size_t ns, const double *w,
                     const int32_t *k, const double *L, size_t nl, double tol, double lo_s,
                     double hi_s, const char *what) {
  double ctol = sr_region_ctol(tol);
  int brackets = 0;
  for (size_t q = 0; q < 2 * ns; ++q) {
    const double *d = &w[3 * q];
    double e = S[q];
    int side = (int)(q % 2), viable;
    CHECK(k[q] == SR_END_WITNESS || k[q] == SR_END_BOUND, "%s end %zu: kind %d", what, q, k[q]);
    if (k[q] != SR_END_WITNESS) {
      CHECK(e == (side ? hi_s : lo_s) && isnan(d[0]), "%s end %zu: a bound %.17g", what, q, e);
      continue;
    }
    ++brackets;
    CHECK(d[0] == e, "%s end %zu: witness at %.17g, end %.17g", what, q, d[0], e);
    CHECK(confirms(m, wk, d[0], d + 1, L, nl, ctol, &viable), "%s end %zu: witness", what, q);
    double s = side ? e + tol : e - tol, lo[2], hi[2], u[2];
    if (s < lo_s || s > hi_s) continue; /* beyond the state interval: no state there */
    CHECK(sr_control_bounds(m, wk, &s, lo, hi) == SR_OK, "%s", sr_errmsg());
    for (int c = 0; c < 2; ++c) u[c] = fmin(fmax(d[1 + c], lo[c]), hi[c]);
    int in = confirms(m, wk, s, u, L, nl, 0.0, &viable);
    CHECK(!(in && viable), "%s end %zu: tol beyond %.17g still works", what, q, e);
  }
  return brackets;
}

static void check_set_ends(const sr_model *m, sr_regions *r, const sr_region_opts *o) {
  sr_work *wk = NULL;
  CHECK(sr_work_create(m, &wk) == SR_OK, "%s", sr_errmsg());
  int ns = 0, brackets = 0;
  sr_regions_steps(r, &ns);
  const double *S, *w, *L;
  const int32_t *k;
  size_t n_s, n_w, n_l;
  char what[32];
  for (int n = 0; n <= ns; ++n) {
    CHECK(sr_regions_C(r, n, &S, &n_s) == SR_OK, "%s", sr_errmsg());
    CHECK(sr_regions_C_ends(r, n, &w, &k, &n_w) == SR_OK && n_w == n_s, "C_%d ends", n);
    if (n == 0) {
      for (size_t q = 0; q < 2 * n_s; ++q)
        CHECK(k[q] == SR_END_TARGET && isnan(w[3 * q]), "C_0 end %zu: kind %d", q, k[q]);
      continue;
    }
    sr_regions_C(r, n - 1, &L, &n_l);
    snprintf(what, sizeof what, "C_%d", n);
    brackets += check_set(m, wk, S, n_s, w, k, L, n_l, o->tol, o->state_lo, o->state_hi, what);
  }
  int it;
  CHECK(sr_regions_kernel(r, &S, &n_s, &it) == SR_OK && n_s > 0, "kernel");
  CHECK(sr_regions_kernel_ends(r, &w, &k, &n_w) == SR_OK && n_w == n_s, "kernel ends");
  CHECK(sr_regions_kernel_previous(r, &L, &n_l) == SR_OK && n_l > 0, "kernel's previous");
  brackets += check_set(m, wk, S, n_s, w, k, L, n_l, o->tol, o->state_lo, o->state_hi, "kernel");
  printf("%d ends of C_n and of the kernel with a witness\n", brackets);
  CHECK(brackets >= 2 * ns, "brackets %d", brackets);
  /* the accessors' arguments */
  CHECK(sr_regions_C_ends(r, ns + 1, &w, &k, &n_w) == SR_EINVAL && strstr(sr_errmsg(), "n must"),
        "n out of range: %s", sr_errmsg());
  CHECK(sr_regions_C_ends(r, 0, &w, NULL, &n_w) == SR_EINVAL, "kind NULL");
  CHECK(sr_regions_kernel_ends(NULL, &w, &k, &n_w) == SR_EINVAL, "regions NULL");
  CHECK(sr_regions_kernel_previous(r, NULL, &n_l) == SR_EINVAL, "iv NULL");
  sr_work_free(wk);
}

int main(void) {
  sr_model *m = paper_ip_or_exit();
  sr_region_opts o = opts_with(10, 3);
  o.kernel = 0;
  double target[2] = {0.25, 0.35};
  sr_regions *r = NULL;
  CHECK(sr_regions_compute(m, target, 1, &o, NULL, &r) == SR_OK, "%s", sr_errmsg());
  if (r) check_brackets(m, r, o.tol);
  sr_regions_free(r);
  /* the ends of C_n and of the kernel, for the band and the point target */
  double point[2] = {0.3, 0.3};
  for (int t = 0; t < 2; ++t) {
    o.kernel = 1;
    r = NULL;
    CHECK(sr_regions_compute(m, t ? point : target, 1, &o, NULL, &r) == SR_OK, "%s", sr_errmsg());
    if (r) check_set_ends(m, r, &o);
    sr_regions_free(r);
  }

  /* the re-check model: BDF, tolerances x0.01; one step against eq. 5 */
  sr_model *b = NULL;
  CHECK(sr_model_recheck_create(m, 0.0, &b) == SR_EINVAL && strstr(sr_errmsg(), "tol_factor"),
        "tol_factor 0 refused: %s", sr_errmsg());
  CHECK(sr_model_recheck_create(m, 0.01, &b) == SR_OK, "%s", sr_errmsg());
  sr_tolerances t;
  CHECK(sr_model_tolerances(b, &t) == SR_OK && t.rtol == 1e-15, "rtol %g", t.rtol);
  sr_work *w = NULL;
  CHECK(sr_work_create(b, &w) == SR_OK, "%s", sr_errmsg());
  double th0 = 0.5, u[2] = {0.7, 0.1}, q1, out[8], mg[16];
  int32_t fail;
  CHECK(sr_step(b, w, &th0, u, &q1, out, mg, &fail) == SR_OK && fail == 0, "%s", sr_errmsg());
  /* eq. 5: rate_minus^2 = th0^2 + 2 - 2 cos a; rate_plus = rate_minus cos 2a + p sin 2a;
   * theta1^2 = rate_plus^2 - 2 + 2 cos a */
  double a = asin(u[0] / 2), rm = sqrt(th0 * th0 + 2 - 2 * cos(a));
  double rp = rm * cos(2 * a) + u[1] * sin(2 * a), th1 = sqrt(rp * rp - 2 + 2 * cos(a));
  CHECK(fabs(q1 - th1) < 1e-12, "BDF theta1 %.17g, eq. 5 %.17g", q1, th1);
  sr_work_free(w);
  sr_model_free(b);
  sr_model_free(m);
  DONE();
}
