/* Batches on worker threads: sr_step_batch and sr_control_bounds_batch, one work per chunk. */
#include <stdio.h>
#include <stdlib.h>

#include "sr_model.h"
#include "sr_parfor.h"

typedef struct {
  size_t err_index;
  int status;
  char msg[SR_MSG];
} job_t;

typedef struct {
  const sr_model *m;
  const double *q0, *u;
  double *q1, *out, *margins, *lo, *hi;
  int32_t *failure;
  int bounds;  /* 0: steps, 1: control bounds */
  job_t *jobs; /* one per chunk */
} batch_t;

/* One chunk of the batch, with a work of its own; stops at its first error. */
static int run_job(void *arg, int worker, size_t chunk, size_t i0, size_t i1) {
  const batch_t *b = arg;
  job_t *j = &b->jobs[chunk];
  const sr_model_def *d = b->m->def;
  sr_work *w = NULL;
  (void)worker;
  j->status = sr_work_create(b->m, &w);
  if (j->status) {
    j->err_index = i0;
    snprintf(j->msg, sizeof j->msg, "%s", sr_errmsg());
    return 0;
  }
  for (size_t i = i0; i < i1; ++i) {
    int st;
    if (b->bounds)
      st = sr_control_bounds(b->m, w, b->q0 + i * d->nq, b->lo + i * d->nu, b->hi + i * d->nu);
    else
      st =
          sr_step(b->m, w, b->q0 + i * d->nq, b->u + i * d->nu, b->q1 ? b->q1 + i * d->nq : NULL,
                  b->out ? b->out + i * d->nout : NULL,
                  b->margins ? b->margins + i * d->ncon : NULL, b->failure ? b->failure + i : NULL);
    if (st) {
      j->status = st;
      j->err_index = i;
      snprintf(j->msg, sizeof j->msg, "%s", sr_errmsg());
      break;
    }
  }
  sr_work_free(w);
  return 0; /* the worker goes on with the next chunk: every chunk is run */
}

/* The batch in one chunk per thread (chunk k: [n k / threads, n (k + 1) / threads)). */
static int run_batch(batch_t *b, size_t n, int threads) {
  if (threads < 1 || threads > 256)
    return sr_set_error(SR_EINVAL, "threads must be in [1, 256], got %d", threads);
  if (n == 0) return sr_set_error(SR_EINVAL, "n must be >= 1, got 0 (empty arrays)");
  if ((size_t)threads > n) threads = (int)n;
  /* on the heap: a caller's thread may have a small stack */
  job_t *jobs = calloc((size_t)threads, sizeof *jobs); /* status SR_OK, no message */
  if (!jobs) return sr_set_error(SR_ENOMEM, "out of memory for %d threads", threads);
  b->jobs = jobs;
  sr_parfor(n, (size_t)threads, threads, NULL, run_job, b, NULL);
  int st = SR_OK;
  for (int k = 0; k < threads && !st; ++k) /* report the error at the smallest index */
    if (jobs[k].status)
      st = sr_set_error(jobs[k].status, "at index %zu: %s", jobs[k].err_index, jobs[k].msg);
  free(jobs);
  return st;
}

int sr_step_batch(const sr_model *m, size_t n, const double *q0, const double *u, int threads,
                  double *q1, double *out, double *margins, int32_t *failure) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (n > 0 && (!q0 || (!u && m->def->nu > 0)))
    return sr_set_error(SR_EINVAL, "q0 and u must not be NULL");
  batch_t j = {.m = m, .q0 = q0, .u = u, .q1 = q1, .out = out, .margins = margins};
  j.failure = failure; /* .bounds 0: the steps, not the control bounds */
  return run_batch(&j, n, threads);
}

int sr_control_bounds_batch(const sr_model *m, size_t n, const double *q0, int threads, double *lo,
                            double *hi) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (n > 0 && (!q0 || !lo || !hi))
    return sr_set_error(SR_EINVAL, "q0, lo and hi must not be NULL");
  batch_t j = {.m = m, .q0 = q0, .lo = lo, .hi = hi, .bounds = 1};
  return run_batch(&j, n, threads);
}
