/* Internal: reuse across steps (sr_reuse.c). The ends a projection refined at a grid state are
 * noted with the scan line of their bracket and the starts of their search; at a later step
 * the search of the same bracket starts only from the starts that are new, and the noted end
 * stands where its active constraints do not involve a moved end of the target
 * (docs/regions.md, "Reuse across steps"). */
#ifndef SR_REUSE_H
#define SR_REUSE_H

#include <stddef.h>

#include "sr_ivset.h"

#define SRE_REUSE_STARTS 16 /* starts of one search noted (a search with more: not noted) */

/* One refined end: its bracket (control c, side, te: the scan lines of the bracket, as one
 * number the caller makes), the starts its search
 * began from (nst of them, 2 controls each) and its answer: the confirmed controls u, their
 * landing q1 and the target interval [a, b] of the search that found it. */
typedef struct {
  int c, side, te, nst;
  double st[2 * SRE_REUSE_STARTS];
  double u[2], q1, a, b;
} sre_endrec_t;

typedef struct {
  sre_endrec_t *v;
  int n, cap;
} sre_endrecs_t;

/* Per grid state: the ends noted when it was last projected (prev, read) and those of the
 * projection at hand (cur, written). Each state is touched by the one worker projecting it,
 * so the results do not depend on the threads. */
typedef struct {
  size_t N;
  sre_endrecs_t *prev, *cur; /* [N] each */
} sre_reuse_t;

/* 0, or -1 out of memory (R then holds nothing to free). */
int sre_reuse_alloc(sre_reuse_t *R, size_t N);
void sre_reuse_free(sre_reuse_t *R);
/* A new projection of state i starts: its last ends become the ones to reuse. */
void sre_reuse_begin(sre_reuse_t *R, size_t i);
/* The noted end of state i for the bracket (c, side, te), if it still stands for the target
 * T (sre_reuse_valid; margin < 0: it only has to land in T, as a point that confirms a box
 * edge), with *j its interval in T; else NULL. */
const sre_endrec_t *sre_reuse_get(const sre_reuse_t *R, size_t i, int c, int side, int te,
                                  const ivset *T, double margin, int *j);
/* Whether u (2 controls) is one of r's starts, bitwise. */
int sre_reuse_had_start(const sre_endrec_t *r, const double *u);
/* Notes the end u (landing q1, found for the target interval [a, b]) of the bracket (c, side,
 * te) searched from the nst starts st for the projection at hand; 0, or -1 out of memory. A
 * search with more than SRE_REUSE_STARTS starts, or a bracket noted already, is not noted. */
int sre_reuse_note(sre_reuse_t *R, size_t i, int c, int side, int te, int nst, const double *st,
                   const double *u, double q1, double a, double b);
/* Whether an end landing at q1, found for the target interval [a, b], is still the end of its
 * search for the target T, a superset: its landing lies in an interval [A, B] of T, and at
 * each end of [a, b] either the landing is not active (q1|q1| differs from a|a| by more than
 * margin: the landing constraints are q|q| differences, divided by a scale of at most 1) or
 * that end did not move (a == A, b == B). Returns that interval's index, or -1. */
int sre_reuse_valid(const ivset *T, double q1, double a, double b, double margin);

#endif
