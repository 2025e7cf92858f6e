/* The region engine's driver: n-step controllable regions, extended regions, minimum steps
 * and the viability kernel of any model with a 1-D section state and 1 or 2 controls (one
 * control: the second is a point, 0, with one scan sample, so the passes are those of two
 * controls with an extended region for control 0 only; docs/regions.md, "One control"). It checks
 * the options and sequences the stages (the scan, then per step the projections, the join
 * with the previous step, the neighbour repair and pre(C); then the kernel), each in a file
 * of its own (docs/regions.md, "Files"); it also holds the result's accessors. The engine sees
 * a model only through sr_step / sr_control_bounds and the model's dimensions and scan caps.
 *
 * Per grid state: a scan of the control box (cached: it does not depend on the target), then
 * for each target the pieces of the projections onto each control, bracketed by scan columns
 * (rows); each piece's endpoints are refined by NLopt (SLSQP with forward-difference
 * gradients, COBYLA as fallback) inside their bracket, and confirmed by the step map. The
 * boundaries of pre(T) between grid states are refined the same way with the state as a third
 * variable. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_contin.h"
#include "sr_endpoint.h"
#include "sr_engine.h"
#include "sr_grid.h"
#include "sr_preimage.h"
#include "sr_repair.h"
#include "sr_scan.h"
#include "sr_structpath.h"
#include "sr_options.h"

/* ---------------------------------------------------------------- options, results */
struct sr_regions {
  size_t N;
  int M[2];
  double *s;
  int nsteps;
  ivset *C;       /* [nsteps + 1] */
  ivset *ext;     /* [(n - 1) * 2 * N + c * N + i], n = 1..nsteps */
  double **ext_u; /* per ext set: its intervals' witnesses (sr_regions_extended_ends) */
  int conv[3];
  int32_t *min_steps;
  int nu; /* the model's controls: extended regions of controls 0 .. nu - 1 */
  ivset kernel;
  int kernel_iters;
  long evals, endpoints, unconfirmed;
  /* the ends of C_n ([nsteps + 1]) and of the kernel with their witnesses
   * (sr_regions_C_ends): 6 doubles and 2 kinds per interval; the kernel's previous iterate */
  double **C_w, *K_w;
  int32_t **C_kind, *K_kind;
  ivset kernel_prev;
  long contin[2]; /* blocks continued, and scanned in full instead (sr_contin.h) */
};

void sre_regions_contin(const sr_regions *r, long *continued, long *full) {
  *continued = r ? r->contin[0] : 0;
  *full = r ? r->contin[1] : 0;
}

void sr_regions_free(sr_regions *r) {
  if (!r) return;
  if (r->C)
    for (int n = 0; n <= r->nsteps; ++n) sr_ivs_free(&r->C[n]);
  if (r->ext)
    for (size_t k = 0; k < (size_t)r->nsteps * 2 * r->N; ++k) sr_ivs_free(&r->ext[k]);
  if (r->ext_u)
    for (size_t k = 0; k < (size_t)r->nsteps * 2 * r->N; ++k) free(r->ext_u[k]);
  free(r->ext_u);
  if (r->C_w)
    for (int n = 0; n <= r->nsteps; ++n) free(r->C_w[n]);
  if (r->C_kind)
    for (int n = 0; n <= r->nsteps; ++n) free(r->C_kind[n]);
  free(r->C_w);
  free(r->C_kind);
  free(r->K_w);
  free(r->K_kind);
  sr_ivs_free(&r->kernel_prev);
  free(r->C);
  free(r->ext);
  free(r->s);
  free(r->min_steps);
  sr_ivs_free(&r->kernel);
  free(r);
}

/* The model with looser tolerances for the scan, which only brackets pieces
 * (docs/regions.md, "Rules": "Scan tolerances"). */
static void init_scan_model(engine_t *E) {
  E->scan_m = *E->m;
  E->scan_m.tol.rtol = fmax(E->m->tol.rtol, 1e-7);
  E->scan_m.tol.atol = fmax(E->m->tol.atol, 1e-9);
}

/* ---- the option checks: each rule of the input a function, check_opts their sequence ---- */
/* The engine's models: a 1-D section state and 1 or 2 controls. */
static int check_dims(const sr_model *m, char *msg) {
  if (m->def->nq != 1 || m->def->nu < 1 || m->def->nu > 2) {
    snprintf(msg, SR_MSG,
             "the region engine needs a 1-D state and 1 or 2 controls; model '%s' has "
             "%d and %d",
             m->def->name, m->def->nq, m->def->nu);
    return SR_EINVAL;
  }
  return SR_OK;
}

/* The target is given, with a count in range (checked before the target is read). */
static int check_target_given(const double *target, size_t nt, char *msg) {
  if (!target) {
    snprintf(msg, SR_MSG, "target must not be NULL");
    return SR_EINVAL;
  }
  if (nt < 1 || nt > 10000) {
    snprintf(msg, SR_MSG, "ntarget (the target's intervals) must be in [1, 10000], got %zu", nt);
    return SR_EINVAL;
  }
  return SR_OK;
}

/* The state interval's ends are states of the model (a grid state outside would fail). */
static int check_state_ends(const sr_model *m, const sr_region_opts *o, char *msg) {
  double q[SR_MAX_Q] = {0};
  sr_step_ctx c = {.m = m, .params = m->params, .lim = &m->lim, .q0 = q};
  for (int e = 0; e < 2; ++e) {
    char why[SR_MSG];
    q[0] = e ? o->state_hi : o->state_lo;
    if (m->def->check_state(&c, why)) {
      snprintf(msg, SR_MSG, "%s = %.17g is not a state of model '%s' (%.300s)",
               e ? "state_hi" : "state_lo", q[0], m->def->name, why);
      return SR_EINVAL;
    }
  }
  return SR_OK;
}

/* A model with landing margins lands in q1 >= 0 (sr_model.h): its states and targets too. */
static int check_landing_sign(const sr_model *m, const double *target, size_t nt,
                              const sr_region_opts *o, char *msg) {
  if (!m->def->margin_landing) return SR_OK;
  if (o->state_lo < 0.0) {
    snprintf(msg, SR_MSG,
             "state_lo must be >= 0 for model '%s' (its states are >= 0), got "
             "%.17g",
             m->def->name, o->state_lo);
    return SR_EINVAL;
  }
  for (size_t k = 0; target && k < 2 * nt; ++k)
    if (target[k] < 0.0) {
      snprintf(msg, SR_MSG,
               "target values must be >= 0 for model '%s' (its states are "
               ">= 0), got %.17g",
               m->def->name, target[k]);
      return SR_EINVAL;
    }
  return SR_OK;
}

/* The scan samples of the second control: scan[1], or one for a one-control model. */
static int scan_m1(const sr_model *m, const sr_region_opts *o) {
  return m->def->nu == 2 ? o->scan[1] : 1;
}

/* The scan's cells fit in memory. */
static int check_scan_cells(const sr_model *m, const sr_region_opts *o, char *msg) {
  if ((double)o->grid * o->scan[0] * scan_m1(m, o) > SR_MAX_SCAN_CELLS) {
    snprintf(msg, SR_MSG, "grid * scan[0] * scan[1] must be <= %d (memory), got %.0f",
             SR_MAX_SCAN_CELLS, (double)o->grid * o->scan[0] * scan_m1(m, o));
    return SR_EINVAL;
  }
  return SR_OK;
}

/* Each target interval is finite, lo <= hi, inside the state interval. */
static int check_target_intervals(const double *target, size_t nt, const sr_region_opts *o,
                                  char *msg) {
  for (size_t k = 0; k < nt; ++k) {
    double a = target[2 * k], b = target[2 * k + 1];
    if (!isfinite(a) || !isfinite(b) || a > b || a < o->state_lo || b > o->state_hi) {
      snprintf(msg, SR_MSG,
               "target interval %zu must be finite with lo <= hi inside the state "
               "interval [%.17g, %.17g], got [%.17g, %.17g]",
               k, o->state_lo, o->state_hi, a, b);
      return SR_EINVAL;
    }
  }
  return SR_OK;
}

static int check_opts(const sr_model *m, const double *target, size_t nt, const sr_region_opts *o,
                      char *msg) {
  if (check_dims(m, msg) || check_target_given(target, nt, msg)) return SR_EINVAL;
  /* each field in its range (the option table, sr_options.c) */
  if (sr_region_opts_check_ranges(o, msg)) return SR_EINVAL;
  if (check_state_ends(m, o, msg) || check_landing_sign(m, target, nt, o, msg) ||
      check_scan_cells(m, o, msg) || check_target_intervals(target, nt, o, msg))
    return SR_EINVAL;
  return SR_OK;
}

/* The scale below which the engine's ends are not guaranteed to tol: a range of step lengths
 * under max(10 tol, atol / tol). At small speeds L the landing is resolved only to what the
 * step map's atol allows, about 2 L atol in q|q|, and an end of a control the landing depends
 * on weakly (the LIP's step time, by about L^2 per unit) moves by about atol / L
 * (docs/regions.md, "Rules": "The landing at small speeds"). */
static int check_scale(const sr_model *m, const sr_region_opts *o) {
  double range = m->lim.x_max - m->lim.x_min, need = fmax(10.0 * o->tol, m->tol.atol / o->tol);
  if (!(range >= need))
    return sr_set_error(SR_EINVAL,
                        "the range of step lengths x_max - x_min must be >= "
                        "max(10 tol, atol / tol) = %.6g for regions to hold to tol (tol %.6g, "
                        "atol %.6g), got %.6g",
                        need, o->tol, m->tol.atol, range);
  return SR_OK;
}

/* Build with -DSR_PROFILE_STAGES to print each stage's time and step maps to stderr, with
 * the step maps by what asked for them and the NLopt runs (docs/regions.md, "Profiling"). */
#ifdef SR_PROFILE_STAGES
/* One stage's line, then the breakdown of the grid workers' and the driver's (drv, or NULL)
 * step maps, which it resets. */
static void prof_print(int n, const char *name, double secs, long maps, engine_t *E,
                       worker_t *drv) {
  static const char *kind[SRE_PK_N] = {"other",   "scan",   "search", "diff u0",
                                       "diff u1", "diff s", "confirm"};
  sre_prof_t p = E->prof;
  if (drv) sre_prof_add(&p, &drv->prof);
  fprintf(stderr, "step %d %-8s %8.3f s %8ld maps\n", n, name, secs, maps);
  for (int k = 0; k < SRE_PK_N; ++k)
    if (p.maps[k])
      fprintf(stderr, "    %-8s %8ld maps %8.3f s %7.1f us/map\n", kind[k], p.maps[k], p.secs[k],
              1e6 * p.secs[k] / (double)p.maps[k]);
  for (int a = 0; a < 2; ++a)
    if (p.runs[a])
      fprintf(stderr, "    %-8s %8ld runs %8ld maps %7.1f maps/run\n", a ? "COBYLA" : "SLSQP",
              p.runs[a], p.run_maps[a], (double)p.run_maps[a] / (double)p.runs[a]);
  static const char *cp[SRE_CP_N] = {"anchors", "halves", "active", "scanned", "chains",
                                     "edge",    "bound",  "free",   "refused"};
  for (int k = 0; k < SRE_CP_N; ++k)
    if (p.cp_n[k] || p.cp_maps[k])
      fprintf(stderr, "    contin %-8s %8ld maps %6ld %s\n", cp[k], p.cp_maps[k], p.cp_n[k],
              k < SRE_CP_CHAIN ? "states" : (k == SRE_CP_CHAIN ? "states continued" : "ends"));
  memset(&E->prof, 0, sizeof E->prof);
  if (drv) memset(&drv->prof, 0, sizeof drv->prof);
}
/* in scope: the engine E (a pointer), the result R and the driver's worker drv (or NULL) */
#define PROF(n, name, stmt)                                                                     \
  do {                                                                                          \
    double t0_ = sre_prof_now();                                                                \
    long e0_ = R->evals + (drv ? drv->evals : 0);                                               \
    stmt;                                                                                       \
    prof_print(n, name, sre_prof_now() - t0_, R->evals + (drv ? drv->evals : 0) - e0_, E, drv); \
  } while (0)
#else
#define PROF(n, name, stmt) stmt
#endif

/* ---- one step n of C: its passes, each a function, compute_steps their sequence ---- */
/* Projection: every grid state's feasible set projected onto C_{n-1} whole. Controls that land
 * in C_{n-1} land in C_{n-2} (the previous step's result, joined in after) or in the new part D
 * of C_{n-1}: a state whose scan meets nothing of D keeps the previous result, and an end that
 * falls inside the previous step's confirmed pieces (pext) is not confirmed again
 * (docs/regions.md, "Projection onto the whole target"). */
static int step_project(engine_t *E, sr_regions *R, worker_t *drv, int n, const ivset *Tn,
                        const ivset *Tp, const ivset *D, const ivset *pext, point_out_t *outs,
                        const point_out_t *pouts) {
  sre_project_args pa = {
      .T = Tn, .outs = outs, .need_p = E->nu == 2, .dnew = D, .cover = pext, .reuse = E->reuse};
  sre_pass_t proj = {.state = sre_project_state, .arg = &pa};
  int status = sre_se_target(E, Tn);
  (void)drv; /* for PROF */
  (void)n;
  long reused0 = E->reused;
  (void)reused0;
  /* continuation in blocks on the generic path (docs/regions.md, "Continuation in blocks") */
  if (!status && E->contin_k)
    PROF(n, "project",
         status = sre_contin_project(E, &pa, Tp ? pouts : NULL, Tp, &R->evals, &R->endpoints,
                                     &R->unconfirmed));
  else if (!status)
    PROF(n, "project", status = sre_run_grid(E, &proj, &R->evals, &R->endpoints, &R->unconfirmed));
#ifdef SR_PROFILE_STAGES
  fprintf(stderr, "    reused   %8ld ends (reuse across steps)\n", E->reused - reused0);
#endif
  return status;
}

/* Join with the previous step: each state's projections united with its previous ones. */
static int step_join_prev(size_t N, point_out_t *outs, const point_out_t *pouts, const ivset *Tp,
                          const ivset *Tn) {
  for (size_t i = 0; i < N; ++i)
    if (sre_po_union_prev(&outs[i], &pouts[i], Tp, Tn))
      return sr_set_error(SR_ENOMEM, "out of memory");
  return SR_OK;
}

/* This step's results become the previous ones of the next step. */
static int step_keep(size_t N, const point_out_t *outs, point_out_t *pouts) {
  for (size_t i = 0; i < N; ++i)
    if (sre_po_copy(&outs[i], &pouts[i])) return sr_set_error(SR_ENOMEM, "out of memory");
  return SR_OK;
}

/* One extended set: projection c of o, pieces within tol joined into one (sr_ivs_join_close_src),
 * into X, and the controls confirmed at its intervals' ends into *uw (4 per interval: at the
 * lower end, then at the upper one). */
static int store_ext_set(const point_out_t *o, int c, double tol, ivset *X, double **uw) {
  const ivset *P = &o->X[c];
  free(*uw);
  *uw = NULL;
  if (sr_ivs_copy(P, X)) return -1; /* as they are: the join below gives P's indices */
  if (!P->n) return 0;
  int *src = malloc(sizeof(int) * 2 * (size_t)P->n);
  *uw = malloc(sizeof(double) * 4 * (size_t)P->n);
  if (!src || !*uw) {
    free(src);
    return -1;
  }
  sr_ivs_join_close_src(X, tol, src, src + P->n);
  const double none[4] = {NAN, NAN, NAN, NAN}; /* a line solve's pieces (no witnesses) */
  const int have = o->eu[c] && o->ecap[c] >= P->n;
  for (int k = 0; k < X->n; ++k) {
    const double *lo = have ? &o->eu[c][4 * src[k]] : none;
    const double *hi = have ? &o->eu[c][4 * src[P->n + k]] : none;
    memcpy(&(*uw)[4 * k], lo, sizeof(double) * 2);
    memcpy(&(*uw)[4 * k + 2], hi + 2, sizeof(double) * 2);
  }
  free(src);
  return 0;
}

/* The extended regions of step n (and their ends' controls): the projections, pieces within
 * tol joined into one. */
static int step_store_ext(size_t N, const point_out_t *outs, ivset *ext, double **ext_u,
                          double tol) {
  for (size_t i = 0; i < N; ++i)
    for (int c = 0; c < 2; ++c)
      if (store_ext_set(&outs[i], c, tol, &ext[c * N + i], &ext_u[c * N + i]))
        return sr_set_error(SR_ENOMEM, "out of memory");
  return SR_OK;
}

/* ---- the ends of C_n and of the kernel, with their witnesses (sr_regions_C_ends) ---- */
#define SRE_END_EARLIER (-1) /* a kernel end's witness landing in an earlier iterate only */

/* The ends of set S into *w (6 per interval: state, u0, u1 at the lower end, then the upper
 * one) and *kind (2 per interval, SR_END_*). Each end by its value: the state interval's own
 * bound [lo, hi]; else an end of pre(T) noted with that value and a witness (pre, or NULL);
 * else the end of the previous set P (Pw, Pk; or NULL) with that value, whose record it keeps
 * (kernel: a witness of P's lands in an earlier iterate: SRE_END_EARLIER); else none.
 * target: S is the target C_0, whose ends are given. */
static int set_ends_build(const ivset *S, const sre_ends_t *pre, const ivset *P, const double *Pw,
                          const int32_t *Pk, int kernel, int target, double lo, double hi,
                          double **w, int32_t **kind) {
  free(*w);
  free(*kind);
  *w = S->n ? malloc(sizeof(double) * 6 * (size_t)S->n) : NULL;
  *kind = S->n ? malloc(sizeof(int32_t) * 2 * (size_t)S->n) : NULL;
  if (S->n && (!*w || !*kind)) return sr_set_error(SR_ENOMEM, "out of memory");
  for (int k = 0; k < S->n; ++k)
    for (int sd = 0; sd < 2; ++sd) {
      double e = sd ? S->v[k].hi : S->v[k].lo, *d = &(*w)[6 * k + 3 * sd];
      int32_t *kd = &(*kind)[2 * k + sd];
      d[0] = d[1] = d[2] = NAN;
      *kd = SR_END_NONE;
      if (target) {
        *kd = SR_END_TARGET;
        continue;
      }
      if (e == (sd ? hi : lo)) {
        *kd = SR_END_BOUND;
        continue;
      }
      int found = 0; /* an end of pre(T) noted without a witness leaves it SR_END_NONE */
      for (int q = 0; pre && q < pre->n && !found; ++q) {
        const sre_end_t *x = &pre->v[q];
        if (x->side != sd || x->e != e || !x->ok) continue;
        found = 1;
        d[0] = x->s;
        d[1] = x->u[0];
        d[2] = x->u[1];
        *kd = SR_END_WITNESS;
      }
      for (int q = 0; P && q < P->n && !found; ++q) {
        if ((sd ? P->v[q].hi : P->v[q].lo) != e) continue;
        found = 1;
        memcpy(d, &Pw[6 * q + 3 * sd], sizeof(double) * 3);
        *kd = Pk[2 * q + sd];
        if (kernel && *kd == SR_END_WITNESS) *kd = SRE_END_EARLIER;
      }
    }
  return SR_OK;
}

/* C_n = C_{n-1} u pre(C_{n-1}), pieces within tol joined (pre: scratch). */
static int step_grow(engine_t *E, sr_regions *R, worker_t *drv, int n, point_out_t *outs,
                     ivset *pre) {
  const ivset *Tn = &R->C[n - 1];
  int status;
  sre_ends_t ends = {0}; /* pre(T)'s ends with their witnesses: C_n's ends get theirs */
  E->ends = &ends;
  PROF(n, "pre", status = sre_pre_intervals(E, drv, Tn, outs, 1, NULL, pre));
  E->ends = NULL;
  if (status) status = sr_set_error(status, "%s", drv->msg);
  if (!status && sr_ivs_union(Tn, pre, &R->C[n])) status = sr_set_error(SR_ENOMEM, "out of memory");
  if (!status) {
    sr_ivs_join_close(&R->C[n], E->o->tol);
    status = set_ends_build(&R->C[n], &ends, Tn, R->C_w[n - 1], R->C_kind[n - 1], 0, 0,
                            E->o->state_lo, E->o->state_hi, &R->C_w[n], &R->C_kind[n]);
  }
  free(ends.v);
  return status;
}

/* Whether C_n = C_{n-1} (to tol): C converged at n - 1, and the extended regions at n + 1
 * equal those at n; R->conv says where each converged. */
static int step_converged(sr_regions *R, int n, const ivset *ext, const ivset *pext, double tol) {
  size_t N = R->N;
  if (!sr_ivs_close(&R->C[n], &R->C[n - 1], tol)) return 0;
  R->conv[0] = n - 1;
  for (int c = 0; c < R->nu; ++c) { /* a one-control model's conv[2] stays -1 */
    int same = n >= 2;
    for (size_t i = 0; i < N && same; ++i)
      same = sr_ivs_close(&ext[c * N + i], &pext[c * N + i], tol);
    R->conv[1 + c] = same ? n - 1 : n;
  }
  return 1;
}

/* The C_n and extended regions, n = 1 .. max_steps until C_n = C_{n-1} (to tol), into R;
 * outs and pouts: per-state scratch (this step's and the previous step's results). */
static int compute_steps(engine_t *E, sr_regions *R, worker_t *drv, point_out_t *outs,
                         point_out_t *pouts) {
  const sr_region_opts *o = E->o;
  size_t N = E->N;
  ivset pre = {0}, D = {0};
  int status = SR_OK;
  R->nsteps = 0;
  /* reuse across steps on the generic path, where every search integrates its steps
   * (docs/regions.md, "Reuse across steps") */
  sre_reuse_t reuse = {0};
  if (!E->se_on && N >= 2) {
    if (sre_reuse_alloc(&reuse, N)) return sr_set_error(SR_ENOMEM, "out of memory");
    E->reuse = &reuse;
  }
  for (int n = 1; n <= o->max_steps; ++n) {
    if (E->prog) {
      E->prog->stage = 1;
      E->prog->step = n;
    }
    const ivset *Tn = &R->C[n - 1], *Tp = n >= 2 ? &R->C[n - 2] : NULL;
    ivset *ext = &R->ext[(size_t)(n - 1) * 2 * N], *pext = n >= 2 ? ext - 2 * N : NULL;
    if (Tp && sr_ivs_new_part(Tn, Tp, &D)) {
      status = sr_set_error(SR_ENOMEM, "out of memory");
      break;
    }
    status = step_project(E, R, drv, n, Tn, Tp, Tp ? &D : NULL, pext, outs, pouts);
    if (!status && Tp) status = step_join_prev(N, outs, pouts, Tp, Tn);
    if (!status)
      PROF(n, "repair",
           status = sre_repair_grid(E, Tn, outs, E->nu == 2, pext, n >= 2 ? pouts : NULL, &R->evals,
                                    &R->endpoints, &R->unconfirmed));
    if (!status) status = step_keep(N, outs, pouts);
    if (status) break;
    R->nsteps = n;
    if ((status = step_store_ext(N, outs, ext, &R->ext_u[(size_t)(n - 1) * 2 * N], o->tol))) break;
    if ((status = step_grow(E, R, drv, n, outs, &pre))) break;
    if (step_converged(R, n, ext, pext, o->tol)) break;
  }
  sr_ivs_free(&pre);
  sr_ivs_free(&D);
  sre_reuse_free(&reuse);
  E->reuse = NULL;
  return status;
}

/* The viability kernel: K_0 = the state interval, K_n = K_{n-1} n pre(K_{n-1}) until it stops
 * changing (to tol) or kernel_max_steps, into R. */
static int compute_kernel(engine_t *E, sr_regions *R, worker_t *drv, point_out_t *outs) {
  const sr_region_opts *o = E->o;
  ivset K = {0}, pre = {0}, next = {0}, prev = {0};
  sre_ends_t ends = {0}; /* pre(K)'s ends with their witnesses: the kernel's ends get theirs */
  double *nw = NULL;
  int32_t *nk = NULL;
  int status = SR_OK;
  if (sr_ivs_push(&K, o->state_lo, o->state_hi)) status = sr_set_error(SR_ENOMEM, "out of memory");
  if (!status)
    status = set_ends_build(&K, NULL, NULL, NULL, NULL, 1, 0, o->state_lo, o->state_hi, &R->K_w,
                            &R->K_kind);
  for (int n = 1; n <= o->kernel_max_steps && !status; ++n) {
    if (E->prog) {
      E->prog->stage = 2;
      E->prog->step = n;
    }
    status = sre_se_target(E, &K);
    sre_kernel_args ka = {.K = &K, .outs = outs};
    sre_pass_t mem = {.state = sre_kernel_state, .arg = &ka};
    if (!status)
      PROF(n, "K member",
           status = sre_run_grid(E, &mem, &R->evals, &R->endpoints, &R->unconfirmed));
    if (status) break;
    drv->evals = drv->endpoints = drv->unconfirmed = 0;
    ends.n = 0;
    E->ends = &ends;
    PROF(n, "K pre", status = sre_pre_intervals(E, drv, &K, outs, 0, &R->C[R->nsteps], &pre));
    E->ends = NULL;
    if (status) {
      status = sr_set_error(status, "%s", drv->msg);
      break;
    }
    R->evals += drv->evals;
    R->endpoints += drv->endpoints;
    R->unconfirmed += drv->unconfirmed;
    if (sr_ivs_intersect(&K, &pre, &next)) {
      status = sr_set_error(SR_ENOMEM, "out of memory");
      break;
    }
    sr_ivs_join_close(&next, o->tol);
    if ((status = set_ends_build(&next, &ends, &K, R->K_w, R->K_kind, 1, 0, o->state_lo,
                                 o->state_hi, &nw, &nk)))
      break;
    int same = sr_ivs_close(&K, &next, o->tol);
    if (sr_ivs_copy(&K, &prev) || sr_ivs_copy(&next, &K)) {
      status = sr_set_error(SR_ENOMEM, "out of memory");
      break;
    }
    double *tw = R->K_w;
    int32_t *tk = R->K_kind;
    R->K_w = nw, R->K_kind = nk, nw = tw, nk = tk;
    if (same) {
      R->kernel_iters = n;
      break;
    }
  }
  /* an end the last iterate kept from an earlier one has a witness into that earlier, larger
   * iterate: kept where its step lands in the previous iterate too, else a probe at the end
   * gives one (the previous iterate is the target of the last pre-image, whose curves are
   * still set) */
  drv->evals = drv->endpoints = drv->unconfirmed = 0;
  for (int q = 0; !status && R->K_kind && q < 2 * K.n; ++q) {
    if (R->K_kind[q] != SRE_END_EARLIER) continue;
    double e = q % 2 ? K.v[q / 2].hi : K.v[q / 2].lo, *d = &R->K_w[3 * q];
    int got = d[0] == e ? sre_witness_holds(drv, d, &prev) : 0;
    if (got == 0) got = sre_probe_witness(drv, e, &prev, d);
    if (got < 0) status = sr_set_error(drv->status, "%s", drv->msg);
    R->K_kind[q] = got == 1 ? SR_END_WITNESS : SR_END_NONE;
    if (got != 1) d[0] = d[1] = d[2] = NAN;
  }
  R->evals += drv->evals;
  sr_ivs_free(&pre);
  sr_ivs_free(&next);
  free(ends.v);
  free(nw);
  free(nk);
  R->kernel = K;
  R->kernel_prev = prev;
  return status;
}

/* The minimum steps of each grid state: the least n with the state in C_n, or -1. */
static void min_steps_pass(sr_regions *R) {
  for (size_t i = 0; i < R->N; ++i) {
    R->min_steps[i] = -1;
    for (int n = 0; n <= R->nsteps; ++n)
      if (sr_ivs_contains(&R->C[n], R->s[i])) {
        R->min_steps[i] = n;
        break;
      }
  }
}

/* The engine's per-state arrays and the kept step maps, for grid states s (owned by the
 * caller). */
static int engine_alloc(engine_t *E, size_t N) {
  size_t cells = N * (size_t)E->M0 * E->M1;
  E->box = malloc(sizeof(double) * 4 * N);
  E->viable = malloc(cells);
  E->q1 = malloc(sizeof(double) * cells);
  E->maps = calloc(N, sizeof *E->maps);
  E->maps_keep = N > SRE_KEEP_ALL / SRE_KEEP ? (int)(SRE_KEEP_ALL / N) : SRE_KEEP;
  if (E->maps_keep < 16) E->maps_keep = 16;
  return E->box && E->viable && E->q1 && E->maps ? SR_OK : SR_ENOMEM;
}

static void engine_free(engine_t *E) {
  if (E->probe_scans) sre_scans_free(E->probe_scans);
  free(E->scanned);
  free(E->box);
  free(E->viable);
  free(E->q1);
  sre_se_free(E);
  sre_maps_free(E);
}

/* The result for grid states s (taken over) and C_0 = the target: its C_n, extended regions
 * and minimum steps allocated, nothing computed (conv and kernel_iters -1). */
static int result_alloc(sr_regions *R, const sr_region_opts *o, size_t N, int M0, int M1, double *s,
                        const double *target, size_t ntarget) {
  R->N = N;
  R->M[0] = M0;
  R->M[1] = M1;
  R->s = s;
  for (size_t i = 0; i < N; ++i)
    s[i] = i + 1 == N ? o->state_hi
                      : o->state_lo + (o->state_hi - o->state_lo) * (double)i / (double)(N - 1);
  R->conv[0] = R->conv[1] = R->conv[2] = -1;
  R->kernel_iters = -1;
  R->C = calloc((size_t)o->max_steps + 1, sizeof(ivset));
  R->ext = calloc((size_t)o->max_steps * 2 * N, sizeof(ivset));
  R->ext_u = calloc((size_t)o->max_steps * 2 * N, sizeof(double *));
  R->C_w = calloc((size_t)o->max_steps + 1, sizeof(double *));
  R->C_kind = calloc((size_t)o->max_steps + 1, sizeof(int32_t *));
  R->min_steps = malloc(sizeof(int32_t) * N);
  if (!R->C || !R->ext || !R->ext_u || !R->C_w || !R->C_kind || !R->min_steps ||
      sr_ivs_from_pairs(target, ntarget, &R->C[0]) ||
      set_ends_build(&R->C[0], NULL, NULL, NULL, NULL, 0, 1, o->state_lo, o->state_hi, &R->C_w[0],
                     &R->C_kind[0]))
    return sr_set_error(SR_ENOMEM,
                        "out of memory for the extended regions of %zu states and "
                        "%d steps (%.3g GB; a smaller grid or max_steps needs less)",
                        N, o->max_steps,
                        (double)o->max_steps * 2.0 * (double)N * sizeof(ivset) / 1e9);
  return SR_OK;
}

/* The driver's own worker (pre-images, probes) on the model. */
static int driver_worker(engine_t *E, worker_t *wk) {
  int status = sr_work_create(E->m, &wk->w);
  if (status) return status;
  if (!(wk->cache = malloc(sizeof(double) * (size_t)(E->cg.n + 1))))
    return sr_set_error(SR_ENOMEM, "out of memory");
  wk->cache[0] = NAN;
  return SR_OK;
}

/* The scan pass: every grid state's control box and scan, on the scan model. */
static int scan_pass(engine_t *E, sr_regions *R) {
  worker_t *drv = NULL; /* for PROF */
  sre_pass_t scan = {.state = sre_scan_state, .scan_model = 1};
  int status;
  PROF(0, "scan", status = sre_run_grid(E, &scan, &R->evals, &R->endpoints, &R->unconfirmed));
  (void)drv;
  return status;
}

/* Continuation in blocks of k grid states where it applies (sre_contin_applies): the
 * anchors marked for the scan pass, the other states scanned when needed. */
static int contin_init(engine_t *E, int k) {
  if (k < 0) k = sre_contin_block(E->N);
  if (!sre_contin_applies(E, k)) return SR_OK;
  E->contin_k = k;
  if (!(E->scanned = malloc(E->N))) return sr_set_error(SR_ENOMEM, "out of memory");
  for (size_t i = 0; i < E->N; ++i) E->scanned[i] = (unsigned char)sre_contin_anchor(E, i);
  return SR_OK;
}

int sr_regions_compute(const sr_model *m, const double *target, size_t ntarget,
                       const sr_region_opts *opts, sr_progress *prog, sr_regions **out) {
  return sre_regions_compute_k(m, target, ntarget, opts, prog, -1, out);
}

int sre_regions_compute_k(const sr_model *m, const double *target, size_t ntarget,
                          const sr_region_opts *opts, sr_progress *prog, int contin_k,
                          sr_regions **out) {
  char msg[SR_MSG];
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  sr_region_opts o;
  if (opts)
    o = *opts;
  else
    sr_region_opts_default(&o);
  if (check_opts(m, target, ntarget, &o, msg)) return sr_set_error(SR_EINVAL, "%s", msg);
  if (check_scale(m, &o)) return SR_EINVAL;

  engine_t Eng = {.m = m,
                  .o = &o,
                  .prog = prog,
                  .N = o.grid,
                  .nu = m->def->nu,
                  .M0 = o.scan[0],
                  .M1 = scan_m1(m, &o),
                  .tol = o.tol,
                  .ctol = sr_region_ctol(o.tol),
                  .fixed_c = -1};
  engine_t *E = &Eng;
  init_scan_model(E);
  size_t N = o.grid;
  sr_regions *R = calloc(1, sizeof *R);
  E->s = R ? malloc(sizeof(double) * N) : NULL;
  point_out_t *outs = calloc(N, sizeof *outs), *pouts = calloc(N, sizeof *pouts);
  int status = SR_OK;
  worker_t wk = {.E = E}; /* the driver's worker (pre-images, probes) */
  sre_scans_t probe_scans = {0};
  if (engine_alloc(E, N) || !R || !E->s || !outs || !pouts) {
    free(E->s);
    status = sr_set_error(SR_ENOMEM, "out of memory for a grid of %zu states", N);
    goto done;
  }
  /* the grid states, owned by the result from here */
  if ((status = result_alloc(R, &o, N, E->M0, E->M1, E->s, target, ntarget))) goto done;
  R->nu = E->nu;
  if (prog) {
    prog->stage = 0;
    prog->step = 0;
    prog->evals = 0;
  }
  if ((status = sre_se_init(E))) goto done;
  /* on the generic path a probe's scan is integrated: one of the same state again (the
   * coarse grids' probes fall on the same states at every step) takes the kept one */
  if (!E->se_on && !sre_scans_init(&probe_scans, (size_t)E->M0 * E->M1))
    E->probe_scans = &probe_scans;
  if ((status = contin_init(E, contin_k))) goto done;
  if ((status = scan_pass(E, R))) goto done;
  if ((status = driver_worker(E, &wk))) goto done;
  status = compute_steps(E, R, &wk, outs, pouts);
  R->evals += wk.evals;
  R->endpoints += wk.endpoints;
  R->unconfirmed += wk.unconfirmed;
  if (status) goto done;
  min_steps_pass(R);
  if (o.kernel) status = compute_kernel(E, R, &wk, outs);
  R->contin[0] = E->contin_blocks;
  R->contin[1] = E->contin_full;

done:
  sr_work_free(wk.w);
  sr_work_free(wk.ws);
  free(wk.cache);
  for (size_t i = 0; outs && i < N; ++i) sre_po_free(&outs[i]);
  for (size_t i = 0; pouts && i < N; ++i) sre_po_free(&pouts[i]);
  free(outs);
  free(pouts);
  engine_free(E);
  if (status) {
    sr_regions_free(R);
    return status;
  }
  *out = R;
  return SR_OK;
}

/* ---------------------------------------------------------------- queries */
int sr_regions_steps(const sr_regions *r, int *nsteps) {
  if (!r || !nsteps) return sr_set_error(SR_EINVAL, "regions and nsteps must not be NULL");
  *nsteps = r->nsteps;
  return SR_OK;
}

int sr_regions_grid(const sr_regions *r, const double **s, size_t *n) {
  if (!r || !s || !n) return sr_set_error(SR_EINVAL, "regions, s and n must not be NULL");
  *s = r->s;
  *n = r->N;
  return SR_OK;
}

int sr_regions_C(const sr_regions *r, int n, const double **iv, size_t *count) {
  if (!r || !iv || !count) return sr_set_error(SR_EINVAL, "regions, iv and count must not be NULL");
  if (n < 0 || n > r->nsteps)
    return sr_set_error(SR_EINVAL, "n must be in [0, %d], got %d", r->nsteps, n);
  *iv = (const double *)r->C[n].v;
  *count = (size_t)r->C[n].n;
  return SR_OK;
}

int sr_regions_extended(const sr_regions *r, int n, int c, size_t i, const double **iv,
                        size_t *count) {
  if (!r || !iv || !count) return sr_set_error(SR_EINVAL, "regions, iv and count must not be NULL");
  if (n < 1 || n > r->nsteps)
    return sr_set_error(SR_EINVAL, "n must be in [1, %d], got %d", r->nsteps, n);
  if (c < 0 || c >= r->nu)
    return sr_set_error(SR_EINVAL, "control must be in [0, %d] (the model's controls), got %d",
                        r->nu - 1, c);
  if (i >= r->N) return sr_set_error(SR_EINVAL, "grid index must be < %zu, got %zu", r->N, i);
  const ivset *s = &r->ext[(size_t)(n - 1) * 2 * r->N + (size_t)c * r->N + i];
  *iv = (const double *)s->v;
  *count = (size_t)s->n;
  return SR_OK;
}

int sr_regions_extended_ends(const sr_regions *r, int n, int c, size_t i, const double **u,
                             size_t *count) {
  const double *iv;
  int st = sr_regions_extended(r, n, c, i, &iv, count);
  if (st) return st;
  if (!u) return sr_set_error(SR_EINVAL, "u must not be NULL");
  *u = r->ext_u[(size_t)(n - 1) * 2 * r->N + (size_t)c * r->N + i];
  return SR_OK;
}

int sr_regions_C_ends(const sr_regions *r, int n, const double **w, const int32_t **kind,
                      size_t *count) {
  const double *iv;
  int st = sr_regions_C(r, n, &iv, count);
  if (st) return st;
  if (!w || !kind) return sr_set_error(SR_EINVAL, "w and kind must not be NULL");
  *w = r->C_w ? r->C_w[n] : NULL;
  *kind = r->C_kind ? r->C_kind[n] : NULL;
  return SR_OK;
}

int sr_regions_kernel_ends(const sr_regions *r, const double **w, const int32_t **kind,
                           size_t *count) {
  if (!r || !w || !kind || !count)
    return sr_set_error(SR_EINVAL, "regions, w, kind and count must not be NULL");
  *count = (size_t)r->kernel.n;
  *w = r->kernel.n ? r->K_w : NULL;
  *kind = r->kernel.n ? r->K_kind : NULL;
  return SR_OK;
}

int sr_regions_kernel_previous(const sr_regions *r, const double **iv, size_t *count) {
  if (!r || !iv || !count) return sr_set_error(SR_EINVAL, "regions, iv and count must not be NULL");
  *iv = (const double *)r->kernel_prev.v;
  *count = (size_t)r->kernel_prev.n;
  return SR_OK;
}

int sr_region_step_confirms(const sr_model *m, double s, const double *u, double q1,
                            const double *margins, double a, double b, double ctol, int *ok) {
  if (!m || !u || !margins || !ok)
    return sr_set_error(SR_EINVAL, "m, u, margins and ok must not be NULL");
  if (!(ctol >= 0.0) || !(a <= b)) /* NaN fails too */
    return sr_set_error(SR_EINVAL, "ctol must be >= 0 and a <= b, got %.17g, [%.17g, %.17g]", ctol,
                        a, b);
  double c[SR_MAX_CON + 2];
  sre_step_values(m, fmax(ctol, 1e-300), s, u[0], q1, margins, a, b, c);
  *ok = isfinite(q1);
  for (int k = 0; k < m->def->ncon + 2; ++k)
    if (!(c[k] <= ctol)) *ok = 0;
  return SR_OK;
}

int sr_regions_converged(const sr_regions *r, int converged[3]) {
  if (!r || !converged) return sr_set_error(SR_EINVAL, "regions and converged must not be NULL");
  memcpy(converged, r->conv, sizeof r->conv);
  return SR_OK;
}

int sr_regions_min_steps(const sr_regions *r, const int32_t **ms) {
  if (!r || !ms) return sr_set_error(SR_EINVAL, "regions and ms must not be NULL");
  *ms = r->min_steps;
  return SR_OK;
}

int sr_regions_kernel(const sr_regions *r, const double **iv, size_t *count, int *iterations) {
  if (!r || !iv || !count || !iterations)
    return sr_set_error(SR_EINVAL, "regions, iv, count and iterations must not be NULL");
  *iv = (const double *)r->kernel.v;
  *count = (size_t)r->kernel.n;
  *iterations = r->kernel_iters;
  return SR_OK;
}

int sr_regions_stats(const sr_regions *r, long *evals, long *endpoints, long *unconfirmed) {
  if (!r || !evals || !endpoints || !unconfirmed)
    return sr_set_error(SR_EINVAL, "regions, evals, endpoints and unconfirmed must not be NULL");
  *evals = r->evals;
  *endpoints = r->endpoints;
  *unconfirmed = r->unconfirmed;
  return SR_OK;
}

/* ---------------------------------------------------------------- controls at given states */
int sr_controls_compute(const sr_model *m, size_t n, const double *states, int fixed_control,
                        const double *fixed, const double *target, size_t ntarget,
                        const sr_region_opts *opts, sr_regions **out) {
  char msg[SR_MSG];
  if (!out) return sr_set_error(SR_EINVAL, "out must not be NULL");
  *out = NULL;
  if (!m) return sr_set_error(SR_EINVAL, "model must not be NULL");
  if (!states) return sr_set_error(SR_EINVAL, "states must not be NULL");
  if (n < 1 || n > SR_MAX_CONTROL_STATES)
    return sr_set_error(SR_EINVAL, "n (the number of states) must be in [1, %d], got %zu",
                        SR_MAX_CONTROL_STATES, n);
  if (fixed_control < -1 || fixed_control > 1 || (fixed_control >= 0 && !fixed))
    return sr_set_error(SR_EINVAL, "fixed_control must be -1 (none), 0 or 1 with values, got %d",
                        fixed_control);
  if (m->def->nu == 1 && fixed_control != -1)
    return sr_set_error(SR_EINVAL,
                        "fixed_control must be -1 (none) for model '%s', which has one control, "
                        "got %d",
                        m->def->name, fixed_control);
  sr_region_opts o;
  if (opts)
    o = *opts;
  else
    sr_region_opts_default(&o);
  /* grid, max_steps and kernel are not used here: not checked either (n and the scan's
   * memory are checked below) */
  o.grid = 2;
  o.max_steps = 1;
  o.kernel = 0;
  if (check_opts(m, target, ntarget, &o, msg)) return sr_set_error(SR_EINVAL, "%s", msg);
  if (check_scale(m, &o)) return SR_EINVAL;
  double per =
      (double)(fixed_control == 0 ? 1 : o.scan[0]) * (fixed_control == 1 ? 1 : scan_m1(m, &o));
  if ((double)n * per > SR_MAX_SCAN_CELLS)
    return sr_set_error(SR_EINVAL,
                        "n * the scan samples per state (%.0f) must be <= %d "
                        "(memory), got %.0f",
                        per, SR_MAX_SCAN_CELLS, (double)n * per);
  for (size_t i = 0; i < n; ++i) {
    if (!isfinite(states[i]))
      return sr_set_error(SR_EINVAL, "states[%zu] must be finite, got %.17g", i, states[i]);
    if (fixed_control >= 0 && !isfinite(fixed[i]))
      return sr_set_error(SR_EINVAL, "fixed[%zu] must be finite, got %.17g", i, fixed[i]);
  }
  engine_t E = {.m = m,
                .o = &o,
                .N = n,
                .nu = m->def->nu,
                .M0 = o.scan[0],
                .M1 = scan_m1(m, &o),
                .tol = o.tol,
                .ctol = sr_region_ctol(o.tol),
                .fixed_c = fixed_control,
                .fixed = fixed};
  init_scan_model(&E);
  if (fixed_control == 0) E.M0 = 1;
  if (fixed_control == 1) E.M1 = 1;
  size_t cells = n * (size_t)E.M0 * E.M1;
  sr_regions *R = calloc(1, sizeof *R);
  double *s = malloc(sizeof(double) * n);
  E.box = malloc(sizeof(double) * 4 * n);
  E.viable = malloc(cells);
  E.q1 = malloc(sizeof(double) * cells);
  point_out_t *outs = calloc(n, sizeof *outs);
  int status = SR_OK;
  if (R) {
    R->N = n;
    R->nu = m->def->nu;
    R->s = s;
    R->nsteps = 1;
    R->conv[0] = R->conv[1] = R->conv[2] = -1;
    R->kernel_iters = -1;
    R->C = calloc(2, sizeof(ivset));
    R->ext = calloc(2 * n, sizeof(ivset));
    R->ext_u = calloc(2 * n, sizeof(double *));
    R->C_w = calloc(2, sizeof(double *));
    R->C_kind = calloc(2, sizeof(int32_t *));
    R->min_steps = malloc(sizeof(int32_t) * n);
    for (size_t i = 0; R->min_steps && i < n; ++i) R->min_steps[i] = -1; /* not computed */
  }
  if (!R || !s || !E.box || !E.viable || !E.q1 || !outs || !R->C || !R->ext || !R->ext_u ||
      !R->C_w || !R->C_kind || !R->min_steps || sr_ivs_from_pairs(target, ntarget, &R->C[0]) ||
      set_ends_build(&R->C[0], NULL, NULL, NULL, NULL, 0, 1, o.state_lo, o.state_hi, &R->C_w[0],
                     &R->C_kind[0])) {
    status = sr_set_error(SR_ENOMEM, "out of memory for %zu states", n);
    goto done;
  }
  memcpy(s, states, sizeof(double) * n);
  E.s = s;
  status = sre_se_init(&E);
  sre_project_args pa = {.T = &R->C[0], .outs = outs, .need_p = E.nu == 2};
  sre_pass_t scan = {.state = sre_scan_state, .scan_model = 1},
             proj = {.state = sre_project_state, .arg = &pa};
  if (!status) status = sre_run_grid(&E, &scan, &R->evals, &R->endpoints, &R->unconfirmed);
  if (!status) status = sre_se_target(&E, &R->C[0]);
  if (!status) status = sre_run_grid(&E, &proj, &R->evals, &R->endpoints, &R->unconfirmed);
  if (!status) status = step_store_ext(n, outs, R->ext, R->ext_u, o.tol);
done:
  for (size_t i = 0; outs && i < n; ++i) sre_po_free(&outs[i]);
  free(outs);
  sre_se_free(&E);
  free(E.box);
  free(E.viable);
  free(E.q1);
  if (status) {
    if (R)
      sr_regions_free(R);
    else
      free(s);
    return status;
  }
  *out = R;
  return SR_OK;
}
