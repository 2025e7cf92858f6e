/* Internal: a work (sr_work: one thread's CVODE memory and scratch) and the functions the
 * step driver (sr_step.c) and the recorded polynomials (sr_record.c) share. */
#ifndef SR_WORK_H
#define SR_WORK_H

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "sr_model.h"

struct sr_work {
  const sr_model *m;
  SUNContext sun;
  void *cv;
  N_Vector y;
  SUNNonlinearSolver nls;
  int nroots;
  /* current callback context */
  sr_step_ctx *c;
  int phase;
  int abort; /* set by callbacks that fail */
  int cv_error_code;
  char cv_msg[SR_MSG];
  /* trajectory recording (sr_step_trajectory), off when tr_on == 0 */
  int tr_on;
  size_t tr_cap, tr_n;
  double *tr_t, *tr_y, tr_off;
  int32_t *tr_ph;
  /* polynomial recording (sr_record_phase / sr_record_backward), off when rec == NULL */
  sr_rec *rec;
  int bw; /* backward curve: one root, min(y[0] - bw_ymin, y[1], bw_rmax - y[1]) */
  double bw_ymin, bw_rmax;
  N_Vector dk; /* scratch for CVodeGetDky */
  /* the last two ends of phase 0 (sr_step, models with phase0_by_end_control): the same
   * model, section state and end control give the same phase 0, so it is not integrated again
   * (the scan's lines and the searches' finite differences along the other control) */
  struct p0memo {
    int ok;
    sr_model m;
    double q0[SR_MAX_Q], ue, t, y[SR_MAX_Y], mg[SR_MAX_CON];
    int term;
  } p0[2];
  int p0next;
};

/* sr_step.c: a phase from y0 (CVODE re-initialised), its errors, and one whole phase */
int sr_phase_reinit(sr_work *w, sr_step_ctx *c, int k, const double *y0, double tstop);
int sr_solver_error(sr_work *w, int flag, int k, double t);
int sr_run_phase(sr_work *w, sr_step_ctx *c, int k, const double *y0, double *t, double *yend,
                 int *term, double *margins);
/* The end of phase 0 from elsewhere than an integration (sr_step_p0): with the step's context
 * c (begin() done), 0 with the end's time *t, state y and phase 0's path margins folded into
 * mg, as sr_run_phase gives them for an END event; 1 if it cannot answer (phase 0 is then
 * integrated); < 0 on an error. */
typedef int (*sr_phase0_fn)(void *arg, sr_step_ctx *c, double *t, double *y, double *mg);
/* sr_step with phase 0's end from p0 where it answers (p0 = NULL: sr_step). */
int sr_step_p0(const sr_model *m, sr_work *w, const double *q0, const double *u, sr_phase0_fn p0,
               void *p0arg, double *q1, double *out, double *margins, int32_t *failure);

/* sr_record.c: the step CVODE took last into w->rec, valid up to t_end; a checkpoint of the
 * path margins at t */
int sr_rec_step(sr_work *w, double t_end);
int sr_rec_checkpoint(sr_rec *r, double t, const double *margins);

#endif
