/* Recorded polynomials (sr_rec): CVODE's own interpolating polynomials of every step it takes,
 * kept to evaluate a phase (or a backward curve) at any time without integrating it again. */
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "sr_work.h"

void sr_rec_free(sr_rec *r) {
  if (!r) return;
  free(r->tc);
  free(r->te);
  free(r->d);
  free(r->ord);
  free(r->cpt);
  free(r->cpm);
  free(r->ye);
  memset(r, 0, sizeof *r);
}

void sr_rec_eval(const sr_rec *r, int k, double t, double *y, double *ydot) {
  const double *d = r->d + (size_t)k * SR_REC_ORD * r->ny;
  double s = t - r->tc[k];
  if (r->ny == 2 && !ydot) { /* the planar models' case: both components at once */
    double v0 = 0.0, v1 = 0.0;
    for (int j = r->ord[k]; j >= 0; --j) {
      v0 = v0 * s + d[2 * j];
      v1 = v1 * s + d[2 * j + 1];
    }
    y[0] = v0;
    y[1] = v1;
    return;
  }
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
  sr_rec_eval(r, 0, r->t0, r->y0, NULL);
  return 0;
}

/* The step CVODE took last, valid up to t_end (a root inside it ends it there). */
int sr_rec_step(sr_work *w, double t_end) {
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
  int q = -1, qlast = SR_REC_ORD - 1;
  /* the polynomial's order is the last step's: CVodeGetDky refuses a higher derivative (and
   * formats an error message for it) */
  if (CVodeGetLastOrder(w->cv, &qlast) < 0 || qlast < 0 || qlast >= SR_REC_ORD)
    qlast = SR_REC_ORD - 1;
  for (int j = 0; j <= qlast; ++j) {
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

int sr_rec_checkpoint(sr_rec *r, double t, const double *margins) {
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
  int st = sr_run_phase(w, c, k, y0, &t, yend, &term, mg);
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
  int st = sr_phase_reinit(w, c, k, y0, -w->m->tol.horizon);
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
    if (w->abort || flag < 0) {
      st = sr_solver_error(w, flag, k, tt);
      break;
    }
    if (sr_rec_step(w, tt)) {
      st = sr_set_error(SR_ENOMEM, "out of memory recording a curve");
      break;
    }
    if (flag == CV_ROOT_RETURN || flag == CV_TSTOP_RETURN) break;
  }
  w->bw = 0;
  w->rec = NULL;
  if (!st && rec->n == 0) st = sr_set_error(SR_ESOLVER, "backward curve: no step taken");
  if (!st && rec_done(rec)) st = sr_set_error(SR_ENOMEM, "out of memory recording a curve");
  return st;
}
