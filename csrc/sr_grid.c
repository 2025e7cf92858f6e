/* One stage of the engine over all grid states, on the worker threads. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_engine.h"

typedef struct {
  engine_t *E;
  int stage;          /* 0 scan, 1 projections */
  const ivset *T;
  point_out_t *outs;  /* [N] */
  int need_p;
  atomic_size_t *next; /* shared: the next grid state to take (states differ widely in cost) */
  atomic_long *done;    /* shared: grid states done */
  pthread_mutex_t *mx;  /* guards the progress record's writes */
  worker_t wk;
} chunk_t;

/* One more grid state done: the count is shared by the threads, the caller reads it. */
static void progress_done(chunk_t *ch) {
  if (!ch->E->prog) return;
  long d = (long)atomic_fetch_add(ch->done, 1) + 1;
  pthread_mutex_lock(ch->mx);
  if (d > ch->E->prog->done) ch->E->prog->done = d;
  pthread_mutex_unlock(ch->mx);
}

static void *run_chunk(void *arg) {
  chunk_t *ch = arg;
  engine_t *E = ch->E;
  for (;;) {
    size_t i = atomic_fetch_add(ch->next, 1);
    if (i >= E->N || ch->wk.status) break;
    if (E->prog && E->prog->cancel) {
      ch->wk.status = sr_set_error(SR_EINTERRUPTED, "cancelled");
      snprintf(ch->wk.msg, sizeof ch->wk.msg, "cancelled");
      break;
    }
    ch->wk.cur = E->se_on && ch->stage != 0 && E->rec[i].n > 0 ? &E->rec[i] : NULL;
    if (ch->stage == 0) sre_scan_point(&ch->wk, i);
    else if (ch->stage == 2) {
      if (E->todo[i]) sre_repair_point(&ch->wk, i, ch->T, ch->outs, ch->need_p);
    } else {
      point_out_t *o = &ch->outs[i];
      if (ch->stage == 4) {
        sre_kernel_point(&ch->wk, i, ch->T, o);
        progress_done(ch);
        continue;
      }
      o->wit.ok = o->wit.kq = 0;
      if (E->dnew && !sre_scan_meets(E, i, E->dnew)) { /* nothing lands in the new part: the */
        o->X[0].n = o->X[1].n = 0;                  /* previous step's result stands */
        progress_done(ch);
        continue;
      }
      if (E->fixed_c >= 0)
        sre_project_line(&ch->wk, i, ch->T, E->fixed_c ^ 1, &o->X[E->fixed_c ^ 1]);
      else if (!sre_project(&ch->wk, i, ch->T, 0, o, &o->wit) && ch->need_p)
        sre_project(&ch->wk, i, ch->T, 1, o, NULL);
    }
    progress_done(ch);
  }
  return NULL;
}

int sre_run_grid(engine_t *E, int stage, const ivset *T, point_out_t *outs, int need_p,
                    long *evals, long *endpoints, long *unconfirmed) {
  int nt = E->o->threads;
  if ((size_t)nt > E->N) nt = (int)E->N;
  chunk_t ch[256];
  pthread_t tid[256];
  int started[256] = {0};
  atomic_size_t next = 0;
  atomic_long done = 0;
  pthread_mutex_t mx = PTHREAD_MUTEX_INITIALIZER;
  if (E->prog) { E->prog->done = 0; E->prog->total = (long)E->N; }
  for (int k = 0; k < nt; ++k) {
    memset(&ch[k], 0, sizeof ch[k]);
    ch[k].E = E;
    ch[k].next = &next;
    ch[k].done = &done;
    ch[k].mx = &mx;
    ch[k].stage = stage;
    ch[k].T = T;
    ch[k].outs = outs;
    ch[k].need_p = need_p;
    ch[k].wk.E = E;
    ch[k].wk.scan = stage == 0;
    int st = sr_work_create(stage == 0 ? &E->scan_m : E->m, &ch[k].wk.w);
    if (!st && stage == 0 && (st = sr_work_create(E->m, &ch[k].wk.wb))) sr_work_free(ch[k].wk.w);
    if (!st && !(ch[k].wk.cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1)))) {
      sr_work_free(ch[k].wk.w);
      sr_work_free(ch[k].wk.wb);
      st = sr_set_error(SR_ENOMEM, "out of memory");
    }
    if (st) {
      for (int q = 0; q < k; ++q) { sr_work_free(ch[q].wk.w); sr_work_free(ch[q].wk.wb); free(ch[q].wk.cache); }
      return st;
    }
    ch[k].wk.cache[0] = NAN;
  }
  if (nt == 1) run_chunk(&ch[0]);
  else {
    for (int k = 0; k < nt; ++k) started[k] = pthread_create(&tid[k], NULL, run_chunk, &ch[k]) == 0;
    for (int k = 0; k < nt; ++k) {
      if (started[k]) pthread_join(tid[k], NULL);
      else run_chunk(&ch[k]);
    }
  }
  int status = 0;
  char msg[SR_MSG] = "";
  for (int k = 0; k < nt; ++k) {
    *evals += ch[k].wk.evals;
    *endpoints += ch[k].wk.endpoints;
    *unconfirmed += ch[k].wk.unconfirmed;
    E->se_evals += ch[k].wk.se_evals;
    free(ch[k].wk.cache);
    if (ch[k].wk.status && !status) {
      status = ch[k].wk.status;
      snprintf(msg, sizeof msg, "%s", ch[k].wk.msg);
    }
    sr_work_free(ch[k].wk.w);
    sr_work_free(ch[k].wk.wb);
  }
  if (E->prog) E->prog->evals = *evals;
  return status ? sr_set_error(status, "%s", msg) : 0;
}
