#!/usr/bin/env bash
# The whole test suite: C tests through ctest, then pytest against a fresh install of this
# checkout into .venv (made by python/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  echo "tests: no .venv: run 'bash python/setup.sh' first" >&2; exit 1
fi
cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build/ctest
ctest --test-dir build/ctest --output-on-failure
.venv/bin/python -m pip install -q --no-build-isolation --no-deps .
.venv/bin/python -m pytest -q tests/python "$@"
