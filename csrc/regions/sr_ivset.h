/* Internal: interval sets (sr_ivset.c): sorted unions of closed intervals, the
 * engine's representation of every set of states and controls. */
#ifndef SR_IVSET_H
#define SR_IVSET_H

#include <stddef.h>

typedef struct {
  double lo, hi;
} iv_t;
typedef struct {
  iv_t *v;
  int n, cap;
} ivset;

void sr_ivs_free(ivset *s);
/* Append [lo, hi], kept sorted by the caller; merges with the last interval if they meet. */
int sr_ivs_push(ivset *s, double lo, double hi);
/* out = a, interval for interval. */
int sr_ivs_copy(const ivset *a, ivset *out);
/* Joins neighbouring intervals of (sorted) s that lie within gap of each other, in place. */
void sr_ivs_join_close(ivset *s, double gap);
/* The same join; for each joined interval k, lo_src[k] and hi_src[k] (arrays of s->n entries
 * on entry, or NULL) receive the index in the input of the interval whose lo and hi it kept. */
void sr_ivs_join_close_src(ivset *s, double gap, int *lo_src, int *hi_src);
int sr_ivs_union(const ivset *a, const ivset *b, ivset *out);
int sr_ivs_intersect(const ivset *a, const ivset *b, ivset *out);
/* Index of an interval of s that meets [lo, hi], or -1. */
int sr_ivs_meets(const ivset *s, double lo, double hi);
int sr_ivs_contains(const ivset *s, double q);
/* Index in Tn of the interval containing interval j of Tp (Tp within Tn), or -1. */
int sr_ivs_remap(int j, const ivset *Tp, const ivset *Tn);
/* The closure of Tn minus Tp (Tp within Tn, both sorted). */
int sr_ivs_new_part(const ivset *Tn, const ivset *Tp, ivset *D);
/* 1 if one interval of s holds [lo, hi] but for at most tol at either end. */
int sr_ivs_covers(const ivset *s, double lo, double hi, double tol);
/* 1 if s meets the open interval (lo + tol, hi - tol). */
int sr_ivs_meets_open(const ivset *s, double lo, double hi, double tol);
/* 1 if a and b have as many intervals and each end is within tol. */
int sr_ivs_close(const ivset *a, const ivset *b, double tol);
/* The union of nt intervals given as pairs lo, hi in any order. */
int sr_ivs_from_pairs(const double *t, size_t nt, ivset *T);

#endif
