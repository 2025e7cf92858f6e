/* Internal: the engine's structured path (sr_structpath.c; the primitives are in
 * sr_struct.h). */
#ifndef SR_STRUCTPATH_H
#define SR_STRUCTPATH_H

#include "sr_engine.h"

int sre_se_init(engine_t *E);
int sre_se_target(engine_t *E, const ivset *T);
void sre_se_free(engine_t *E);
/* A structured evaluation at the grid state at hand: 0 with *o, 1 if it cannot answer. */
int sre_eval_se(worker_t *wk, double s, double x, double p, int want_q1, sr_se_out *o);
void sre_target_rates(worker_t *wk, double a, double b, double x, double *Ra, double *Rb);

#endif
