/* A parallel for over chunks of an index range (sr_parfor.h). */
#include "sr_parfor.h"

#include <pthread.h>
#include <stdatomic.h>

typedef struct {
  size_t n, nchunks;
  sr_progress *prog;
  sr_parfor_fn fn;
  void *arg;
  atomic_size_t next; /* the next chunk to take */
  atomic_long done;   /* items done */
  pthread_mutex_t mx; /* guards the progress record's writes */
  int *cancelled;
} run_t;

typedef struct {
  run_t *run;
  int worker;
} worker_arg_t;

/* Items done: the count is shared by the threads, the caller reads it. */
static void progress_add(run_t *r, size_t items) {
  if (!r->prog) return;
  long d = (long)atomic_fetch_add(&r->done, (long)items) + (long)items;
  pthread_mutex_lock(&r->mx);
  if (d > r->prog->done) r->prog->done = d;
  pthread_mutex_unlock(&r->mx);
}

static void *run_worker(void *p) {
  worker_arg_t *a = p;
  run_t *r = a->run;
  for (;;) {
    size_t k = atomic_fetch_add(&r->next, 1);
    if (k >= r->nchunks) break;
    if (r->prog && r->prog->cancel) {
      if (r->cancelled) r->cancelled[a->worker] = 1;
      break;
    }
    size_t i0 = r->n * k / r->nchunks, i1 = r->n * (k + 1) / r->nchunks;
    int st = r->fn(r->arg, a->worker, k, i0, i1);
    progress_add(r, i1 - i0);
    if (st) break;
  }
  return NULL;
}

int sr_parfor_workers(size_t nchunks, int threads) {
  if (threads > SR_PARFOR_MAX_THREADS) threads = SR_PARFOR_MAX_THREADS;
  if ((size_t)threads > nchunks) threads = (int)nchunks;
  return threads < 1 ? 1 : threads;
}

int sr_parfor(size_t n, size_t nchunks, int threads, sr_progress *prog, sr_parfor_fn fn, void *arg,
              int *cancelled) {
  int nt = sr_parfor_workers(nchunks, threads);
  run_t r = {
      .n = n, .nchunks = nchunks, .prog = prog, .fn = fn, .arg = arg, .cancelled = cancelled};
  atomic_init(&r.next, 0);
  atomic_init(&r.done, 0);
  pthread_mutex_init(&r.mx, NULL);
  worker_arg_t wa[SR_PARFOR_MAX_THREADS];
  pthread_t tid[SR_PARFOR_MAX_THREADS];
  int started[SR_PARFOR_MAX_THREADS] = {0};
  if (prog) {
    prog->done = 0;
    prog->total = (long)n;
  }
  for (int k = 0; k < nt; ++k) {
    wa[k].run = &r;
    wa[k].worker = k;
    if (cancelled) cancelled[k] = 0;
  }
  if (nt == 1)
    run_worker(&wa[0]);
  else {
    for (int k = 0; k < nt; ++k)
      started[k] = pthread_create(&tid[k], NULL, run_worker, &wa[k]) == 0;
    for (int k = 0; k < nt; ++k) {
      if (started[k])
        pthread_join(tid[k], NULL);
      else
        run_worker(&wa[k]); /* could not start a thread: its share runs here */
    }
  }
  pthread_mutex_destroy(&r.mx);
  int any = 0;
  for (int k = 0; cancelled && k < nt; ++k) any |= cancelled[k];
  return any;
}
