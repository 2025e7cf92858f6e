/* The registry of models known by name. Adding a model: define its sr_model_def in its own
 * file, list it here and add the file to CMakeLists.txt; nothing else changes (the region
 * engine and the bindings are model-agnostic). */
#include <string.h>

#include "sr_model.h"

extern const sr_model_def sr_model_ip, sr_model_lip, sr_model_legmass;

static const sr_model_def *const registry[] = {&sr_model_ip, &sr_model_lip, &sr_model_legmass};

const sr_model_def *sr_find_model(const char *name) {
  for (size_t i = 0; i < sizeof registry / sizeof registry[0]; ++i)
    if (strcmp(registry[i]->name, name) == 0) return registry[i];
  return NULL;
}
