/* The parallel for (csrc/core/sr_parfor.c), against hand-computable expectations: every index
 * of [0, n) is run exactly once, in chunk k = [n k / nchunks, n (k + 1) / nchunks), by a worker
 * in [0, workers), for any thread count; the progress record ends at total = done = n; one
 * worker runs its chunks in increasing order; a worker whose function returns nonzero takes no
 * further chunk; a set cancel flag stops the workers before their next chunk and is reported. */
#include <stdatomic.h>

#include "check.h"
#include "sr_parfor.h"

#define NMAX 200

typedef struct {
  atomic_int item[NMAX];  /* runs of each index */
  atomic_int chunk[NMAX]; /* runs of each chunk */
  size_t lo[NMAX], hi[NMAX];
  atomic_int bad_worker; /* a worker id outside [0, workers) */
  int workers;
  int order[NMAX], norder; /* chunks in the order run (one worker) */
  long stop_at;            /* return 1 at this chunk (-1: never) */
  long cancel_at;          /* set the cancel flag at this chunk (-1: never) */
  sr_progress *prog;
} rec_t;

static int visit(void *arg, int worker, size_t chunk, size_t i0, size_t i1) {
  rec_t *r = arg;
  if (worker < 0 || worker >= r->workers) atomic_fetch_add(&r->bad_worker, 1);
  atomic_fetch_add(&r->chunk[chunk], 1);
  r->lo[chunk] = i0;
  r->hi[chunk] = i1;
  for (size_t i = i0; i < i1; ++i) atomic_fetch_add(&r->item[i], 1);
  if (r->workers == 1) r->order[r->norder++] = (int)chunk;
  if ((long)chunk == r->cancel_at) r->prog->cancel = 1;
  return (long)chunk == r->stop_at;
}

static void rec_init(rec_t *r, int workers, sr_progress *prog) {
  memset(r, 0, sizeof *r);
  for (int k = 0; k < NMAX; ++k) {
    atomic_init(&r->item[k], 0);
    atomic_init(&r->chunk[k], 0);
  }
  atomic_init(&r->bad_worker, 0);
  r->workers = workers;
  r->stop_at = r->cancel_at = -1;
  r->prog = prog;
}

int main(void) {
  /* the number of workers: the threads, at most the chunks and SR_PARFOR_MAX_THREADS, >= 1 */
  CHECK(sr_parfor_workers(10, 4) == 4, "10 chunks, 4 threads");
  CHECK(sr_parfor_workers(2, 4) == 2, "2 chunks, 4 threads");
  CHECK(sr_parfor_workers(0, 4) == 1, "no chunks");
  CHECK(sr_parfor_workers(10, 0) == 1, "0 threads");
  CHECK(sr_parfor_workers(1000, 1000) == SR_PARFOR_MAX_THREADS, "capped");

  static rec_t r;
  size_t ns[] = {0, 1, 7, 100, 199};
  for (size_t a = 0; a < sizeof ns / sizeof ns[0]; ++a)
    for (int threads = 1; threads <= 5; threads += 2) {
      size_t n = ns[a];
      size_t ncs[] = {1, 3, n ? n : 1, n / 3 + 1};
      for (size_t b = 0; b < sizeof ncs / sizeof ncs[0]; ++b) {
        size_t nc = ncs[b];
        sr_progress prog = {0};
        int cancelled[8] = {7, 7, 7, 7, 7, 7, 7, 7};
        int w = sr_parfor_workers(nc, threads);
        rec_init(&r, w, &prog);
        int st = sr_parfor(n, nc, threads, &prog, visit, &r, cancelled);
        int once = 1, chunks = 1;
        for (size_t i = 0; i < n; ++i) once = once && atomic_load(&r.item[i]) == 1;
        for (size_t k = 0; k < nc; ++k) {
          /* chunk k by hand: the integer parts of n k / nc and n (k + 1) / nc */
          size_t lo = (size_t)floor((double)n * k / nc + 1e-9);
          size_t hi = (size_t)floor((double)n * (k + 1) / nc + 1e-9);
          chunks = chunks && atomic_load(&r.chunk[k]) == 1 && r.lo[k] == lo && r.hi[k] == hi;
        }
        CHECK(st == 0, "n %zu chunks %zu threads %d: returned %d", n, nc, threads, st);
        CHECK(once, "n %zu chunks %zu threads %d: every index once", n, nc, threads);
        CHECK(chunks, "n %zu chunks %zu threads %d: every chunk once, as [n k / nc, ..)", n, nc,
              threads);
        CHECK(atomic_load(&r.bad_worker) == 0, "worker ids in [0, %d)", w);
        CHECK(prog.total == (long)n && prog.done == (long)n, "progress %ld / %ld for n %zu",
              prog.done, prog.total, n);
        int zeroed = 1;
        for (int k = 0; k < w; ++k) zeroed = zeroed && cancelled[k] == 0;
        CHECK(zeroed, "cancelled[] set to 0 for the %d workers", w);
        if (w == 1) {
          int inc = r.norder == (int)nc;
          for (int k = 0; k < r.norder && inc; ++k) inc = r.order[k] == k;
          CHECK(inc, "one worker: chunks in increasing order (n %zu, %zu chunks)", n, nc);
        }
      }
    }

  /* a function that returns nonzero: that worker (the only one) takes no further chunk */
  sr_progress prog = {0};
  rec_init(&r, 1, &prog);
  r.stop_at = 3;
  int cancelled[2] = {7, 7};
  int st = sr_parfor(50, 10, 1, &prog, visit, &r, cancelled);
  CHECK(st == 0 && r.norder == 4 && cancelled[0] == 0, "stopped after chunk 3: %d chunks, st %d",
        r.norder, st);
  CHECK(prog.done == 20, "progress counts the chunks done: %ld", prog.done);

  /* the cancel flag: set during chunk 2, no further chunk starts; reported */
  memset(&prog, 0, sizeof prog);
  rec_init(&r, 1, &prog);
  r.cancel_at = 2;
  st = sr_parfor(50, 10, 1, &prog, visit, &r, cancelled);
  CHECK(st == 1 && cancelled[0] == 1 && r.norder == 3, "cancelled: st %d, %d chunks", st, r.norder);
  /* with several threads: every worker stops, at most one chunk each after the flag */
  memset(&prog, 0, sizeof prog);
  rec_init(&r, 4, &prog);
  prog.cancel = 1;
  int c4[4] = {7, 7, 7, 7};
  st = sr_parfor(50, 10, 4, &prog, visit, &r, c4);
  int none = 1;
  for (int k = 0; k < 10; ++k) none = none && atomic_load(&r.chunk[k]) == 0;
  CHECK(st == 1 && none && c4[0] + c4[1] + c4[2] + c4[3] == 4, "cancelled before the start");
  DONE();
}
