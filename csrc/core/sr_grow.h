/* Growing arrays: room for one more element. */
#ifndef SR_GROW_H
#define SR_GROW_H
#include <stdlib.h>

/* The array v of *cap elements of elem bytes, n of them used, with room for one more: v itself
 * if n < *cap, else v reallocated to twice the capacity (first if *cap is 0) and *cap updated.
 * NULL if out of memory (v and *cap unchanged). */
static inline void *sr_grow(void *v, int *cap, int n, size_t elem, int first) {
  if (n < *cap) return v;
  int c = *cap ? 2 * *cap : first;
  void *p = realloc(v, elem * (size_t)c);
  if (p) *cap = c;
  return p;
}

#endif
