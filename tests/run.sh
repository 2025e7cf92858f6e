#!/usr/bin/env bash
# The whole test suite: lint and format checks, C tests through ctest, then pytest against a
# fresh install of this checkout into .venv (made by python/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  echo "tests: no .venv: run 'bash python/setup.sh' first" >&2; exit 1
fi
# lint and format: ruff (Python, pyproject.toml) and clang-format (C, .clang-format)
.venv/bin/python -m ruff check python tests benchmarks bindings examples
.venv/bin/python -m ruff format --check python tests benchmarks bindings examples
git ls-files -z -- 'csrc/*.c' 'csrc/*.h' 'tests/c/*.c' 'tests/c/*.h' 'tests/fuzz/*.c' \
  'tests/fuzz/*.h' | xargs -0 clang-format --dry-run --Werror
# no merge conflict left in any tracked text file (the fuzz corpus is binary)
if git grep -n -I -E '^(<<<<<<< |>>>>>>> |=======$)' -- ':!tests/fuzz/corpus'; then
  echo "tests: merge conflict markers above" >&2; exit 1
fi
cmake -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build/ctest
ctest --test-dir build/ctest --output-on-failure
.venv/bin/python -m pip install -q --no-build-isolation --no-deps .
.venv/bin/python -m pytest -q tests/python "$@"
