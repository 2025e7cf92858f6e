/* A worker: one thread's step evaluations, its counters and its first error. */
#include <stdio.h>
#include <string.h>

#include "sr_engine.h"

int sre_fail(worker_t *wk, int st) {
  if (!wk->status) {
    wk->status = st;
    snprintf(wk->msg, sizeof wk->msg, "%s", sr_errmsg());
  }
  return st;
}

void sre_decided(worker_t *wk, int confirmed) {
  wk->endpoints++;
  if (!confirmed) wk->unconfirmed++;
}

int sre_eval_full(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                     int32_t *fail) {
  double u[2] = {x, p};
  wk->evals++;
  int st = sr_step(wk->scan ? &wk->E->scan_m : wk->E->m, wk->w, &s, u, q1, NULL, mg, fail);
  return st ? sre_fail(wk, st) : 0;
}

/* A step for the scan and the searches: structured when it can be, else integrated. */
int sre_eval_step(worker_t *wk, double s, double x, double p, double *q1, double *mg,
                     int32_t *fail) {
  sr_se_out o;
  int st = sre_eval_se(wk, s, x, p, 1, &o);
  if (st < 0) return st;
  if (st == 1) return sre_eval_full(wk, s, x, p, q1, mg, fail);
  *q1 = o.q1;
  memcpy(mg, o.mg, sizeof(double) * wk->E->m->def->ncon);
  *fail = o.failure;
  return 0;
}

