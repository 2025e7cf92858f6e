/* Minimal test helpers for the C tests: count failures, print each with its line. */
#ifndef SR_TEST_CHECK_H
#define SR_TEST_CHECK_H
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stepreach.h"

static int n_fail = 0, n_check = 0;

#define CHECK(cond, ...)                                                       \
  do {                                                                         \
    ++n_check;                                                                 \
    if (!(cond)) {                                                             \
      ++n_fail;                                                                \
      fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond); \
      fprintf(stderr, __VA_ARGS__);                                            \
      fprintf(stderr, "\n");                                                   \
    }                                                                          \
  } while (0)

/* call must fail with SR_EINVAL and a message that contains word (the parameter's name) */
#define REFUSED(call, word)                                                          \
  do {                                                                               \
    int st_ = (call);                                                                \
    CHECK(st_ == SR_EINVAL && strstr(sr_errmsg(), word) != NULL,                     \
          "%s -> %d, message '%s' should name '%s'", #call, st_, sr_errmsg(), word); \
  } while (0)

#define DONE()                                         \
  do {                                                 \
    printf("%d checks, %d failed\n", n_check, n_fail); \
    return n_fail ? EXIT_FAILURE : EXIT_SUCCESS;       \
  } while (0)

/* The model `name` with default parameters, limits and tolerances; exits the test if it
 * cannot be made. */
/* Model `name` with limits lim (NULL: the defaults), or exit with the message. */
static inline sr_model *model_with_or_exit(const char *name, const sr_limits *lim) {
  sr_model *m = NULL;
  if (sr_model_create(&m, name, NULL, 0, lim, NULL) != SR_OK) {
    printf("%s\n", sr_errmsg());
    exit(EXIT_FAILURE);
  }
  return m;
}

static inline sr_model *model_or_exit(const char *name) {
  return model_with_or_exit(name, NULL);
}

/* The IP at the paper's Fig. 3 limits (p_max 0.25, t_min 0.5), or exit. */
static inline sr_model *paper_ip_or_exit(void) {
  sr_limits lim;
  sr_limits_default(&lim);
  lim.p_max = 0.25;
  lim.t_min = 0.5;
  return model_with_or_exit("ip", &lim);
}

/* The region options' defaults with grid states and steps set. */
static inline sr_region_opts opts_with(size_t grid, int max_steps) {
  sr_region_opts o;
  sr_region_opts_default(&o);
  o.grid = grid;
  o.max_steps = max_steps;
  return o;
}

/* Deterministic uniform numbers in [0, 1) (xorshift64*). */
static unsigned long long rng_state = 88172645463325252ULL;
static double urand(void) {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (double)((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}
#endif
