/* One stage of the engine over all grid states, on the worker threads. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_grid.h"
#include "sr_preimage.h"
#include "sr_repair.h"
#include "sr_scan.h"
#include "sr_parfor.h"

typedef struct {
  engine_t *E;
  const sre_stage_t *st;
  worker_t *wk;       /* [workers] */
} grid_run_t;

/* One grid state (a chunk of one) of the stage, on worker w; returns its sticky status. */
static int grid_state(void *arg, int w, size_t chunk, size_t i, size_t i1) {
  grid_run_t *g = arg;
  engine_t *E = g->E;
  worker_t *wk = &g->wk[w];
  (void)chunk;
  (void)i1;
  const sre_stage_t *st = g->st;
  wk->cur = E->se_on && st->stage != SRE_SCAN && E->rec[i].n > 0 ? &E->rec[i] : NULL;
  sre_maps_attach(wk, st->stage != SRE_SCAN ? i : E->N);
  if (st->stage == SRE_SCAN) sre_scan_point(wk, i);
  else if (st->stage == SRE_REPAIR) {
    if (st->todo[i])
      sre_repair_point(wk, i, st->T, st->outs, st->need_p, st->prev, &st->rep[i], st->chg);
  } else if (st->stage == SRE_KERNEL) sre_kernel_point(wk, i, st->T, &st->outs[i]);
  else {
    point_out_t *o = &st->outs[i];
    o->wit.ok = o->wit.kq = 0;
    if (st->dnew && !sre_scan_meets(E, i, st->dnew)) { /* nothing lands in the new part: the */
      o->X[0].n = o->X[1].n = 0;                       /* previous step's result stands */
      return wk->status;
    }
    const ivset *cv = st->cover;
    if (E->fixed_c >= 0)
      sre_project_line(wk, i, st->T, E->fixed_c ^ 1, &o->X[E->fixed_c ^ 1]);
    else if (!sre_project(wk, i, st->T, 0, cv ? &cv[i] : NULL, o, &o->wit, 1) && st->need_p)
      sre_project(wk, i, st->T, 1, cv ? &cv[E->N + i] : NULL, o, NULL, 1);
  }
  return wk->status;
}

int sre_run_grid(engine_t *E, const sre_stage_t *stg, long *evals, long *endpoints,
                 long *unconfirmed) {
  int stage = stg->stage;
  int nt = sr_parfor_workers(E->N, E->o->threads);
  /* on the heap: a worker is about 1 KB, and a caller's thread may have a small stack */
  worker_t *wk = calloc((size_t)nt, sizeof *wk);
  int *cancelled = calloc((size_t)nt, sizeof *cancelled);
  if (!wk || !cancelled) {
    free(wk);
    free(cancelled);
    return sr_set_error(SR_ENOMEM, "out of memory for %d workers", nt);
  }
  grid_run_t g = {.E = E, .st = stg, .wk = wk};
  for (int k = 0; k < nt; ++k) {
    wk[k].E = E;
    wk[k].scan = stage == 0;
    int st = sr_work_create(stage == 0 ? &E->scan_m : E->m, &wk[k].w);
    if (!st && stage == 0 && (st = sr_work_create(E->m, &wk[k].wb))) sr_work_free(wk[k].w);
    if (!st && !(wk[k].cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1)))) {
      sr_work_free(wk[k].w);
      sr_work_free(wk[k].wb);
      st = sr_set_error(SR_ENOMEM, "out of memory");
    }
    if (st) {
      for (int q = 0; q < k; ++q) { sr_work_free(wk[q].w); sr_work_free(wk[q].wb); free(wk[q].cache); }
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
    sre_prof_add(&E->prof, &wk[k].prof);
    free(wk[k].cache);
    if (wk[k].status && !status) {
      status = wk[k].status;
      snprintf(msg, sizeof msg, "%s", wk[k].msg);
    }
    sr_work_free(wk[k].w);
    sr_work_free(wk[k].wb);
  }
  free(wk);
  free(cancelled);
  if (E->prog) E->prog->evals = *evals;
  return status ? sr_set_error(status, "%s", msg) : 0;
}
