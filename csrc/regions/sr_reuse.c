/* Reuse across steps: the refined ends of each grid state's last projection, with the
 * brackets and starts of their searches, and the test of whether one still stands for a grown
 * target (sr_reuse.h; docs/regions.md, "Reuse across steps"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_reuse.h"

int sre_reuse_alloc(sre_reuse_t *R, size_t N) {
  R->N = N;
  R->prev = calloc(N ? N : 1, sizeof *R->prev);
  R->cur = calloc(N ? N : 1, sizeof *R->cur);
  if (R->prev && R->cur) return 0;
  sre_reuse_free(R);
  return -1;
}

void sre_reuse_free(sre_reuse_t *R) {
  for (size_t i = 0; i < R->N; ++i) {
    if (R->prev) free(R->prev[i].v);
    if (R->cur) free(R->cur[i].v);
  }
  free(R->prev);
  free(R->cur);
  R->prev = R->cur = NULL;
  R->N = 0;
}

void sre_reuse_begin(sre_reuse_t *R, size_t i) {
  if (i >= R->N) return;
  sre_endrecs_t t = R->prev[i];
  R->prev[i] = R->cur[i];
  R->cur[i] = t;
  R->cur[i].n = 0;
}

static double sq(double q) {
  return q * fabs(q);
}

int sre_reuse_valid(const ivset *T, double q1, double a, double b, double margin) {
  int j = sr_ivs_meets(T, q1, q1);
  if (j < 0) return -1;
  double A = T->v[j].lo, B = T->v[j].hi;
  if (!(sq(q1) - sq(a) > margin) && A != a) return -1; /* active at an end that moved */
  if (!(sq(b) - sq(q1) > margin) && B != b) return -1;
  return j;
}

const sre_endrec_t *sre_reuse_get(const sre_reuse_t *R, size_t i, int c, int side, int te,
                                  const ivset *T, double margin, int *j) {
  if (i >= R->N) return NULL;
  const sre_endrecs_t *L = &R->prev[i];
  for (int k = 0; k < L->n; ++k) {
    const sre_endrec_t *r = &L->v[k];
    if (r->c != c || r->side != side || r->te != te) continue;
    *j = margin < 0.0 ? sr_ivs_meets(T, r->q1, r->q1)
                      : sre_reuse_valid(T, r->q1, r->a, r->b, margin);
    return *j >= 0 ? r : NULL;
  }
  return NULL;
}

int sre_reuse_had_start(const sre_endrec_t *r, const double *u) {
  for (int k = 0; k < r->nst; ++k)
    if (!memcmp(&r->st[2 * k], u, sizeof(double) * 2)) return 1;
  return 0;
}

int sre_reuse_note(sre_reuse_t *R, size_t i, int c, int side, int te, int nst, const double *st,
                   const double *u, double q1, double a, double b) {
  if (i >= R->N || nst > SRE_REUSE_STARTS) return 0;
  sre_endrecs_t *L = &R->cur[i];
  for (int k = 0; k < L->n; ++k)
    if (L->v[k].c == c && L->v[k].side == side && L->v[k].te == te) return 0;
  if (L->n == L->cap) {
    int cap = L->cap ? 2 * L->cap : 4;
    sre_endrec_t *v = realloc(L->v, sizeof *v * (size_t)cap);
    if (!v) return -1;
    L->v = v;
    L->cap = cap;
  }
  sre_endrec_t *r = &L->v[L->n++];
  memset(r, 0, sizeof *r);
  r->c = c;
  r->side = side;
  r->te = te;
  r->nst = nst;
  memcpy(r->st, st, sizeof(double) * 2 * (size_t)nst);
  memcpy(r->u, u, sizeof r->u);
  r->q1 = q1;
  r->a = a;
  r->b = b;
  return 0;
}
