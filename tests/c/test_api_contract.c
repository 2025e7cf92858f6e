/* The public API's contracts that a C caller relies on: calls from threads with small stacks,
 * argument checks that come before the arguments are read, options that are checked or
 * ignored as documented, and what sr_regions_converged and a controls result report. */
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "stepreach.h"

static sr_model *fig3(void) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.p_max = 0.25;
  lim.t_min = 0.5;
  sr_model *m = NULL;
  if (sr_model_create(&m, "ip", NULL, 0, &lim, NULL)) return NULL;
  return m;
}

static sr_region_opts small_opts(void) {
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.grid = 6;
  o.max_steps = 2;
  o.scan[0] = o.scan[1] = 8;
  o.kernel = 0;
  return o;
}

/* a batch and a region computation on a thread with a 64 KiB stack (musl's default is
 * 128 KiB): every per-thread array of the library is on the heap */
static int small_stack_status[2];
static void *small_stack_body(void *arg) {
  sr_model *m = arg;
  double q0[3] = {0.3, 0.5, 0.7}, u[6] = {0.5, 0.1, 0.6, 0.1, 0.4, 0.0}, q1[3];
  int32_t f[3];
  small_stack_status[0] = sr_step_batch(m, 3, q0, u, 1, q1, NULL, NULL, f);
  sr_region_opts o = small_opts();
  double tg[2] = {0.3, 0.3};
  sr_regions *r = NULL;
  small_stack_status[1] = sr_regions_compute(m, tg, 1, &o, NULL, &r);
  sr_regions_free(r);
  return NULL;
}

int main(void) {
  sr_model *m = fig3();
  CHECK(m != NULL, "model: %s", sr_errmsg());
  if (!m) DONE();

  pthread_attr_t a;
  pthread_attr_init(&a);
  pthread_attr_setstacksize(&a, 64 * 1024);
  pthread_t t;
  int pc = pthread_create(&t, &a, small_stack_body, m);
  CHECK(pc == 0, "pthread_create: %d", pc);
  if (pc == 0) {
    pthread_join(t, NULL);
    CHECK(small_stack_status[0] == SR_OK, "batch on a 64 KiB stack: %d", small_stack_status[0]);
    CHECK(small_stack_status[1] == SR_OK, "regions on a 64 KiB stack: %d", small_stack_status[1]);
  }
  pthread_attr_destroy(&a);

  /* the target's count is checked before the target is read (a 2-value array here) */
  double tg[2] = {0.3, 0.3};
  sr_regions *r = NULL;
  sr_region_opts o = small_opts();
  REFUSED(sr_regions_compute(m, tg, (size_t)1 << 40, &o, NULL, &r), "ntarget");
  REFUSED(sr_regions_compute(m, tg, 0, &o, NULL, &r), "ntarget");
  REFUSED(sr_regions_compute(m, NULL, 1, &o, NULL, &r), "target must not be NULL");
  o.kernel = 7;
  REFUSED(sr_regions_compute(m, tg, 1, &o, NULL, &r), "kernel");
  o = small_opts();
  o.state_hi = 20.0; /* the IP's states are 0 or in [1e-200, 10] */
  REFUSED(sr_regions_compute(m, tg, 1, &o, NULL, &r), "state_hi");

  /* converged[0] = n: C_{n+1} = C_n, so C_inf = C_n */
  o = small_opts();
  o.max_steps = 6;
  int st = sr_regions_compute(m, tg, 1, &o, NULL, &r);
  CHECK(st == SR_OK, "regions: %s", sr_errmsg());
  if (st == SR_OK) {
    int conv[3], ns = 0;
    sr_regions_converged(r, conv);
    sr_regions_steps(r, &ns);
    CHECK(conv[0] >= 1 && conv[0] + 1 == ns, "converged %d with %d steps", conv[0], ns);
    const double *a1, *a2;
    size_t n1, n2;
    sr_regions_C(r, conv[0], &a1, &n1);
    sr_regions_C(r, conv[0] + 1, &a2, &n2);
    CHECK(n1 == n2 && n1 >= 1, "C_conv has %zu pieces, C_conv+1 %zu", n1, n2);
    for (size_t k = 0; k < 2 * n1 && n1 == n2; ++k)
      CHECK(fabs(a1[k] - a2[k]) <= o.tol, "C_conv and C_conv+1 differ at %zu: %.17g %.17g", k,
            a1[k], a2[k]);
    /* the previous C_n differs (C_1 is not C_2 for this target): conv[0] is the first */
    sr_regions_C(r, conv[0] - 1, &a1, &n1);
    int differ = n1 != n2;
    for (size_t k = 0; k < 2 * n1 && !differ; ++k) differ = fabs(a1[k] - a2[k]) > o.tol;
    CHECK(differ, "C_%d already equals C_inf", conv[0] - 1);
    sr_regions_free(r);
    r = NULL;
  }

  /* controls: grid, max_steps and kernel are ignored (not checked); min_steps is -1 */
  o = small_opts();
  o.max_steps = 0;
  o.kernel_max_steps = 0;
  o.grid = 0;
  double s[3] = {0.3, 0.6, 0.9}, tgt[2] = {0.2, 0.5};
  st = sr_controls_compute(m, 3, s, -1, NULL, tgt, 1, &o, &r);
  CHECK(st == SR_OK, "controls with ignored options set to 0: %s", sr_errmsg());
  if (st == SR_OK) {
    const int32_t *ms;
    sr_regions_min_steps(r, &ms);
    for (int i = 0; i < 3; ++i) CHECK(ms[i] == -1, "controls min_steps[%d] = %d", i, ms[i]);
    sr_regions_free(r);
    r = NULL;
  }
  REFUSED(sr_controls_compute(m, 2000000, s, -1, NULL, tgt, 1, &o, &r), "n (the number of states)");
  REFUSED(sr_controls_compute(m, 3, NULL, -1, NULL, tgt, 1, &o, &r), "states must not be NULL");
  sr_model_free(m);

  /* the LIP's step time is at most 100: t_min beyond is refused at creation */
  sr_limits lim;
  sr_limits_default(&lim);
  lim.t_min = 200.0;
  REFUSED(sr_model_create(&m, "lip", NULL, 0, &lim, NULL), "t_min");
  DONE();
}
