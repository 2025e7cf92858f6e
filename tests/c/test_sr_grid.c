/* The runner of a pass over the grid states (csrc/regions/sr_grid.c), with passes written
 * here: every grid state is visited exactly once at any number of threads, the workers'
 * counters are summed, a pass's workers step the model it asks for (the scan model, with a
 * work for the control bounds, or the model with the grid state's kept step maps), and the
 * first error of a pass is the runner's. */
#include <string.h>

#include "check.h"
#include "sr_grid.h"

#define NS 37

typedef struct {
  int visits[NS];
  int wrong_model[NS]; /* the worker's model or its kept maps were not the pass's */
  size_t fail_at;      /* a state where the pass fails (NS: none) */
} visit_t;

static void visit(worker_t *wk, size_t i, void *arg) {
  visit_t *v = arg;
  engine_t *E = wk->E;
  v->visits[i]++;
  wk->evals += (long)i + 1; /* counters: the runner sums them over the workers */
  wk->endpoints += 2;
  wk->unconfirmed += 1;
  int scan = wk->scan;
  /* the scan model's workers have a work for the control bounds, and no kept maps */
  int ok = scan ? (wk->wb != NULL && wk->maps == NULL)
                : (wk->wb == NULL && wk->maps == &E->maps[i] && wk->maps_s == E->s[i]);
  v->wrong_model[i] = !ok;
  if (i == v->fail_at) {
    sr_set_error(SR_EINVAL, "pass failed at state %zu", i);
    sre_fail(wk, SR_EINVAL);
  }
}

int main(void) {
  sr_model *m = model_or_exit("ip");
  double s[NS + 1];
  for (int i = 0; i <= NS; ++i) s[i] = 0.2 + 0.01 * i;
  for (int threads = 1; threads <= 4; ++threads)
    for (int scan = 0; scan < 2; ++scan) {
      sr_region_opts o;
      sr_region_opts_default(&o);
      o.threads = threads;
      engine_t E = {.m = m, .nu = 2, .o = &o, .N = NS, .s = s, .scan_m = *m, .fixed_c = -1};
      E.maps = calloc(NS, sizeof *E.maps);
      visit_t v = {.fail_at = NS};
      sre_pass_t pass = {.state = visit, .arg = &v, .scan_model = scan};
      long evals = 0, endpoints = 0, unconfirmed = 0;
      int st = sre_run_grid(&E, &pass, &evals, &endpoints, &unconfirmed);
      CHECK(st == SR_OK, "threads %d scan %d: %s", threads, scan, sr_errmsg());
      int once = 1, model = 1;
      for (int i = 0; i < NS; ++i) {
        once = once && v.visits[i] == 1;
        model = model && !v.wrong_model[i];
      }
      CHECK(once, "threads %d scan %d: every grid state visited exactly once", threads, scan);
      CHECK(model, "threads %d scan %d: the workers step the pass's model", threads, scan);
      CHECK(evals == (long)NS * (NS + 1) / 2 && endpoints == 2L * NS && unconfirmed == NS,
            "threads %d: counters %ld %ld %ld summed over the workers", threads, evals, endpoints,
            unconfirmed);
      /* a pass that fails at one state: the runner returns its error and message */
      visit_t f = {.fail_at = 23};
      sre_pass_t bad = {.state = visit, .arg = &f, .scan_model = scan};
      evals = endpoints = unconfirmed = 0;
      st = sre_run_grid(&E, &bad, &evals, &endpoints, &unconfirmed);
      CHECK(st == SR_EINVAL && strstr(sr_errmsg(), "pass failed at state 23") != NULL,
            "threads %d scan %d: error %d '%s'", threads, scan, st, sr_errmsg());
      CHECK(f.visits[23] == 1, "the failing state was visited");
      sre_maps_free(&E);
    }
  sr_model_free(m);
  DONE();
}
