/* Interval sets: sorted unions of closed intervals, the engine's representation of every set
 * of states and controls. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sr_grow.h"
#include "sr_ivset.h"

void sr_ivs_free(ivset *s) {
  free(s->v);
  s->v = NULL;
  s->n = s->cap = 0;
}

/* Append [lo, hi], kept sorted by the caller; merges with the last interval if they meet. */
int sr_ivs_push(ivset *s, double lo, double hi) {
  if (s->n > 0 && lo <= s->v[s->n - 1].hi) {
    if (hi > s->v[s->n - 1].hi) s->v[s->n - 1].hi = hi;
    if (lo < s->v[s->n - 1].lo) s->v[s->n - 1].lo = lo;
    return 0;
  }
  iv_t *v = sr_grow(s->v, &s->cap, s->n, sizeof *v, 4);
  if (!v) return -1;
  s->v = v;
  s->v[s->n].lo = lo;
  s->v[s->n].hi = hi;
  s->n++;
  return 0;
}

/* Joins neighbouring intervals that lie within gap of each other, in place (s sorted); the
 * sources of each kept end into lo_src / hi_src when given. */
void sr_ivs_join_close_src(ivset *s, double gap, int *lo_src, int *hi_src) {
  if (s->n <= 0) return;
  int k = 0;
  if (lo_src) lo_src[0] = 0;
  if (hi_src) hi_src[0] = 0;
  for (int i = 1; i < s->n; ++i) {
    if (s->v[i].lo - s->v[k].hi <= gap) {
      if (s->v[i].hi > s->v[k].hi) {
        s->v[k].hi = s->v[i].hi;
        if (hi_src) hi_src[k] = i;
      }
    } else {
      s->v[++k] = s->v[i];
      if (lo_src) lo_src[k] = i;
      if (hi_src) hi_src[k] = i;
    }
  }
  s->n = k + 1;
}

void sr_ivs_join_close(ivset *s, double gap) {
  sr_ivs_join_close_src(s, gap, NULL, NULL);
}

int sr_ivs_copy(const ivset *a, ivset *out) {
  if (a->n > out->cap) {
    iv_t *v = realloc(out->v, sizeof *v * (size_t)a->n);
    if (!v) return -1;
    out->v = v;
    out->cap = a->n;
  }
  if (a->n) memcpy(out->v, a->v, sizeof *a->v * (size_t)a->n);
  out->n = a->n;
  return 0;
}

int sr_ivs_union(const ivset *a, const ivset *b, ivset *out) {
  int i = 0, j = 0;
  out->n = 0;
  while (i < a->n || j < b->n) {
    const iv_t *x = (j >= b->n || (i < a->n && a->v[i].lo <= b->v[j].lo)) ? &a->v[i++] : &b->v[j++];
    if (sr_ivs_push(out, x->lo, x->hi)) return -1;
  }
  return 0;
}

int sr_ivs_intersect(const ivset *a, const ivset *b, ivset *out) {
  out->n = 0;
  for (int i = 0, j = 0; i < a->n && j < b->n;) {
    double lo = fmax(a->v[i].lo, b->v[j].lo), hi = fmin(a->v[i].hi, b->v[j].hi);
    if (lo <= hi && sr_ivs_push(out, lo, hi)) return -1;
    if (a->v[i].hi < b->v[j].hi)
      ++i;
    else
      ++j;
  }
  return 0;
}

/* Index of an interval of s that meets [lo, hi], or -1. */
int sr_ivs_meets(const ivset *s, double lo, double hi) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo <= hi && lo <= s->v[i].hi) return i;
  return -1;
}

int sr_ivs_contains(const ivset *s, double q) {
  return sr_ivs_meets(s, q, q) >= 0;
}

/* Index in Tn of the interval containing interval j of Tp (Tp within Tn), or -1. */
int sr_ivs_remap(int j, const ivset *Tp, const ivset *Tn) {
  return j >= 0 && j < Tp->n ? sr_ivs_meets(Tn, Tp->v[j].lo, Tp->v[j].hi) : -1;
}

/* The closure of Tn minus Tp (Tp within Tn, both sorted): the part of the target that is new
 * at this step. Controls landing in Tn are those landing in Tp or in this part. */
int sr_ivs_new_part(const ivset *Tn, const ivset *Tp, ivset *D) {
  D->n = 0;
  for (int k = 0; k < Tn->n; ++k) {
    double lo = Tn->v[k].lo, hi = Tn->v[k].hi, cur = lo;
    int inside = 0;
    for (int q = 0; q < Tp->n; ++q) {
      double a = Tp->v[q].lo, b = Tp->v[q].hi;
      if (b < lo || a > hi) continue;
      if (a > cur && sr_ivs_push(D, cur, a)) return -1;
      inside = 1;
      cur = fmax(cur, b);
    }
    if (!inside) {
      if (sr_ivs_push(D, lo, hi)) return -1;
    } else if (hi > cur && sr_ivs_push(D, cur, hi))
      return -1;
  }
  return 0;
}

/* 1 if one interval of s holds [lo, hi] but for at most tol at either end. */
int sr_ivs_covers(const ivset *s, double lo, double hi, double tol) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo <= lo + tol && hi - tol <= s->v[i].hi) return 1;
  return 0;
}

/* 1 if s meets the open interval (lo + tol, hi - tol). */
int sr_ivs_meets_open(const ivset *s, double lo, double hi, double tol) {
  for (int i = 0; i < s->n; ++i)
    if (s->v[i].lo < hi - tol && lo + tol < s->v[i].hi) return 1;
  return 0;
}

int sr_ivs_close(const ivset *a, const ivset *b, double tol) {
  if (a->n != b->n) return 0;
  for (int i = 0; i < a->n; ++i)
    if (fabs(a->v[i].lo - b->v[i].lo) > tol || fabs(a->v[i].hi - b->v[i].hi) > tol) return 0;
  return 1;
}

int sr_ivs_from_pairs(const double *t, size_t nt, ivset *T) {
  iv_t *v = malloc(sizeof(iv_t) * nt);
  if (!v) return -1;
  for (size_t k = 0; k < nt; ++k) {
    v[k].lo = t[2 * k];
    v[k].hi = t[2 * k + 1];
  }
  for (size_t a = 1; a < nt; ++a) /* insertion sort: targets are short lists */
    for (size_t b = a; b > 0 && v[b].lo < v[b - 1].lo; --b) {
      iv_t x = v[b];
      v[b] = v[b - 1];
      v[b - 1] = x;
    }
  T->n = 0;
  for (size_t k = 0; k < nt; ++k)
    if (sr_ivs_push(T, v[k].lo, v[k].hi)) {
      free(v);
      return -1;
    }
  free(v);
  return 0;
}
