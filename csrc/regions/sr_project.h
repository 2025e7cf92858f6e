/* Internal: the projections of one grid state's feasible set onto each control and
 * the per-state result they are kept in (sr_project.c). */
#ifndef SR_PROJECT_H
#define SR_PROJECT_H

#include "sr_engine.h"

struct point_out {
  ivset X[2]; /* projections onto control 0 and 1 */
  witness_t wit;
  /* per piece of X[c]: the confirmed controls at its lower and upper end (eu: 4 values) and
   * their target intervals (ej: 2 values), the starts of the neighbour repair */
  double *eu[2];
  int *ej[2];
  int ecap[2];
};

void sre_po_free(point_out_t *o);
int sre_po_push(point_out_t *o, int c, double lo, double hi, const double *ulo, const double *uhi,
                int jlo, int jhi);
int sre_po_copy(const point_out_t *a, point_out_t *b);
/* The projection onto control c of the feasible set of state gs (its scan done: box, samples
 * and, on the structured path, wk->cur its record) into po->X[c].
 * cover (or NULL): confirmed values of control c at the state (the previous step's extended
 * region, which the result is joined with): an end inside it needs no step map.
 * decides: its ends are the result's (counted in the stats); 0 for membership tests */
int sre_project(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, const ivset *cover,
                point_out_t *po, witness_t *wit, int decides);
/* The projection pass over the grid (the runner's function, sr_grid.h; arg: sre_project_args). */
typedef struct {
  const ivset *T;    /* the target */
  point_out_t *outs; /* [N]: the results */
  int need_p;        /* project onto control 1 too */
  /* while C grows (or NULL): */
  const ivset *dnew;  /* the new part of the target: a state whose scan meets nothing of it
                       * keeps the previous step's result */
  const ivset *cover; /* the previous step's extended regions ([c * N + i]), which the
                       * projection's result is joined with: an end inside them is not
                       * confirmed */
  sre_reuse_t *reuse; /* (or NULL) the ends of earlier steps, taken again where they stand
                       * (sr_reuse.h) */
} sre_project_args;
void sre_project_state(worker_t *wk, size_t i, void *arg);
int sre_project_line(worker_t *wk, const sre_state_t *gs, const ivset *T, int f, ivset *out);

#endif
