/* Internal: pre(T) as intervals and the kernel's membership test (sr_preimage.c). */
#ifndef SR_PREIMAGE_H
#define SR_PREIMAGE_H

#include "sr_project.h"

int sre_kernel_point(worker_t *wk, size_t i, const ivset *K, point_out_t *o);
/* The kernel's membership pass (the runner's function, sr_grid.h; arg: sre_kernel_args). */
typedef struct {
  const ivset *K;
  point_out_t *outs; /* [N]: each state's membership witness and projections */
} sre_kernel_args;
void sre_kernel_state(worker_t *wk, size_t i, void *arg);
/* Whether the step w (state, u0, u1) confirms its state as a point of pre(T) by the engine's
 * rule (sr_region_step_confirms): 1, 0, or < 0 on an error (wk's status). */
int sre_witness_holds(worker_t *wk, const double *w, const ivset *T);
/* A witness of state s in pre(T): a probe's step from s, confirmed viable and landing in T.
 * 1 with w = (s, u0, u1), 0 if the probe found none, < 0 on an error (wk's status). */
int sre_probe_witness(worker_t *wk, double s, const ivset *T, double *w);
/* pre(T) as intervals (keep 1: joined with T, for C_n; keep 0: for the kernel, seeded at
 * the middle of each piece of seeds, or NULL); with E->ends set, every end it sets is noted
 * there with its witness */
int sre_pre_intervals(engine_t *E, worker_t *wk, const ivset *T, point_out_t *outs, int keep,
                      const ivset *seeds, ivset *out);

#endif
