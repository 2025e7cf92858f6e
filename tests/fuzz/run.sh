#!/usr/bin/env bash
# Build the libFuzzer harnesses (clang, -fsanitize=fuzzer,address,undefined) and fuzz each
# for SECONDS (default 30) from the seed corpus in tests/fuzz/corpus/<harness>; new inputs
# are kept there, crash reproducers go to tests/fuzz/crashes/. Needs clang and
# libclang-rt-14-dev (apt-get install clang libclang-rt-14-dev); CLANG=/path/to/clang picks one.
#   bash tests/fuzz/run.sh            # 30 s per harness
#   SECONDS_PER=600 bash tests/fuzz/run.sh
#   bash tests/fuzz/run.sh --replay   # only replay the corpus (seconds)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=build/fuzz
mkdir -p tests/fuzz/crashes
# the harnesses and the library are built by CMakeLists.txt (its one source list), with clang
cc=${CLANG:-$(command -v clang || command -v clang-14 || true)}
if [ -z "$cc" ]; then
  echo "fuzz: clang not found (apt-get install clang libclang-rt-14-dev, or set CLANG)" >&2
  exit 1
fi
cmake -S . -B "$out" -G Ninja -DCMAKE_C_COMPILER="$cc" -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_C_FLAGS=-O1 -DSTEPREACH_SANITIZE=address,undefined -DSTEPREACH_BUILD_FUZZ=ON \
  -DSTEPREACH_BUILD_TESTS=OFF > /dev/null
cmake --build "$out" --target fuzz_step fuzz_regions
for h in fuzz_step fuzz_regions; do
  mkdir -p "tests/fuzz/corpus/$h"
  if [ "${1:-}" = "--replay" ]; then
    "$out/$h" -runs=0 -artifact_prefix=tests/fuzz/crashes/ "tests/fuzz/corpus/$h" 2>&1 | tail -3
  else
    "$out/$h" -max_total_time="${SECONDS_PER:-30}" -timeout=20 -rss_limit_mb=4096 \
      -artifact_prefix=tests/fuzz/crashes/ -print_final_stats=1 "tests/fuzz/corpus/$h" 2>&1 | tail -12
  fi
done
