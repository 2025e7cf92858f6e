/* The step driver: integrates a model's phases with CVODE (Adams + fixed point, one memory
 * per sr_work reused through CVodeReInit), locates its events by root finding, tracks path
 * constraints, and runs batches on worker threads. Model-agnostic. */
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "sr_model.h"
#include "sr_parfor.h"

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
  int bw;            /* backward curve: one root, min(y[0] - bw_ymin, y[1], bw_rmax - y[1]) */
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

/* ---- recorded polynomials ---- */
void sr_rec_free(sr_rec *r) {
  if (!r) return;
  free(r->tc); free(r->te); free(r->d); free(r->ord); free(r->cpt); free(r->cpm); free(r->ye);
  memset(r, 0, sizeof *r);
}

void sr_rec_eval(const sr_rec *r, int k, double t, double *y, double *ydot) {
  const double *d = r->d + (size_t)k * SR_REC_ORD * r->ny;
  double s = t - r->tc[k];
  for (int i = 0; i < r->ny; ++i) {
    double v = 0.0, dv = 0.0;
    for (int j = r->ord[k]; j >= 0; --j) {
      if (ydot && j > 0) dv = dv * s + j * d[j * r->ny + i];
      v = v * s + d[j * r->ny + i];
    }
    y[i] = v;
    if (ydot) ydot[i] = dv;
  }
}

static int rec_grow(sr_rec *r) {
  int cap = r->cap ? 2 * r->cap : 128;
  double *tc = realloc(r->tc, sizeof(double) * cap);
  if (tc) r->tc = tc;
  double *te = realloc(r->te, sizeof(double) * cap);
  if (te) r->te = te;
  double *d = realloc(r->d, sizeof(double) * cap * SR_REC_ORD * r->ny);
  if (d) r->d = d;
  int *o = realloc(r->ord, sizeof(int) * cap);
  if (o) r->ord = o;
  if (!tc || !te || !d || !o) return -1;
  r->cap = cap;
  return 0;
}

/* The states at the steps' ends, once the record is complete (te no longer moves). */
static int rec_done(sr_rec *r) {
  if (r->n == 0) return 0;
  free(r->ye);
  if (!(r->ye = malloc(sizeof(double) * (size_t)r->n * r->ny))) return -1;
  for (int k = 0; k < r->n; ++k) sr_rec_eval(r, k, r->te[k], r->ye + (size_t)k * r->ny, NULL);
  return 0;
}

/* The step CVODE took last, valid up to t_end (a root inside it ends it there). */
static int rec_step(sr_work *w, double t_end) {
  sr_rec *r = w->rec;
  double tcur;
  if (CVodeGetCurrentTime(w->cv, &tcur) < 0) return -1;
  if (r->n > 0 && r->tc[r->n - 1] == tcur) { /* already recorded: a root inside it */
    r->te[r->n - 1] = t_end;
    return 0;
  }
  if (r->n == r->cap && rec_grow(r)) return -1;
  double *d = r->d + (size_t)r->n * SR_REC_ORD * r->ny, fact = 1.0;
  if (!w->dk && !(w->dk = N_VClone(w->y))) return -1;
  N_Vector dk = w->dk;
  int q = -1;
  for (int j = 0; j < SR_REC_ORD; ++j) {
    if (CVodeGetDky(w->cv, tcur, j, dk) < 0) break;
    if (j > 0) fact *= j;
    const double *v = N_VGetArrayPointer(dk);
    for (int i = 0; i < r->ny; ++i) d[j * r->ny + i] = v[i] / fact;
    q = j;
  }
  if (q < 0) return -1;
  r->tc[r->n] = tcur;
  r->te[r->n] = t_end;
  r->ord[r->n] = q;
  r->n++;
  return 0;
}

static int rec_checkpoint(sr_rec *r, double t, const double *margins) {
  if (r->ncp == r->cpcap) {
    int cap = r->cpcap ? 2 * r->cpcap : 8;
    double *a = realloc(r->cpt, sizeof(double) * cap);
    if (a) r->cpt = a;
    double *b = realloc(r->cpm, sizeof(double) * cap * SR_MAX_CON);
    if (b) r->cpm = b;
    if (!a || !b) return -1;
    r->cpcap = cap;
  }
  r->cpt[r->ncp] = t;
  memcpy(r->cpm + (size_t)r->ncp * SR_MAX_CON, margins, sizeof(double) * SR_MAX_CON);
  r->ncp++;
  return 0;
}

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

#define CVCHK(call)                                                                       \
  do {                                                                                    \
    int f_ = (call);                                                                      \
    if (f_ < 0) {                                                                         \
      sr_set_error(SR_ESOLVER, "CVODE setup failed in %s (code %d)", #call, f_);         \
      sr_work_free(w);                                                                    \
      return SR_ESOLVER;                                                                  \
    }                                                                                     \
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
  w->cv = CVodeCreate(CV_ADAMS, w->sun);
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
static int phase_reinit(sr_work *w, sr_step_ctx *c, int k, const double *y0, double tstop) {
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
      dir[i] = -1;     /* c falls through zero: the constraint starts to be violated */
      dir[i + 1] = 1;  /* dc/dt rises through zero: an interior minimum of c */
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

static int solver_error(sr_work *w, int flag, int k, double t) {
  if (w->abort)
    return sr_set_error(SR_ESOLVER, "model '%s' callback failed in phase %d at t = %.17g",
                        w->m->def->name, k, t);
  return sr_set_error(SR_ESOLVER, "CVODE failed in phase %d at t = %.17g (code %d): %s", k, t,
                      flag, w->cv_msg[0] ? w->cv_msg : "no message");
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
static int run_phase(sr_work *w, sr_step_ctx *c, int k, const double *y0, double *t,
                     double *yend, int *term, double *margins) {
  const sr_model_def *d = w->m->def;
  const sr_phase_def *ph = &d->phases[k];
  double horizon = w->m->tol.horizon;
  int st = phase_reinit(w, c, k, y0, horizon);
  if (st) return st;
  double g[SR_MAX_ROOTS];
  int info[SR_MAX_ROOTS];
  if (d->roots(c, k, 0.0, y0, g)) return solver_error(w, 0, k, 0.0);
  fold_path(ph, g, margins);
  *term = 0;
  double tt = 0.0;
  /* recording a trajectory: CVODE returns after each internal step, which it takes exactly
   * as in CV_NORMAL mode (same steps, same roots) */
  int mode = w->tr_on || w->rec ? CV_ONE_STEP : CV_NORMAL;
  trace_add(w, 0.0, y0);
  if (w->rec && rec_checkpoint(w->rec, 0.0, margins))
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
        return solver_error(w, flag, k, tt);
      continue;
    }
    after_root = 0;
    if (w->abort || flag < 0) return solver_error(w, flag, k, tt);
    const double *y = N_VGetArrayPointer(w->y);
    if (w->rec && flag >= 0 && rec_step(w, tt))
      return sr_set_error(SR_ENOMEM, "out of memory recording a phase");
    if (flag == CV_SUCCESS && mode == CV_ONE_STEP) {
      trace_add(w, tt, y);
      continue;
    }
    if (flag == CV_ROOT_RETURN) {
      if (CVodeGetRootInfo(w->cv, info) < 0) return solver_error(w, flag, k, tt);
      if (d->roots(c, k, tt, y, g)) return solver_error(w, 0, k, tt);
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
          if (e->kind == SR_EV_END) ended = 1;
          else if (!failed) failed = e->code;
        }
      }
      if (w->rec && !ended && rec_checkpoint(w->rec, tt, margins))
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
  if (d->roots(c, k, tt, yend, g)) return solver_error(w, 0, k, tt);
  fold_path(ph, g, margins);
  trace_add(w, tt, yend);
  w->tr_off += tt;
  *t = tt;
  return SR_OK;
}

static atomic_ulong rec_stamps;

int sr_record_phase(sr_work *w, sr_step_ctx *c, int k, const double *y0, sr_rec *rec) {
  const sr_model_def *d = w->m->def;
  double mg[SR_MAX_CON], t, yend[SR_MAX_Y];
  int term = 0;
  for (int i = 0; i < SR_MAX_CON; ++i) mg[i] = NAN;
  memset(rec, 0, sizeof *rec);
  rec->stamp = atomic_fetch_add(&rec_stamps, 1) + 1;
  rec->ny = d->ny;
  w->rec = rec;
  int st = run_phase(w, c, k, y0, &t, yend, &term, mg);
  w->rec = NULL;
  rec->end = term;
  if (!st && rec->n == 0) st = sr_set_error(SR_ESOLVER, "recording phase %d: no step taken", k);
  if (!st && rec_done(rec)) st = sr_set_error(SR_ENOMEM, "out of memory recording a phase");
  return st;
}

int sr_record_backward(sr_work *w, sr_step_ctx *c, int k, const double *y0, double ymin,
                       double rmax, sr_rec *rec) {
  const sr_model_def *d = w->m->def;
  memset(rec, 0, sizeof *rec);
  rec->ny = d->ny;
  int st = phase_reinit(w, c, k, y0, -w->m->tol.horizon);
  if (st) return st;
  int dir[SR_MAX_ROOTS] = {0};
  dir[0] = -1;
  CVodeSetRootDirection(w->cv, dir);
  w->bw = 1;
  w->bw_ymin = ymin;
  w->bw_rmax = rmax;
  w->rec = rec;
  double tt = 0.0;
  for (;;) {
    int flag = CVode(w->cv, -w->m->tol.horizon, w->y, &tt, CV_ONE_STEP);
    if (w->abort || flag < 0) { st = solver_error(w, flag, k, tt); break; }
    if (rec_step(w, tt)) { st = sr_set_error(SR_ENOMEM, "out of memory recording a curve"); break; }
    if (flag == CV_ROOT_RETURN || flag == CV_TSTOP_RETURN) break;
  }
  w->bw = 0;
  w->rec = NULL;
  if (!st && rec->n == 0) st = sr_set_error(SR_ESOLVER, "backward curve: no step taken");
  if (!st && rec_done(rec)) st = sr_set_error(SR_ENOMEM, "out of memory recording a curve");
  return st;
}

int sr_integrate_to(sr_work *w, sr_step_ctx *c, int k, const double *y0, double t_stop,
                    double *y, double *t_end, int *hit_end) {
  const sr_model_def *d = w->m->def;
  const sr_phase_def *ph = &d->phases[k];
  *hit_end = 0;
  if (!(t_stop > 0.0)) {
    memcpy(y, y0, sizeof(double) * d->ny);
    *t_end = 0.0;
    return SR_OK;
  }
  int st = phase_reinit(w, c, k, y0, t_stop);
  if (st) return st;
  int info[SR_MAX_ROOTS];
  double tt = 0.0;
  for (;;) {
    int flag = CVode(w->cv, t_stop, w->y, &tt, CV_NORMAL);
    if (w->abort || flag < 0) return solver_error(w, flag, k, tt);
    if (flag == CV_ROOT_RETURN) {
      if (CVodeGetRootInfo(w->cv, info) < 0) return solver_error(w, flag, k, tt);
      int ended = 0;
      for (int i = 0; i < ph->nevents; ++i) {
        if (ph->events[i].kind == SR_EV_PATH) { ++i; continue; }
        if (info[i] && ph->events[i].kind == SR_EV_END) ended = 1;
      }
      if (ended) { *hit_end = 1; break; }
      if (CVodeReInit(w->cv, tt, w->y) < 0 || CVodeSetStopTime(w->cv, t_stop) < 0)
        return solver_error(w, flag, k, tt);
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
  int st = run_phase(w, c, 0, y0, t, yend, term, mg);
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
  if (d->begin(&c, y, o, mg)) return sr_set_error(SR_EINTERNAL, "model '%s': begin failed", d->name);
  int term = 0;
  for (int k = 0; k < d->nphases; ++k) {
    double t = 0.0;
    if (k == 0 && d->phase0_by_end_control && !w->tr_on && d->nphases > 1)
      st = run_phase0_memo(w, &c, y, &t, yend, &term, mg);
    else
      st = run_phase(w, &c, k, y, &t, yend, &term, mg);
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
    if (!isnan(mg[i]) && mg[i] < 0.0) { code = d->margin_codes[i]; break; }
  if (code == SR_FAIL_NONE) code = term;
  for (int i = 0; i < d->ncon; ++i)
    if (isnan(mg[i])) mg[i] = SR_UNREACHED; /* never reached: the step ended before it */
    else if (mg[i] > SR_UNLIMITED) mg[i] = SR_UNLIMITED; /* no limit (p_max = INFINITY) */
    else if (mg[i] < SR_UNREACHED) mg[i] = SR_UNREACHED;
  if (!all_finite(qq, d->nq) || !all_finite(o, d->nout))
    return sr_set_error(SR_EINTERNAL, "model '%s' produced NaN for q0[0] = %.17g", d->name, q0[0]);
  if (q1) memcpy(q1, qq, sizeof(double) * d->nq);
  if (out) memcpy(out, o, sizeof(double) * d->nout);
  if (margins) memcpy(margins, mg, sizeof(double) * d->ncon);
  if (failure) *failure = code;
  return SR_OK;
}

int sr_step_trajectory(const sr_model *m, sr_work *w, const double *q0, const double *u,
                       size_t cap, double *t, int32_t *phase, double *y, size_t *count) {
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

int sr_model_probe(const sr_model *m, const double *q0, const double *u, int phase,
                   const double *y, double *vals) {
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
    if (!isfinite(y[i]))
      return sr_set_error(SR_EINVAL, "y[%d] must be finite, got %.17g", i, y[i]);
  double y0[SR_MAX_Y], o[SR_MAX_OUT], mg[SR_MAX_CON];
  if (d->begin(&c, y0, o, mg)) return sr_set_error(SR_EINTERNAL, "model '%s': begin failed", d->name);
  if (d->probe(&c, phase, y, vals))
    return sr_set_error(SR_EINVAL, "model '%s': probe failed at this state", d->name);
  for (int i = 0; i < d->nprobe; ++i)
    if (!isfinite(vals[i])) {
      char ys[SR_MSG / 2];
      size_t at = 0;
      for (int k = 0; k < d->ny && at < sizeof ys; ++k)
        at += (size_t)snprintf(ys + at, sizeof ys - at, "%s%.17g", k ? ", " : "", y[k]);
      return sr_set_error(SR_EINVAL, "model '%s': the ODE state y = (%s) of phase %d is out "
                          "of range (probe quantity '%s' is not finite)", d->name, ys, phase,
                          d->probe_names[i]);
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

/* ---- batches on worker threads ---- */
typedef struct {
  size_t err_index;
  int status;
  char msg[SR_MSG];
} job_t;

typedef struct {
  const sr_model *m;
  const double *q0, *u;
  double *q1, *out, *margins, *lo, *hi;
  int32_t *failure;
  int bounds; /* 0: steps, 1: control bounds */
  job_t *jobs; /* one per chunk */
} batch_t;

/* One chunk of the batch, with a work of its own; stops at its first error. */
static int run_job(void *arg, int worker, size_t chunk, size_t i0, size_t i1) {
  const batch_t *b = arg;
  job_t *j = &b->jobs[chunk];
  const sr_model_def *d = b->m->def;
  sr_work *w = NULL;
  (void)worker;
  j->status = sr_work_create(b->m, &w);
  if (j->status) {
    j->err_index = i0;
    snprintf(j->msg, sizeof j->msg, "%s", sr_errmsg());
    return 0;
  }
  for (size_t i = i0; i < i1; ++i) {
    int st;
    if (b->bounds)
      st = sr_control_bounds(b->m, w, b->q0 + i * d->nq, b->lo + i * d->nu, b->hi + i * d->nu);
    else
      st = sr_step(b->m, w, b->q0 + i * d->nq, b->u + i * d->nu,
                   b->q1 ? b->q1 + i * d->nq : NULL, b->out ? b->out + i * d->nout : NULL,
                   b->margins ? b->margins + i * d->ncon : NULL,
                   b->failure ? b->failure + i : NULL);
    if (st) {
      j->status = st;
      j->err_index = i;
      snprintf(j->msg, sizeof j->msg, "%s", sr_errmsg());
      break;
    }
  }
  sr_work_free(w);
  return 0; /* the worker goes on with the next chunk: every chunk is run */
}

/* The batch in one chunk per thread (chunk k: [n k / threads, n (k + 1) / threads)). */
static int run_batch(batch_t *b, size_t n, int threads) {
  if (threads < 1 || threads > 256)
    return sr_set_error(SR_EINVAL, "threads must be in [1, 256], got %d", threads);
  if (n == 0) return sr_set_error(SR_EINVAL, "n must be >= 1, got 0 (empty arrays)");
  if ((size_t)threads > n) threads = (int)n;
  /* on the heap: a caller's thread may have a small stack */
  job_t *jobs = calloc((size_t)threads, sizeof *jobs); /* status SR_OK, no message */
  if (!jobs) return sr_set_error(SR_ENOMEM, "out of memory for %d threads", threads);
  b->jobs = jobs;
  sr_parfor(n, (size_t)threads, threads, NULL, run_job, b, NULL);
  int st = SR_OK;
  for (int k = 0; k < threads && !st; ++k) /* report the error at the smallest index */
    if (jobs[k].status)
      st = sr_set_error(jobs[k].status, "at index %zu: %s", jobs[k].err_index, jobs[k].msg);
  free(jobs);
  return st;
}

int sr_step_batch(const sr_model *m, size_t n, const double *q0, const double *u, int threads,
                  double *q1, double *out, double *margins, int32_t *failure) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (n > 0 && (!q0 || (!u && m->def->nu > 0)))
    return sr_set_error(SR_EINVAL, "q0 and u must not be NULL");
  batch_t j = {.m = m, .q0 = q0, .u = u, .q1 = q1, .out = out, .margins = margins,
               .failure = failure, .bounds = 0};
  return run_batch(&j, n, threads);
}

int sr_control_bounds_batch(const sr_model *m, size_t n, const double *q0, int threads,
                            double *lo, double *hi) {
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (n > 0 && (!q0 || !lo || !hi))
    return sr_set_error(SR_EINVAL, "q0, lo and hi must not be NULL");
  batch_t j = {.m = m, .q0 = q0, .lo = lo, .hi = hi, .bounds = 1};
  return run_batch(&j, n, threads);
}
