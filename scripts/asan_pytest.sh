#!/usr/bin/env bash
# The fast Python tests against the module _core of build/sanitize (ASan + UBSan, clang): the
# package's Python files and the sanitized _core side by side in build/sanitize/python, first on
# PYTHONPATH, with the ASan runtime (and libstdc++, whose __cxa_throw ASan intercepts) preloaded
# into the interpreter; the CLI tests run the sanitized pdcal_cpp (PDCAL_CPP) (docs/fuzzing.md).
# Usage: scripts/asan_pytest.sh [PYTEST ARGS...]   (default: the tests of ASAN_PYTEST_FILES)
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/sanitize
pkg=$build/python/pdcal
rm -rf "$pkg"
mkdir -p "$pkg"
for f in python/pdcal/*; do ln -s "$PWD/$f" "$pkg/"; done
core=$(ls "$build"/_core*.so)
ln -s "$PWD/$core" "$pkg/"
files=${ASAN_PYTEST_FILES:-tests/python/test_kinematics.py tests/python/test_model.py tests/python/test_campaign.py}
[ $# -gt 0 ] || set -- $files
# The sanitizers' reports go to build/sanitize/sanitizer-python.PID (pytest captures stderr, and a
# process the sanitizer ends takes its captured output with it).
rm -f "$build"/sanitizer-python.*
# pdcal_cpp carries clang's static ASan runtime, which refuses the preloaded shared one: the CLI
# tests run it through a wrapper that drops the preload.
wrap=$build/python/pdcal_cpp
printf '#!/bin/sh\nunset LD_PRELOAD\nexec "%s" "$@"\n' "$PWD/$build/pdcal_cpp" >"$wrap"
chmod +x "$wrap"
export PDCAL_CPP=$PWD/$wrap PYTHONPATH=$PWD/$build/python
# clang links no sanitizer runtime into a shared library: the module takes it from the preload.
export LD_PRELOAD="$(clang++ -print-runtime-dir)/libclang_rt.asan-x86_64.so $(gcc -print-file-name=libstdc++.so)"
export ASAN_OPTIONS=detect_leaks=0:log_path=$PWD/$build/sanitizer-python UBSAN_OPTIONS=print_stacktrace=1:log_path=$PWD/$build/sanitizer-python
.venv/bin/python -c 'import sys, pdcal._core as c; sys.exit(0 if "/build/sanitize/" in c.__file__ else "not the sanitized module: " + c.__file__)'
rc=0
.venv/bin/python -m pytest -q -p no:cacheprovider "$@" || rc=$?
for f in "$build"/sanitizer-python.*; do [ -f "$f" ] && { echo "== $f"; cat "$f"; rc=1; }; done
exit $rc
