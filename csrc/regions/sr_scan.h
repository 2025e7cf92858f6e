/* Internal: the scan of a grid state's control box and the starts it gives
 * (sr_scan.c). */
#ifndef SR_SCAN_H
#define SR_SCAN_H

#include "sr_engine.h"

#define NSTART 4 /* runs of hits along a line that give starts (one or two each) */

int sre_scan_viable(const sr_model_def *d, int32_t f, const double *mg);
/* The control box and scan of state gs (written into gs; its record too, on the structured
 * path), on worker wk: wk steps the scan model, wk->wb the model (for the box). */
int sre_scan_point(worker_t *wk, sre_state_t *gs);
/* The control box of state gs only (no samples), on worker wk as sre_scan_point. */
int sre_scan_box(worker_t *wk, sre_state_t *gs);
/* Grid state i's scan samples, made now if the scan pass left them out (E->scanned[i] = 0,
 * continuation in blocks, sr_contin.h): on a scan-model work of worker wk's own (wk->ws, made
 * when first needed), the same bits as in the scan pass; wk gets the step maps. 0 or the
 * worker's error. Only the worker that has state i at hand may call it. */
int sre_grid_scan(worker_t *wk, size_t i);
/* sre_scan_point for a probe state: with E->probe_scans (the generic path), a state scanned
 * before (the same bits) takes its kept scan, else it is scanned and kept (sr_cache.h). */
int sre_scan_point_kept(worker_t *wk, sre_state_t *gs);
/* The scan pass's function for the runner (sr_grid.h; arg unused, workers on the scan model). */
void sre_scan_state(worker_t *wk, size_t i, void *arg);
int sre_line_starts(const engine_t *E, const sre_state_t *gs, const ivset *T, int along, int fix,
                    int half, int *js, double *start, int *nfirst);
int sre_fresh_line_starts(worker_t *wk, const sre_state_t *gs, const ivset *T, int c, double v,
                          int *js, double *start);
int sre_scan_meets(const engine_t *E, const sre_state_t *gs, const ivset *D);
int sre_line_hit(const sre_state_t *gs, const ivset *T, int pos, int *j, double *w);

#endif
