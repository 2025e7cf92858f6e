/* Internal: the runner of a pass over all grid states on the worker threads (sr_grid.c). */
#ifndef SR_GRID_H
#define SR_GRID_H

#include "sr_engine.h"

/* A pass's work at grid state i on worker wk (errors go to wk's sticky status, sre_fail). */
typedef void (*sre_state_fn)(worker_t *wk, size_t i, void *arg);

typedef struct {
  sre_state_fn state;
  void *arg;      /* the pass's own inputs and outputs */
  int scan_model; /* the workers step the scan model (and get a work for the control bounds);
                   * the grid states' records and kept step maps are not attached */
} sre_pass_t;

int sre_run_grid(engine_t *E, const sre_pass_t *pass, long *evals, long *endpoints,
                 long *unconfirmed);

#endif
