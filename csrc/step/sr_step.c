/* The step driver: integrates a model's phases with CVODE (Adams + fixed point, one memory
 * per sr_work reused through CVodeReInit), locates its events by root finding and tracks path
 * constraints. Model-agnostic. The recorded polynomials are in sr_record.c, the batches on
 * worker threads in sr_batch.c. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_work.h"

/* ---- trajectory recording ---- */
static void trace_add(sr_work *w, double t, const double *y) {
  if (!w->tr_on) return;
  if (w->tr_n < w->tr_cap) {
    int ny = w->m->def->ny;
    w->tr_t[w->tr_n] = w->tr_off + t;
    w->tr_ph[w->tr_n] = w->phase;
    memcpy(w->tr_y + w->tr_n * (size_t)ny, y, sizeof(double) * ny);
  }
  w->tr_n++;
}

/* ---- CVODE callbacks ---- */
static int cv_rhs(realtype t, N_Vector y, N_Vector ydot, void *ud) {
  sr_work *w = ud;
  if (w->m->def->rhs(w->c, w->phase, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot))) {
    w->abort = 1;
    return -1;
  }
  return 0;
}

static int cv_roots(realtype t, N_Vector y, realtype *g, void *ud) {
  sr_work *w = ud;
  if (w->bw) {
    const double *v = N_VGetArrayPointer(y);
    g[0] = fmin(v[0] - w->bw_ymin, fmin(v[1], w->bw_rmax - v[1]));
    for (int i = 1; i < w->nroots; ++i) g[i] = 1.0;
    return 0;
  }
  const sr_phase_def *ph = &w->m->def->phases[w->phase];
  for (int i = ph->nevents; i < w->nroots; ++i) g[i] = 1.0;
  if (w->m->def->roots(w->c, w->phase, t, N_VGetArrayPointer(y), g)) {
    w->abort = 1;
    return -1;
  }
  return 0;
}

static void cv_errh(int code, const char *module, const char *function, char *msg, void *ud) {
  sr_work *w = ud;
  if (code == CV_WARNING) return; /* warnings are not failures */
  w->cv_error_code = code;
  snprintf(w->cv_msg, sizeof w->cv_msg, "%s %s: %s", module ? module : "CVODE",
           function ? function : "", msg ? msg : "");
}

static int max_events(const sr_model_def *d) {
  int n = 1;
  for (int k = 0; k < d->nphases; ++k)
    if (d->phases[k].nevents > n) n = d->phases[k].nevents;
  return n;
}

void sr_work_free(sr_work *w) {
  if (!w) return;
  if (w->cv) CVodeFree(&w->cv);
  if (w->nls) SUNNonlinSolFree(w->nls);
  if (w->y) N_VDestroy(w->y);
  if (w->dk) N_VDestroy(w->dk);
  if (w->sun) SUNContext_Free(&w->sun);
  free(w);
}

#define CVCHK(call)                                                              \
  do {                                                                           \
    int f_ = (call);                                                             \
    if (f_ < 0) {                                                                \
      sr_set_error(SR_ESOLVER, "CVODE setup failed in %s (code %d)", #call, f_); \
      sr_work_free(w);                                                           \
      return SR_ESOLVER;                                                         \
    }                                                                            \
  } while (0)

int sr_work_create(const sr_model *m, sr_work **out) {
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  sr_work *w = calloc(1, sizeof *w);
  if (!w) return sr_set_error(SR_ENOMEM, "out of memory creating work");
  w->m = m;
  const sr_model_def *d = m->def;
  if (SUNContext_Create(NULL, &w->sun) != 0) {
    free(w);
    return sr_set_error(SR_ESOLVER, "SUNContext_Create failed");
  }
  w->y = N_VNew_Serial(d->ny, w->sun);
  if (!w->y) {
    sr_work_free(w);
    return sr_set_error(SR_ENOMEM, "N_VNew_Serial(%d) failed", d->ny);
  }
  N_VConst(0.0, w->y);
  w->cv = CVodeCreate(m->bdf ? CV_BDF : CV_ADAMS, w->sun);
  if (!w->cv) {
    sr_work_free(w);
    return sr_set_error(SR_ENOMEM, "CVodeCreate failed");
  }
  CVCHK(CVodeInit(w->cv, cv_rhs, 0.0, w->y));
  CVCHK(CVodeSetUserData(w->cv, w));
  CVCHK(CVodeSetErrHandlerFn(w->cv, cv_errh, w));
  CVCHK(CVodeSStolerances(w->cv, m->tol.rtol, m->tol.atol));
  CVCHK(CVodeSetMaxNumSteps(w->cv, m->tol.max_steps));
  /* CVODE keeps h (and the order) while the change it would make is below eta_max_fx
   * (default 1.5), which suits a Newton iteration's Jacobian; with the fixed-point iteration
   * there is nothing to keep, and at 1.5 the order rises late: 1.05 takes about a third fewer
   * steps for a smaller error (docs/models.md, section 1). */
  CVCHK(CVodeSetEtaFixedStepBounds(w->cv, 0.0, 1.05));
  w->nls = SUNNonlinSol_FixedPoint(w->y, 0, w->sun);
  if (!w->nls) {
    sr_work_free(w);
    return sr_set_error(SR_ENOMEM, "SUNNonlinSol_FixedPoint failed");
  }
  CVCHK(CVodeSetNonlinearSolver(w->cv, w->nls));
  w->nroots = max_events(d);
  CVCHK(CVodeRootInit(w->cv, w->nroots, cv_roots));
  CVCHK(CVodeSetNoInactiveRootWarn(w->cv));
  *out = w;
  return SR_OK;
}

/* Prepare CVODE for phase k from (0, y0) with stop time tstop. */
int sr_phase_reinit(sr_work *w, sr_step_ctx *c, int k, const double *y0, double tstop) {
  const sr_model_def *d = w->m->def;
  double *y = N_VGetArrayPointer(w->y);
  memcpy(y, y0, sizeof(double) * d->ny);
  w->c = c;
  w->phase = k;
  w->abort = 0;
  w->cv_error_code = 0;
  w->cv_msg[0] = 0;
  int dir[SR_MAX_ROOTS];
  const sr_phase_def *ph = &d->phases[k];
  for (int i = 0; i < w->nroots; ++i) dir[i] = 0;
  for (int i = 0; i < ph->nevents; ++i) {
    const sr_event_def *e = &ph->events[i];
    if (e->kind == SR_EV_PATH) {
      dir[i] = -1;    /* c falls through zero: the constraint starts to be violated */
      dir[i + 1] = 1; /* dc/dt rises through zero: an interior minimum of c */
      ++i;
    } else {
      dir[i] = e->direction;
    }
  }
  /* The absolute tolerance follows the size of the phase's initial state when that is
   * small (a slow mid-stance rate of 1e-100 is still integrated to relative accuracy). */
  double scale = 0.0;
  for (int i = 0; i < d->ny; ++i) scale = fmax(scale, fabs(y0[i]));
  double atol = w->m->tol.atol * fmin(1.0, fmax(scale, 1e-280));
  if (CVodeReInit(w->cv, 0.0, w->y) < 0 || CVodeSStolerances(w->cv, w->m->tol.rtol, atol) < 0 ||
      CVodeSetRootDirection(w->cv, dir) < 0 || CVodeSetStopTime(w->cv, tstop) < 0)
    return sr_set_error(SR_ESOLVER, "CVODE re-initialisation failed: %s", w->cv_msg);
  return SR_OK;
}

int sr_solver_error(sr_work *w, int flag, int k, double t) {
  if (w->abort)
    return sr_set_error(SR_ESOLVER, "model '%s' callback failed in phase %d at t = %.17g",
                        w->m->def->name, k, t);
  return sr_set_error(SR_ESOLVER, "CVODE failed in phase %d at t = %.17g (code %d): %s", k, t, flag,
                      w->cv_msg[0] ? w->cv_msg : "no message");
}

/* Fold path-constraint values g into the margins (minimum over the phase). */
static void fold_path(const sr_phase_def *ph, const double *g, double *margins) {
  for (int i = 0; i < ph->nevents; ++i) {
    const sr_event_def *e = &ph->events[i];
    if (e->kind != SR_EV_PATH) continue;
    double *mg = &margins[e->margin];
    if (isnan(*mg) || g[i] < *mg) *mg = g[i];
    ++i;
  }
}

/* Integrate phase k from y0 until its END event, a terminal FAIL event, or the horizon.
 * On return *t and yend hold the end; *term is 0 or the failure code that ended the step. */
int sr_run_phase(sr_work *w, sr_step_ctx *c, int k, const double *y0, double *t, double *yend,
                 int *term, double *margins) {
  const sr_model_def *d = w->m->def;
  const sr_phase_def *ph = &d->phases[k];
  double horizon = w->m->tol.horizon;
  int st = sr_phase_reinit(w, c, k, y0, horizon);
  if (st) return st;
  double g[SR_MAX_ROOTS];
  int info[SR_MAX_ROOTS];
  if (d->roots(c, k, 0.0, y0, g)) return sr_solver_error(w, 0, k, 0.0);
  fold_path(ph, g, margins);
  *term = 0;
  double tt = 0.0;
  /* recording a trajectory: CVODE returns after each internal step, which it takes exactly
   * as in CV_NORMAL mode (same steps, same roots) */
  int mode = w->tr_on || w->rec ? CV_ONE_STEP : CV_NORMAL;
  trace_add(w, 0.0, y0);
  if (w->rec && sr_rec_checkpoint(w->rec, 0.0, margins))
    return sr_set_error(SR_ENOMEM, "out of memory recording a phase");
  /* after a non-terminal root: its time and state, for a restart if CVODE refuses to go on */
  int after_root = 0;
  double t_root = 0.0, y_root[SR_MAX_Y];
  for (;;) {
    int flag = CVode(w->cv, horizon, w->y, &tt, mode);
    if (flag == CV_ILL_INPUT && after_root && !w->abort) {
      /* "root found at and very near t": a root function that stays exactly 0.0 in floating
       * point just past its root. Restart from the root (a fresh history, order 1). */
      after_root = 0;
      w->cv_error_code = 0;
      w->cv_msg[0] = 0;
      tt = t_root;
      memcpy(N_VGetArrayPointer(w->y), y_root, sizeof(double) * d->ny);
      if (CVodeReInit(w->cv, tt, w->y) < 0 || CVodeSetStopTime(w->cv, horizon) < 0)
        return sr_solver_error(w, flag, k, tt);
      continue;
    }
    after_root = 0;
    if (w->abort || flag < 0) return sr_solver_error(w, flag, k, tt);
    const double *y = N_VGetArrayPointer(w->y);
    if (w->rec && flag >= 0 && sr_rec_step(w, tt))
      return sr_set_error(SR_ENOMEM, "out of memory recording a phase");
    if (flag == CV_SUCCESS && mode == CV_ONE_STEP) {
      trace_add(w, tt, y);
      continue;
    }
    if (flag == CV_ROOT_RETURN) {
      if (CVodeGetRootInfo(w->cv, info) < 0) return sr_solver_error(w, flag, k, tt);
      if (d->roots(c, k, tt, y, g)) return sr_solver_error(w, 0, k, tt);
      int ended = 0, failed = 0;
      for (int i = 0; i < ph->nevents; ++i) {
        const sr_event_def *e = &ph->events[i];
        if (e->kind == SR_EV_PATH) {
          if (info[i] || info[i + 1]) {
            double *mg = &margins[e->margin];
            if (isnan(*mg) || g[i] < *mg) *mg = g[i];
          }
          ++i;
        } else if (info[i]) {
          if (e->kind == SR_EV_END)
            ended = 1;
          else if (!failed)
            failed = e->code;
        }
      }
      if (w->rec && !ended && sr_rec_checkpoint(w->rec, tt, margins))
        return sr_set_error(SR_ENOMEM, "out of memory recording a phase");
      if (ended || failed) {
        if (!ended) *term = failed;
        break;
      }
      /* A non-terminal root (a path constraint's crossing or minimum): go on with CVODE's
       * history. A restart here would cost the order ramp-up again, about 16 steps (the
       * lead-law leg-mass model has about 0.7 such roots per phase: 10 % of its time). */
      after_root = 1;
      t_root = tt;
      memcpy(y_root, y, sizeof(double) * d->ny);
    } else { /* CV_TSTOP_RETURN or CV_SUCCESS: the horizon passed without an END event */
      *term = SR_FAIL_STALL;
      break;
    }
  }
  const double *y = N_VGetArrayPointer(w->y);
  memcpy(yend, y, sizeof(double) * d->ny);
  if (d->roots(c, k, tt, yend, g)) return sr_solver_error(w, 0, k, tt);
  fold_path(ph, g, margins);
  trace_add(w, tt, yend);
  w->tr_off += tt;
  *t = tt;
  return SR_OK;
}

int sr_integrate_to(sr_work *w, sr_step_ctx *c, int k, const double *y0, double t_stop, double *y,
                    double *t_end, int *hit_end) {
  const sr_model_def *d = w->m->def;
  const sr_phase_def *ph = &d->phases[k];
  *hit_end = 0;
  if (!(t_stop > 0.0)) {
    memcpy(y, y0, sizeof(double) * d->ny);
    *t_end = 0.0;
    return SR_OK;
  }
  int st = sr_phase_reinit(w, c, k, y0, t_stop);
  if (st) return st;
  int info[SR_MAX_ROOTS];
  double tt = 0.0;
  for (;;) {
    int flag = CVode(w->cv, t_stop, w->y, &tt, CV_NORMAL);
    if (w->abort || flag < 0) return sr_solver_error(w, flag, k, tt);
    if (flag == CV_ROOT_RETURN) {
      if (CVodeGetRootInfo(w->cv, info) < 0) return sr_solver_error(w, flag, k, tt);
      int ended = 0;
      for (int i = 0; i < ph->nevents; ++i) {
        if (ph->events[i].kind == SR_EV_PATH) {
          ++i;
          continue;
        }
        if (info[i] && ph->events[i].kind == SR_EV_END) ended = 1;
      }
      if (ended) {
        *hit_end = 1;
        break;
      }
      if (CVodeReInit(w->cv, tt, w->y) < 0 || CVodeSetStopTime(w->cv, t_stop) < 0)
        return sr_solver_error(w, flag, k, tt);
      continue;
    }
    break; /* CV_TSTOP_RETURN: exactly at t_stop */
  }
  memcpy(y, N_VGetArrayPointer(w->y), sizeof(double) * d->ny);
  *t_end = tt;
  return SR_OK;
}

/* Phase 0 through the work's memo: a model whose phase 0 depends on the controls only through
 * control end_control gives bitwise the same phase 0 for the same model, section state and
 * value of that control (CVODE is re-initialised at every phase). Only the phase's own path
 * margins are kept: begin() sets the others from all controls. */
static int run_phase0_memo(sr_work *w, sr_step_ctx *c, const double *y0, double *t, double *yend,
                           int *term, double *mg) {
  const sr_model_def *d = w->m->def;
  const sr_phase_def *ph = &d->phases[0];
  double ue = c->u[d->end_control];
  for (int k = 0; k < 2; ++k) {
    struct p0memo *e = &w->p0[k];
    if (e->ok && e->ue == ue && !memcmp(e->q0, c->q0, sizeof(double) * d->nq) &&
        !memcmp(&e->m, c->m, sizeof e->m)) {
      *t = e->t;
      *term = e->term;
      memcpy(yend, e->y, sizeof(double) * d->ny);
      for (int i = 0; i < ph->nevents; ++i)
        if (ph->events[i].kind == SR_EV_PATH) {
          mg[ph->events[i].margin] = e->mg[i];
          ++i;
        }
      return SR_OK;
    }
  }
  int st = sr_run_phase(w, c, 0, y0, t, yend, term, mg);
  struct p0memo *e = &w->p0[w->p0next];
  e->ok = 0;
  if (st) return st;
  memcpy(&e->m, c->m, sizeof e->m);
  memcpy(e->q0, c->q0, sizeof(double) * d->nq);
  e->ue = ue;
  e->t = *t;
  e->term = *term;
  memcpy(e->y, yend, sizeof(double) * d->ny);
  for (int i = 0; i < ph->nevents; ++i)
    if (ph->events[i].kind == SR_EV_PATH) {
      e->mg[i] = mg[ph->events[i].margin];
      ++i;
    }
  e->ok = 1;
  w->p0next ^= 1;
  return SR_OK;
}

static int check_model_work(const sr_model *m, const sr_work *w) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (!w) return sr_set_error(SR_EINVAL, "work must not be NULL");
  if (w->m->def != m->def || memcmp(&w->m->tol, &m->tol, sizeof m->tol) != 0)
    return sr_set_error(SR_EINVAL, "work was created for a different model or tolerances");
  return SR_OK;
}

static int all_finite(const double *v, int n) {
  for (int i = 0; i < n; ++i)
    if (isnan(v[i])) return 0;
  return 1;
}

int sr_step(const sr_model *m, sr_work *w, const double *q0, const double *u, double *q1,
            double *out, double *margins, int32_t *failure) {
  return sr_step_p0(m, w, q0, u, NULL, NULL, q1, out, margins, failure);
}

int sr_step_p0(const sr_model *m, sr_work *w, const double *q0, const double *u, sr_phase0_fn p0,
               void *p0arg, double *q1, double *out, double *margins, int32_t *failure) {
  int st = check_model_work(m, w);
  if (st) return st;
  if (!q0 || (!u && m->def->nu > 0)) return sr_set_error(SR_EINVAL, "q0 and u must not be NULL");
  const sr_model_def *d = m->def;
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = q0, .u = u};
  char msg[SR_MSG];
  if (d->check_state(&c, msg) || d->check_control(&c, msg))
    return sr_set_error(SR_EINVAL, "%s", msg);
  double mg[SR_MAX_CON], o[SR_MAX_OUT], qq[SR_MAX_Q];
  double y[SR_MAX_Y], yend[SR_MAX_Y];
  for (int i = 0; i < d->ncon; ++i) mg[i] = NAN;
  for (int i = 0; i < d->nout; ++i) o[i] = 0.0;
  for (int i = 0; i < d->nq; ++i) qq[i] = 0.0;
  if (d->begin(&c, y, o, mg))
    return sr_set_error(SR_EINTERNAL, "model '%s': begin failed", d->name);
  int term = 0;
  for (int k = 0; k < d->nphases; ++k) {
    double t = 0.0;
    st = 1;
    if (k == 0 && p0 && !w->tr_on) st = p0(p0arg, &c, &t, yend, mg);
    if (st < 0) return st;
    if (st == 0)
      term = 0;
    else if (k == 0 && d->phase0_by_end_control && !w->tr_on && d->nphases > 1)
      st = run_phase0_memo(w, &c, y, &t, yend, &term, mg);
    else
      st = sr_run_phase(w, &c, k, y, &t, yend, &term, mg);
    if (st) return st;
    if (term || k == d->nphases - 1) {
      if (d->finish(&c, k, term, t, yend, qq, o, mg))
        return sr_set_error(SR_EINTERNAL, "model '%s': finish failed", d->name);
      break;
    }
    int tr = d->transition(&c, k, t, yend, y, o, mg);
    if (tr < 0) return sr_set_error(SR_EINTERNAL, "model '%s': transition failed", d->name);
    if (tr > 0) {
      term = tr;
      if (d->finish(&c, k + 1, term, 0.0, y, qq, o, mg))
        return sr_set_error(SR_EINTERNAL, "model '%s': finish failed", d->name);
      break;
    }
  }
  int code = SR_FAIL_NONE;
  for (int i = 0; i < d->ncon; ++i)
    if (!isnan(mg[i]) && mg[i] < 0.0) {
      code = d->margin_codes[i];
      break;
    }
  if (code == SR_FAIL_NONE) code = term;
  for (int i = 0; i < d->ncon; ++i)
    if (isnan(mg[i]))
      mg[i] = SR_UNREACHED; /* never reached: the step ended before it */
    else if (mg[i] > SR_UNLIMITED)
      mg[i] = SR_UNLIMITED; /* no limit (p_max = INFINITY) */
    else if (mg[i] < SR_UNREACHED)
      mg[i] = SR_UNREACHED;
  if (!all_finite(qq, d->nq) || !all_finite(o, d->nout))
    return sr_set_error(SR_EINTERNAL, "model '%s' produced NaN for q0[0] = %.17g", d->name, q0[0]);
  if (q1) memcpy(q1, qq, sizeof(double) * d->nq);
  if (out) memcpy(out, o, sizeof(double) * d->nout);
  if (margins) memcpy(margins, mg, sizeof(double) * d->ncon);
  if (failure) *failure = code;
  return SR_OK;
}

int sr_step_trajectory(const sr_model *m, sr_work *w, const double *q0, const double *u, size_t cap,
                       double *t, int32_t *phase, double *y, size_t *count) {
  int st = check_model_work(m, w);
  if (st) return st;
  if (!count) return sr_set_error(SR_EINVAL, "count must not be NULL");
  if (cap > 0 && (!t || !phase || !y))
    return sr_set_error(SR_EINVAL, "t, phase and y must not be NULL when cap = %zu", cap);
  w->tr_on = 1;
  w->tr_cap = cap;
  w->tr_n = 0;
  w->tr_t = t;
  w->tr_y = y;
  w->tr_ph = phase;
  w->tr_off = 0.0;
  st = sr_step(m, w, q0, u, NULL, NULL, NULL, NULL);
  w->tr_on = 0;
  w->tr_t = w->tr_y = NULL;
  w->tr_ph = NULL;
  *count = w->tr_n;
  return st;
}

int sr_model_probe(const sr_model *m, const double *q0, const double *u, int phase, const double *y,
                   double *vals) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  const sr_model_def *d = m->def;
  if (!d->probe || d->nprobe == 0)
    return sr_set_error(SR_EINVAL, "model '%s' has no probe quantities", d->name);
  if (!q0 || !u || !y || !vals)
    return sr_set_error(SR_EINVAL, "q0, u, y and vals must not be NULL");
  if (phase < 0 || phase >= d->nphases)
    return sr_set_error(SR_EINVAL, "phase must be in [0, %d], got %d", d->nphases - 1, phase);
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = q0, .u = u};
  char msg[SR_MSG];
  if (d->check_state(&c, msg) || d->check_control(&c, msg))
    return sr_set_error(SR_EINVAL, "%s", msg);
  for (int i = 0; i < d->ny; ++i)
    if (!isfinite(y[i])) return sr_set_error(SR_EINVAL, "y[%d] must be finite, got %.17g", i, y[i]);
  double y0[SR_MAX_Y], o[SR_MAX_OUT], mg[SR_MAX_CON];
  if (d->begin(&c, y0, o, mg))
    return sr_set_error(SR_EINTERNAL, "model '%s': begin failed", d->name);
  if (d->probe(&c, phase, y, vals))
    return sr_set_error(SR_EINVAL, "model '%s': probe failed at this state", d->name);
  for (int i = 0; i < d->nprobe; ++i)
    if (!isfinite(vals[i])) {
      char ys[SR_MSG / 2];
      size_t at = 0;
      for (int k = 0; k < d->ny && at < sizeof ys; ++k)
        at += (size_t)snprintf(ys + at, sizeof ys - at, "%s%.17g", k ? ", " : "", y[k]);
      return sr_set_error(SR_EINVAL,
                          "model '%s': the ODE state y = (%s) of phase %d is out "
                          "of range (probe quantity '%s' is not finite)",
                          d->name, ys, phase, d->probe_names[i]);
    }
  return SR_OK;
}

int sr_control_bounds(const sr_model *m, sr_work *w, const double *q0, double *lo, double *hi) {
  int st = check_model_work(m, w);
  if (st) return st;
  if (!q0 || !lo || !hi) return sr_set_error(SR_EINVAL, "q0, lo and hi must not be NULL");
  const sr_model_def *d = m->def;
  double u0[SR_MAX_U] = {0};
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = q0, .u = u0};
  char msg[SR_MSG];
  if (d->check_state(&c, msg)) return sr_set_error(SR_EINVAL, "%s", msg);
  return d->control_bounds(&c, w, lo, hi);
}