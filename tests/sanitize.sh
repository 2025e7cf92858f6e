#!/usr/bin/env bash
# Sanitizers and valgrind on this checkout:
#  1. the C tests built with -DSTEPREACH_SANITIZE=address,undefined (gcc), through ctest;
#  2. valgrind memcheck on the normal C test binaries (0 errors, 0 definitely lost);
#  3. pytest against a sanitized build of the Python module, in its own venv (.venv-asan),
#     with the ASan runtime preloaded (leak detection off: CPython itself keeps memory).
# Run after python/setup.sh. Takes several minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== 1. C tests, address + undefined sanitizers"
cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSTEPREACH_SANITIZE=address,undefined > /dev/null
cmake --build build/asan
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build/asan --output-on-failure
echo "== 2. valgrind memcheck on the C tests"
cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build/ctest
for t in build/ctest/test_*; do
  [ -x "$t" ] || continue
  # every allocation failed in turn: ASan's leak check in step 1 covers it (valgrind: minutes)
  [ "$(basename "$t")" = test_alloc_failures ] && continue
  valgrind --quiet --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
    "$t" > /dev/null
  echo "valgrind $(basename "$t"): 0 errors, 0 definitely lost"
done
echo "== 3. pytest against a sanitized module"
[ -x .venv-asan/bin/python ] || python3 -m venv .venv-asan
.venv-asan/bin/python -m pip install -q --upgrade pip
.venv-asan/bin/python -m pip install -q "scikit-build-core>=0.10" "cffi>=2.0" numpy scipy matplotlib pytest sympy hypothesis \
  "dask[distributed]>=2025.1" "xarray>=2025.1" "zarr>=3.0.8" "tqdm>=4.64"
.venv-asan/bin/python -m pip install -q --no-build-isolation --no-deps \
  -Ccmake.define.STEPREACH_SANITIZE=address,undefined -Cbuild-dir=build/asan-py .
ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  LD_PRELOAD="$(gcc -print-file-name=libasan.so):$(gcc -print-file-name=libubsan.so)" \
  .venv-asan/bin/python -m pytest -q -x tests/python "$@"
