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
# Debian bookworm's libsundials 6.4.1 is compiled without optimisation (-O0); CVODE built from
# Debian's own source of the same release at -O3 (Release) takes about half the time and gives
# the same bits. It goes into build/sundials, where CMakeLists.txt looks first
# (SR_SUNDIALS_PREFIX); where it cannot be built, the system's is used.
SUNDIALS_SRC=sundials_6.4.1+dfsg1.orig.tar.xz
SUNDIALS_SHA256=c61157f1d4be06c704bea40cb131eb63ba2dada161989071604d0a0959cdf04a
SUNDIALS_URL=http://deb.debian.org/debian/pool/main/s/sundials/$SUNDIALS_SRC
build_sundials() {
  local dir=build/sundials-src
  rm -rf "$dir" build/sundials && mkdir -p "$dir"
  # fetched and unpacked by Python (a minimal Debian has neither curl nor xz)
  .venv/bin/python - "$SUNDIALS_URL" "$dir" "$SUNDIALS_SHA256" <<'PYEOF' || return 1
import hashlib, io, sys, tarfile, urllib.request
url, out, sha = sys.argv[1:]
data = urllib.request.urlopen(url, timeout=120).read()
if hashlib.sha256(data).hexdigest() != sha:
    sys.exit(f"setup: {url}: sha256 does not match")
with tarfile.open(fileobj=io.BytesIO(data), mode="r:xz") as tar:
    safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}  # Python >= 3.11.4
    tar.extractall(out, **safe)
PYEOF
  local src=("$dir"/sundials-*)
  cmake -S "${src[0]}" -B "$dir/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_INSTALL_PREFIX="$PWD/build/sundials" -DCMAKE_INSTALL_LIBDIR=lib \
    -DBUILD_CVODE=ON -DBUILD_ARKODE=OFF -DBUILD_CVODES=OFF -DBUILD_IDA=OFF -DBUILD_IDAS=OFF \
    -DBUILD_KINSOL=OFF -DBUILD_SHARED_LIBS=ON -DBUILD_STATIC_LIBS=OFF \
    -DEXAMPLES_ENABLE_C=OFF -DEXAMPLES_INSTALL=OFF \
    > "$dir/configure.log" 2>&1 || return 1
  cmake --build "$dir/build" > "$dir/build.log" 2>&1 || return 1
  cmake --install "$dir/build" > "$dir/install.log" 2>&1 || return 1
  echo "$SUNDIALS_SHA256" > build/sundials/.source-sha256
  rm -rf "$dir"
}
if [ "$(cat build/sundials/.source-sha256 2>/dev/null)" != "$SUNDIALS_SHA256" ]; then
  echo "setup: building CVODE (SUNDIALS 6.4.1, Debian's source) at -O3 into build/sundials"
  if ! build_sundials; then
    rm -rf build/sundials
    echo "setup: warning: could not build CVODE (logs in build/sundials-src); using the system's" >&2
  fi
fi
.venv/bin/python -m pip install -q --no-build-isolation ".[test,sweep]"
echo "setup: installed stepreach $(.venv/bin/python -c 'import stepreach; print(stepreach.__version__)') into .venv"

if [ "${STEPREACH_SETUP_ONLY:-0}" != 1 ]; then
  .venv/bin/stepreach paper --out stepreach-paper
fi
