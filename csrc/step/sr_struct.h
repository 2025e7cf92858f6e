/* Internal: the region engine's structured path (docs/regions.md). For models that declare
 * the structure (sr_model_def.structured), a step is evaluated without integrating it:
 *  - phase 0 does not depend on the controls up to its end event, so it is integrated once
 *    per grid state and recorded with CVODE's own polynomials (sr_rec); the end event, the
 *    pre-impact state and the path minima for any controls come from the record;
 *  - the collision is the model's own transition;
 *  - phase 1 is planar and autonomous, so trajectories cannot cross: "lands in [a, b]" is
 *    "the post-impact rate lies between the backward curves from the section at a and b".
 * These evaluations steer the scan and the NLopt solves; every endpoint is still confirmed by
 * a full step map (sr_step). */
#ifndef SR_STRUCT_H
#define SR_STRUCT_H

#include "sr_model.h"

/* Backward curves from the section, one per section state q. */
typedef struct sr_curves {
  int n, cap;
  double *q;
  sr_rec *rec;
} sr_curves;

void sr_curves_free(sr_curves *cs);
/* Adds the curve from section state q unless one is there already (exact match). */
int sr_curves_add(sr_curves *cs, const sr_model *m, sr_work *w, double q);
/* The curve of section state q, or NULL. */
const sr_rec *sr_curves_find(const sr_curves *cs, double q);
/* The rate at configuration x on curve r (NAN if the curve does not reach x). */
double sr_curve_rate(const sr_rec *r, double x);

/* One structured evaluation of a step from the recorded phase 0 of its state. */
typedef struct sr_se_out {
  double q1; /* an estimate of q1 (from the grid of curves), for the scan's brackets */
  double mg[SR_MAX_CON];
  int32_t failure;     /* as sr_step, the landing margins from the curve of q1 = 0 */
  int landed;          /* phase 1 starts (the transition went on): config and rate hold */
  double config, rate; /* phase 1's initial state */
} sr_se_out;

/* The end of phase 0 found for one value of the end control on one record: evaluations that
 * differ only in the other control reuse it (the scan's lines and the searches' finite
 * differences along it). Owned by the caller, one per thread; r = NULL: empty. */
typedef struct sr_se_memo {
  const sr_rec *r;
  unsigned long stamp;
  double s, ue;
  int ok, k; /* ok 0: the record cannot answer for this value */
  double t, y[SR_MAX_Y];
  /* pm_ok: pm holds phase 0's path margins up to t (which do not depend on the controls,
   * sr_model_def.structured) */
  int pm_ok;
  double pm[SR_MAX_CON];
} sr_se_memo;

/* Records phase 0 for state s, ending where control end_control = e_far ends it. */
int sr_se_record(const sr_model *m, sr_work *w, double s, const double *u_far, sr_rec *rec);
/* Returns 0 with o filled, 1 if the record cannot answer (the caller integrates the step),
 * < 0 on an error. grid: curves at increasing section states (q1 estimate); cache: scratch
 * of grid->n + 1 doubles owned by the caller (rates at the last configuration). With
 * want_q1 = 0 a landed step's q1 estimate is not computed (o->q1 is then NAN). */
int sr_se_step(const sr_model *m, const sr_rec *rec, double s, const double *u,
               const sr_curves *grid, double *cache, sr_se_memo *memo, int want_q1, sr_se_out *o);
/* A full step map (as sr_step) from section state s, with phase 0's end taken from r, the
 * record of phase 0 from s on the same model, where the model's structure is proven
 * (sr_model_def.phase0_proven) and r can answer; every other step is integrated whole. The
 * integrated phase 0 and the record are the same CVODE steps (the same start, tolerances and
 * events; the end control does not change them), so the two differ only in where the END root
 * is located in its step: CVODE's root finding stops within about 1e-14 of it, the record's
 * on its polynomial at the last bits. memo: as sr_se_step's (or NULL). */
int sr_se_full(const sr_model *m, sr_work *w, const sr_rec *r, double s, const double *u,
               sr_se_memo *memo, double *q1, double *mg, int32_t *failure);

#endif
