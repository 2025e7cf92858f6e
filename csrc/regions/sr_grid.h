/* Internal: one pass over all grid states on the worker threads (sr_grid.c). */
#ifndef SR_GRID_H
#define SR_GRID_H

#include "sr_project.h"

enum { SRE_SCAN = 0, SRE_PROJECT = 1, SRE_REPAIR = 2, SRE_KERNEL = 4 };

/* One stage over the grid states and what it reads and writes besides the engine's per-state
 * scan data. */
typedef struct {
  int stage;
  const ivset *T;     /* the target (projection, repair) or K (kernel) */
  point_out_t *outs;  /* [N]: results (projection, kernel); the snapshot read (repair) */
  int need_p;         /* project onto control 1 too */
  /* projection while C grows (or NULL): */
  const ivset *dnew;  /* the new part of the target: a state whose scan meets nothing of it
                       * keeps the previous step's result */
  const ivset *cover; /* the previous step's extended regions ([c * N + i]), which the
                       * projection's result is joined with: an end inside them is not
                       * confirmed */
  /* repair: */
  const unsigned char *todo; /* [N] states to retry */
  point_out_t *rep;          /* [N] their new results */
  unsigned char *chg;        /* [N] which changed */
  const ivset *prev;         /* the previous step's extended regions ([c * N + i]), or NULL */
} sre_stage_t;

int sre_run_grid(engine_t *E, const sre_stage_t *st, long *evals, long *endpoints,
                 long *unconfirmed);

#endif
