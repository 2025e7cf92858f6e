/* The registry of models known by name. Adding a model: define its sr_model_def in its own
 * file, list it here and add the file to the source list in CMakeLists.txt; nothing else
 * changes (the region engine, the bindings and the command line take the names from here). */
#include <string.h>

#include "sr_model.h"

extern const sr_model_def sr_model_ip, sr_model_lip, sr_model_legmass;

static const sr_model_def *const registry[] = {&sr_model_ip, &sr_model_lip, &sr_model_legmass};
#define NREGISTRY (sizeof registry / sizeof registry[0])

const sr_model_def *sr_find_model(const char *name) {
  for (size_t i = 0; i < NREGISTRY; ++i)
    if (strcmp(registry[i]->name, name) == 0) return registry[i];
  return NULL;
}

const char *sr_model_name_at(size_t i) {
  return i < NREGISTRY ? registry[i]->name : NULL;
}
