#!/usr/bin/env bash
# Installs whatever is missing on a Debian machine and builds pdcal into .venv.
# A second run skips what is done. Used by `make demo` and `make test`.
set -euo pipefail
cd "$(dirname "$0")/.."

# chromium: the report's test renders it in a headless browser (tests/python/test_report.py).
APT_PKGS=(build-essential cmake ninja-build pkg-config libeigen3-dev libceres-dev libgoogle-glog-dev
          libgtest-dev libgmock-dev nlohmann-json3-dev libcli11-dev python3-dev python3-venv clang libclang-rt-14-dev
          chromium)
missing=()
for p in "${APT_PKGS[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
# python3-venv/python3-dev are only needed when this python3 cannot make a venv / lacks headers.
if python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  missing=("${missing[@]/python3-venv}")
fi
if python3 -c 'import sysconfig,os,sys; sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"],"Python.h")) else 1)'; then
  missing=("${missing[@]/python3-dev}")
fi
todo=()
for p in "${missing[@]}"; do [ -n "$p" ] && todo+=("$p"); done
if [ ${#todo[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${todo[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q "${todo[@]}"
fi
# LinuxCNC 2.9 (POSIX non-realtime is enough) for the pdcalkins module and its headless test;
# --no-install-recommends, or apt pulls in a real-time kernel.
LCNC_PKGS=(linuxcnc-uspace linuxcnc-uspace-dev)
lcnc_todo=()
for p in "${LCNC_PKGS[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || lcnc_todo+=("$p")
done
if [ ${#lcnc_todo[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${lcnc_todo[*]} (without recommends)"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${lcnc_todo[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
PY=.venv/bin/python
stamp_deps=.venv/.pdcal-deps
if [ ! -f "$stamp_deps" ] || [ pyproject.toml -nt "$stamp_deps" ]; then
  echo "setup: installing Python packages"
  $PY -m pip install -q --upgrade pip
  $PY -m pip install -q "scikit-build-core>=0.10" "pybind11>=3" "numpy>=1.22" "matplotlib>=3.5" "tqdm>=4.60" \
      "pytest>=7" "scipy>=1.8" "mypy>=1.5" "hypothesis>=6"
  touch "$stamp_deps"
fi
stamp=.venv/.pdcal-installed
if [ ! -f "$stamp" ] || [ -n "$(find cpp bindings python CMakeLists.txt pyproject.toml cmake -newer "$stamp" -type f 2>/dev/null | head -1)" ]; then
  echo "setup: building and installing pdcal"
  # In build/cpp, the tree `make cpp` adds the tests to: the engine is compiled once for both.
  $PY -m pip install -q --no-build-isolation --no-deps -C build-dir=build/cpp .
  touch "$stamp"
fi
