/* Internal: the join with the previous step and the neighbour repair
 * (sr_repair.c). */
#ifndef SR_REPAIR_H
#define SR_REPAIR_H

#include "sr_project.h"

int sre_po_union_prev(point_out_t *o, const point_out_t *pv, const ivset *Tp, const ivset *Tn);
/* Retries state i against its neighbours in snap: the result goes to *o, chg[i] says whether
 * it changed; prev (or NULL): the previous step's extended regions ([c * N + i]). */
int sre_repair_point(worker_t *wk, size_t i, const ivset *T, const point_out_t *snap, int need_p,
                     const ivset *prev, point_out_t *o, unsigned char *chg);
int sre_repair_grid(engine_t *E, const ivset *T, point_out_t *outs, int need_p, const ivset *prev,
                    const point_out_t *pouts, long *evals, long *endpoints, long *unconfirmed);

#endif
