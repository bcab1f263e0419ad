#!/usr/bin/env bash
# The fast Python tests against the module _core of build/asan (ASan + UBSan, gcc): the
# package's Python files and the sanitized _core side by side in build/asan/python, first on
# PYTHONPATH, with the ASan runtime preloaded into the interpreter (docs/fuzzing.md).
# Usage: scripts/asan_pytest.sh [PYTEST ARGS...]   (default: the tests of ASAN_PYTEST_FILES)
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/asan
pkg=$build/python/pdcal
rm -rf "$pkg"
mkdir -p "$pkg"
for f in python/pdcal/*; do ln -s "$PWD/$f" "$pkg/"; done
core=$(ls "$build"/_core*.so)
ln -s "$PWD/$core" "$pkg/"
files=${ASAN_PYTEST_FILES:-tests/python/test_kinematics.py tests/python/test_model.py tests/python/test_campaign.py}
[ $# -gt 0 ] || set -- $files
PYTHONPATH=$PWD/$build/python LD_PRELOAD=$(gcc -print-file-name=libasan.so) ASAN_OPTIONS=detect_leaks=0 \
  UBSAN_OPTIONS=print_stacktrace=1 .venv/bin/python -m pytest -q -p no:cacheprovider "$@"
