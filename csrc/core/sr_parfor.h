/* Internal: a parallel for over chunks of an index range, shared by the region engine's
 * stages and the step batches. */
#ifndef SR_PARFOR_H
#define SR_PARFOR_H

#include <stddef.h>

#include "stepreach.h"

#define SR_PARFOR_MAX_THREADS 256

/* One chunk [i0, i1) of the range, run by worker 'worker' (in [0, workers)); nonzero: that
 * worker takes no further chunk. */
typedef int (*sr_parfor_fn)(void *arg, int worker, size_t chunk, size_t i0, size_t i1);

/* The number of workers sr_parfor uses: threads, at most nchunks (and at least 1). */
int sr_parfor_workers(size_t nchunks, int threads);

/* Runs fn on the chunks of [0, n): chunk k of nchunks is [n k / nchunks, n (k + 1) / nchunks).
 * Each worker takes the next chunk from a shared atomic counter (chunks in increasing order),
 * so uneven chunks balance themselves; with one worker everything runs on the calling thread,
 * and a worker whose thread cannot be started runs on it after the others. With prog (or
 * NULL): prog->total = n and prog->done counts the items of the chunks done; a worker that
 * finds prog->cancel set stops before its next chunk and cancelled[worker] becomes 1
 * (cancelled: NULL or one entry per worker, set to 0 first). Returns 1 if any worker
 * stopped for the cancel flag, else 0. */
int sr_parfor(size_t n, size_t nchunks, int threads, sr_progress *prog, sr_parfor_fn fn, void *arg,
              int *cancelled);

#endif
