/* The runner of a pass over all grid states, on the worker threads: it makes the workers,
 * calls the pass's function at each grid state and sums the workers' counters. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_grid.h"
#include "sr_parfor.h"

typedef struct {
  engine_t *E;
  const sre_pass_t *pass;
  worker_t *wk; /* [workers] */
} grid_run_t;

/* One grid state (a chunk of one) of the pass, on worker w; returns its sticky status. A pass
 * on the model (not the scan's) sees the grid state's record and kept step maps. */
static int grid_state(void *arg, int w, size_t chunk, size_t i, size_t i1) {
  grid_run_t *g = arg;
  engine_t *E = g->E;
  worker_t *wk = &g->wk[w];
  (void)chunk;
  (void)i1;
  const sre_pass_t *p = g->pass;
  wk->cur = E->se_on && !p->scan_model && E->rec[i].n > 0 ? &E->rec[i] : NULL;
  sre_maps_attach(wk, !p->scan_model ? i : E->N);
  p->state(wk, i, p->arg);
  return wk->status;
}

int sre_run_grid(engine_t *E, const sre_pass_t *pass, long *evals, long *endpoints,
                 long *unconfirmed) {
  int scan = pass->scan_model;
  int nt = sr_parfor_workers(E->N, E->o->threads);
  /* on the heap: a worker is about 1 KB, and a caller's thread may have a small stack */
  worker_t *wk = calloc((size_t)nt, sizeof *wk);
  int *cancelled = calloc((size_t)nt, sizeof *cancelled);
  if (!wk || !cancelled) {
    free(wk);
    free(cancelled);
    return sr_set_error(SR_ENOMEM, "out of memory for %d workers", nt);
  }
  grid_run_t g = {.E = E, .pass = pass, .wk = wk};
  for (int k = 0; k < nt; ++k) {
    wk[k].E = E;
    wk[k].scan = scan;
    int st = sr_work_create(scan ? &E->scan_m : E->m, &wk[k].w);
    if (!st && scan && (st = sr_work_create(E->m, &wk[k].wb))) sr_work_free(wk[k].w);
    if (!st && !(wk[k].cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1)))) {
      sr_work_free(wk[k].w);
      sr_work_free(wk[k].wb);
      st = sr_set_error(SR_ENOMEM, "out of memory");
    }
    if (st) {
      for (int q = 0; q < k; ++q) {
        sr_work_free(wk[q].w);
        sr_work_free(wk[q].wb);
        free(wk[q].cache);
      }
      free(wk);
      free(cancelled);
      return st;
    }
    wk[k].cache[0] = NAN;
  }
  sr_parfor(E->N, E->N, nt, E->prog, grid_state, &g, cancelled);
  for (int k = 0; k < nt; ++k)
    if (cancelled[k] && !wk[k].status) {
      wk[k].status = SR_EINTERRUPTED;
      snprintf(wk[k].msg, sizeof wk[k].msg, "cancelled");
    }
  int status = 0;
  char msg[SR_MSG] = "";
  for (int k = 0; k < nt; ++k) {
    *evals += wk[k].evals;
    *endpoints += wk[k].endpoints;
    *unconfirmed += wk[k].unconfirmed;
    E->se_evals += wk[k].se_evals;
    E->reused += wk[k].reused;
    E->contin_blocks += wk[k].contin_blocks;
    E->contin_full += wk[k].contin_full;
    sre_prof_add(&E->prof, &wk[k].prof);
    free(wk[k].cache);
    if (wk[k].status && !status) {
      status = wk[k].status;
      snprintf(msg, sizeof msg, "%s", wk[k].msg);
    }
    sr_work_free(wk[k].w);
    sr_work_free(wk[k].wb);
    sr_work_free(wk[k].ws); /* made by sre_grid_scan or a probe, when needed */
  }
  free(wk);
  free(cancelled);
  if (E->prog) E->prog->evals = *evals;
  return status ? sr_set_error(status, "%s", msg) : 0;
}
