/* Internal: the scan of a grid state's control box and the starts it gives
 * (sr_scan.c). */
#ifndef SR_SCAN_H
#define SR_SCAN_H

#include "sr_engine.h"

#define NSTART 4 /* runs of hits along a line that give starts (one or two each) */

int sre_scan_viable(const sr_model_def *d, int32_t f, const double *mg);
int sre_scan_point(worker_t *wk, size_t i);
/* sre_scan_point for a probe state: with E->probe_scans (the generic path), a state scanned
 * before (the same bits) takes its kept scan, else it is scanned and kept (sr_cache.h). */
int sre_scan_point_kept(worker_t *wk, size_t i);
/* The scan pass's function for the runner (sr_grid.h; arg unused, workers on the scan model). */
void sre_scan_state(worker_t *wk, size_t i, void *arg);
int sre_line_starts(engine_t *E, size_t i, const ivset *T, int along, int fix, int half, int *js,
                    double *start, int *nfirst);
int sre_fresh_line_starts(worker_t *wk, size_t i, const ivset *T, int c, double v, int *js,
                          double *start);
int sre_scan_meets(engine_t *E, size_t i, const ivset *D);
int sre_line_hit(const engine_t *E, const ivset *T, size_t base, int pos, int *j, double *w);

#endif
