/* Internal: the scans of probe states, kept for a probe of the same state again (sr_cache.c;
 * docs/regions.md, "Kept probe scans"). A scan does not depend on the target, and the probes
 * of coarse grids (and some others) fall on the same states at every step. */
#ifndef SR_CACHE_H
#define SR_CACHE_H

#include <stddef.h>

#define SRE_PROBE_SCANS    256    /* at most this many probe scans kept */
#define SRE_PROBE_SCANS_MB (64.0) /* and at most this much memory (one is kept at least) */

/* A ring of scans, each keyed by its state's bits: the control box (4 values) and, per
 * sample (cells of them), viability and q1. */
typedef struct {
  size_t cells;
  int n, cap, most, next; /* kept, room, the ring's size, the slot the next one takes */
  double *s, *box, *q1;   /* [most], [4 most], [cells most] */
  unsigned char *viable;  /* [cells most] */
} sre_scans_t;

/* An empty store for scans of cells samples: 0, or -1 out of memory. */
int sre_scans_init(sre_scans_t *C, size_t cells);
void sre_scans_free(sre_scans_t *C);
/* The kept scan of state s (compared bitwise), its index, or -1. */
int sre_scans_find(const sre_scans_t *C, double s);
/* Copies kept scan k out. */
void sre_scans_get(const sre_scans_t *C, int k, double *box, unsigned char *viable, double *q1);
/* Keeps the scan of state s (the oldest makes room when the ring is full): 0, or -1 out of
 * memory (nothing kept then). */
int sre_scans_put(sre_scans_t *C, double s, const double *box, const unsigned char *viable,
                  const double *q1);

#endif
