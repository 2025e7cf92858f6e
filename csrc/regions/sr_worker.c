/* A worker: one thread's step evaluations, its counters and its first error. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_engine.h"
#include "sr_structpath.h"

int sre_fail(worker_t *wk, int st) {
  if (!wk->status) {
    wk->status = st;
    snprintf(wk->msg, sizeof wk->msg, "%s", sr_errmsg());
  }
  return st;
}

void sre_decided(worker_t *wk, int confirmed) {
  wk->endpoints++;
  if (!confirmed) wk->unconfirmed++;
}

void sre_prof_add(sre_prof_t *to, const sre_prof_t *from) {
  for (int k = 0; k < SRE_PK_N; ++k) {
    to->maps[k] += from->maps[k];
    to->secs[k] += from->secs[k];
  }
  for (int a = 0; a < 2; ++a) {
    to->runs[a] += from->runs[a];
    to->run_maps[a] += from->run_maps[a];
  }
  for (int k = 0; k < SRE_CP_N; ++k) {
    to->cp_maps[k] += from->cp_maps[k];
    to->cp_n[k] += from->cp_n[k];
  }
}

#ifdef SR_PROFILE_STAGES
#include <time.h>
double sre_prof_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}
#endif

void sre_maps_attach(worker_t *wk, size_t i) {
  engine_t *E = wk->E;
  wk->maps = E->maps && i < E->N ? &E->maps[i] : NULL;
  wk->maps_s = wk->maps ? E->s[i] : NAN;
}

void sre_maps_free(engine_t *E) {
  for (size_t i = 0; E->maps && i < E->N; ++i) free(E->maps[i].v);
  free(E->maps);
  E->maps = NULL;
}

const double *sre_maps_find(const worker_t *wk, double x, double p) {
  const maps_t *K = wk->maps;
  if (!K) return NULL;
  int w = sre_map_stride(wk->E);
  double u[2] = {x, p};
  for (int k = 0; k < K->n; ++k)
    if (!memcmp(&K->v[(size_t)k * w], u, sizeof u)) return &K->v[(size_t)k * w];
  return NULL;
}

/* Keeps a map in the ring (the oldest makes room once E->maps_keep are kept); 0, or -1 out
 * of memory. */
static int maps_add(worker_t *wk, double x, double p, double q1, int32_t fail, const double *mg) {
  maps_t *K = wk->maps;
  int w = sre_map_stride(wk->E), keep = wk->E->maps_keep > 0 ? wk->E->maps_keep : SRE_KEEP;
  if (K->n == K->cap && K->cap < keep) {
    int cap = K->cap ? 2 * K->cap : 16;
    if (cap > keep) cap = keep;
    double *v = realloc(K->v, sizeof(double) * (size_t)cap * w);
    if (!v) return -1;
    K->v = v;
    K->cap = cap;
  }
  int k = K->n < K->cap ? K->n++ : K->next;
  K->next = (k + 1) % keep;
  double *e = &K->v[(size_t)k * w];
  e[0] = x;
  e[1] = p;
  e[2] = q1;
  e[3] = (double)fail;
  memcpy(e + 4, mg, sizeof(double) * (size_t)(w - 4));
  return 0;
}

int sre_eval_full(worker_t *wk, int pk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail) {
  double u[2] = {x, p};
  wk->full_calls++;
  int keep = !wk->scan && wk->maps && wk->E->m->def->nq == 1 && !memcmp(&s, &wk->maps_s, sizeof s);
  if (keep) {
    const double *e = sre_maps_find(wk, x, p);
    if (e) {
      *q1 = e[2];
      *fail = (int32_t)e[3];
      memcpy(mg, e + 4, sizeof(double) * (size_t)(sre_map_stride(wk->E) - 4));
      return 0;
    }
  }
  wk->evals++;
#ifdef SR_PROFILE_STAGES
  double t0 = sre_prof_now();
#endif
  int st = !wk->scan && wk->cur
               ? sr_se_full(wk->E->m, wk->w, wk->cur, s, u, &wk->memo, q1, mg, fail)
               : sr_step(wk->scan ? &wk->E->scan_m : wk->E->m, wk->w, &s, u, q1, NULL, mg, fail);
#ifdef SR_PROFILE_STAGES
  if (wk->scan) pk = SRE_PK_SCAN;
  wk->prof.maps[pk]++;
  wk->prof.secs[pk] += sre_prof_now() - t0;
#else
  (void)pk;
#endif
  if (st) return sre_fail(wk, st);
  if (keep && maps_add(wk, x, p, *q1, *fail, mg))
    return sre_fail(wk, sr_set_error(SR_ENOMEM, "out of memory keeping step maps"));
  return 0;
}

/* A step for the scan and the searches: structured when it can be, else integrated. */
int sre_eval_step(worker_t *wk, int pk, double s, double x, double p, double *q1, double *mg,
                  int32_t *fail) {
  sr_se_out o;
  int st = sre_eval_se(wk, s, x, p, 1, &o);
  if (st < 0) return st;
  if (st == 1) return sre_eval_full(wk, pk, s, x, p, q1, mg, fail);
  *q1 = o.q1;
  memcpy(mg, o.mg, sizeof(double) * wk->E->m->def->ncon);
  *fail = o.failure;
  return 0;
}
