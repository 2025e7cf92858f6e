#!/usr/bin/env bash
# stepreach setup for a fresh Debian bookworm machine: installs the missing system packages
# (apt-get, as root), makes a venv in .venv, installs the package into it, then runs the main
# job (`stepreach paper`, the figures of the paper; STEPREACH_SETUP_ONLY=1 skips it).
set -euo pipefail
cd "$(dirname "$0")/.."

pkgs=(build-essential cmake ninja-build libsundials-dev libnlopt-dev python3-venv python3-dev clang-format)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing system packages: ${missing[*]}"
  if [ "$(id -u)" -eq 0 ]; then SUDO=; elif command -v sudo >/dev/null; then SUDO=sudo; else
    echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $($PY --version)"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# build requirements in the venv too, so that tests/run.sh can rebuild without isolation
.venv/bin/python -m pip install -q "scikit-build-core>=0.10" "cffi>=2.0"
.venv/bin/python -m pip install -q --no-build-isolation ".[test,sweep]"
echo "setup: installed stepreach $(.venv/bin/python -c 'import stepreach; print(stepreach.__version__)') into .venv"

if [ "${STEPREACH_SETUP_ONLY:-0}" != 1 ]; then
  .venv/bin/stepreach paper --out stepreach-paper
fi
