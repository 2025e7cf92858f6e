/* The scans of probe states, kept in a ring keyed by the state's bits (sr_cache.h). */
#include <stdlib.h>
#include <string.h>

#include "sr_cache.h"

int sre_scans_init(sre_scans_t *C, size_t cells) {
  memset(C, 0, sizeof *C);
  C->cells = cells ? cells : 1;
  double per = (double)C->cells * (sizeof(double) + 1) + 5.0 * sizeof(double);
  double fit = SRE_PROBE_SCANS_MB * 1048576.0 / per;
  C->most = fit >= SRE_PROBE_SCANS ? SRE_PROBE_SCANS : (fit >= 1.0 ? (int)fit : 1);
  return 0;
}

void sre_scans_free(sre_scans_t *C) {
  free(C->s);
  free(C->box);
  free(C->q1);
  free(C->viable);
  C->s = C->box = C->q1 = NULL;
  C->viable = NULL;
  C->n = C->cap = C->next = 0;
}

int sre_scans_find(const sre_scans_t *C, double s) {
  for (int k = 0; k < C->n; ++k)
    if (!memcmp(&C->s[k], &s, sizeof s)) return k;
  return -1;
}

void sre_scans_get(const sre_scans_t *C, int k, double *box, unsigned char *viable, double *q1) {
  memcpy(box, &C->box[4 * (size_t)k], sizeof(double) * 4);
  memcpy(viable, &C->viable[C->cells * (size_t)k], C->cells);
  memcpy(q1, &C->q1[C->cells * (size_t)k], sizeof(double) * C->cells);
}

/* Room for cap scans (each array grown in turn; a failure leaves the old room). */
static int grow(sre_scans_t *C, int cap) {
  double *s = realloc(C->s, sizeof(double) * (size_t)cap);
  if (s) C->s = s;
  double *box = s ? realloc(C->box, sizeof(double) * 4 * (size_t)cap) : NULL;
  if (box) C->box = box;
  double *q1 = box ? realloc(C->q1, sizeof(double) * C->cells * (size_t)cap) : NULL;
  if (q1) C->q1 = q1;
  unsigned char *v = q1 ? realloc(C->viable, C->cells * (size_t)cap) : NULL;
  if (v) C->viable = v;
  if (!v) return -1;
  C->cap = cap;
  return 0;
}

int sre_scans_put(sre_scans_t *C, double s, const double *box, const unsigned char *viable,
                  const double *q1) {
  if (C->n == C->cap && C->cap < C->most) {
    int cap = C->cap ? 2 * C->cap : 4;
    if (grow(C, cap > C->most ? C->most : cap)) return -1;
  }
  int k = C->n < C->cap ? C->n++ : C->next;
  C->next = (k + 1) % C->most;
  C->s[k] = s;
  memcpy(&C->box[4 * (size_t)k], box, sizeof(double) * 4);
  memcpy(&C->viable[C->cells * (size_t)k], viable, C->cells);
  memcpy(&C->q1[C->cells * (size_t)k], q1, sizeof(double) * C->cells);
  return 0;
}
