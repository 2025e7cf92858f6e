/* Replays a fuzz corpus without libFuzzer: runs LLVMFuzzerTestOneInput on every file of the
 * directories given (a harness traps on any violation). Built into the ctest suite. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int main(int argc, char **argv) {
  static uint8_t buf[1 << 20];
  long n = 0;
  for (int a = 1; a < argc; ++a) {
    DIR *d = opendir(argv[a]);
    if (!d) {
      fprintf(stderr, "cannot open %s\n", argv[a]);
      return 2;
    }
    struct dirent *e;
    while ((e = readdir(d))) {
      if (e->d_name[0] == '.') continue;
      char path[4096];
      snprintf(path, sizeof path, "%s/%s", argv[a], e->d_name);
      FILE *f = fopen(path, "rb");
      if (!f) continue;
      size_t len = fread(buf, 1, sizeof buf, f);
      fclose(f);
      LLVMFuzzerTestOneInput(buf, len);
      ++n;
    }
    closedir(d);
  }
  printf("replayed %ld inputs\n", n);
  return n > 0 ? 0 : 1;
}
