#!/usr/bin/env bash
# Build the libFuzzer harnesses (clang, -fsanitize=fuzzer,address,undefined) and fuzz each
# for SECONDS (default 30) from the seed corpus in tests/fuzz/corpus/<harness>; new inputs
# are kept there, crash reproducers go to tests/fuzz/crashes/. Needs clang and
# libclang-rt-14-dev (apt-get install clang libclang-rt-14-dev).
#   bash tests/fuzz/run.sh            # 30 s per harness
#   SECONDS_PER=600 bash tests/fuzz/run.sh
#   bash tests/fuzz/run.sh --replay   # only replay the corpus (seconds)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=build/fuzz
mkdir -p "$out" tests/fuzz/crashes
libs="-lsundials_cvode -lsundials_nvecserial -lsundials_sunnonlinsolfixedpoint -lnlopt -lm -lpthread"
for h in fuzz_step fuzz_regions; do
  clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -Icsrc -Itests/fuzz csrc/sr_core.c csrc/sr_step.c csrc/sr_regions.c csrc/sr_struct.c csrc/sr_models.c \
    csrc/sr_ipfamily.c csrc/model_ip.c csrc/model_lip.c csrc/model_legmass.c "tests/fuzz/$h.c" $libs -o "$out/$h"
done
for h in fuzz_step fuzz_regions; do
  mkdir -p "tests/fuzz/corpus/$h"
  if [ "${1:-}" = "--replay" ]; then
    "$out/$h" -runs=0 "tests/fuzz/corpus/$h" 2>&1 | tail -3
  else
    "$out/$h" -max_total_time="${SECONDS_PER:-30}" -timeout=20 -rss_limit_mb=4096 \
      -artifact_prefix=tests/fuzz/crashes/ -print_final_stats=1 "tests/fuzz/corpus/$h" 2>&1 | tail -12
  fi
done
