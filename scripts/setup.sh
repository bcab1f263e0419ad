#!/usr/bin/env bash
# Installs whatever is missing on a Debian machine and builds pdcal into .venv.
# A second run skips what is done. Used by `make demo` and `make test`.
set -euo pipefail
cd "$(dirname "$0")/.."

# liburdfdom-dev, libyaml-cpp-dev: the mechanism descriptions (URDF + the closures' YAML, docs/mechanisms.md).
# chromium: the report's test renders it in a headless browser (tests/python/test_report.py).
APT_PKGS=(build-essential cmake ninja-build pkg-config libeigen3-dev libceres-dev libgoogle-glog-dev
          libgtest-dev libgmock-dev nlohmann-json3-dev libcli11-dev python3-dev python3-venv clang libclang-rt-14-dev
          ccache chromium liburdfdom-dev libyaml-cpp-dev)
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
  # pybind11 (the module's signatures) and mypy (its stubgen) pinned: python/pdcal/_core.pyi is
  # their output for the module, word for word (scripts/gen-stubs.sh, tests/python/test_stubs.py).
  $PY -m pip install -q "scikit-build-core>=0.10" "pybind11==3.1.0" "numpy>=1.22" "matplotlib>=3.5" "tqdm>=4.60"
  touch "$stamp_deps"
fi
# The test tools only for `make test` (scripts/setup.sh test): `make demo` does without them.
stamp_test=.venv/.pdcal-test-deps
if [ "${1:-}" = "test" ] && { [ ! -f "$stamp_test" ] || [ pyproject.toml -nt "$stamp_test" ]; }; then
  echo "setup: installing the test tools"
  $PY -m pip install -q "pytest>=7" "scipy>=1.8" "mypy==2.5.0" "hypothesis>=6" "lizard>=1.17" "pytest-xdist>=3"
  # pin (Pinocchio): the oracle of the described mechanisms' kinematics (tests/python/test_described.py)
  $PY -m pip install -q "pin>=2.7"
  touch "$stamp_test"
fi
# scripts/setup.sh test --deps-only: the packages alone, not the build (make test builds the package
# beside the sanitized build).
[ "${2:-}" = "--deps-only" ] && exit 0
stamp=.venv/.pdcal-installed
if [ ! -f "$stamp" ] || [ -n "$(find cpp bindings python CMakeLists.txt pyproject.toml cmake -newer "$stamp" -type f 2>/dev/null | head -1)" ]; then
  echo "setup: building and installing pdcal"
  # In build/cpp, the tree `make cpp` adds the tests to: the engine is compiled once for both.
  # The build's progress ([12/85] Building CXX object ...) shows line by line, so that it never
  # looks hung; the whole log is build/package-build.log, and its end is shown if the build fails.
  mkdir -p build
  log=build/package-build.log
  $PY -m pip install -v --no-build-isolation --no-deps -C build-dir=build/cpp . >"$log" 2>&1 &
  pip_pid=$!
  { tail -n +1 -f "$log" --pid=$pip_pid 2>/dev/null | grep --line-buffered -E '^ *\[[0-9]+/[0-9]+\] ' | \
    sed -u -E 's/^ *(\[[0-9]+\/[0-9]+\]) (Building|Linking) [A-Z+]+ (object|static library|shared module|executable) /setup: \1 \2 /'; } || true
  if ! wait $pip_pid; then
    echo "setup: the package build failed; the end of $log:" >&2
    tail -n 60 "$log" >&2
    exit 1
  fi
  touch "$stamp"
fi
