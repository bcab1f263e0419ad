#!/usr/bin/env bash
# Generates the type stub of the built module pdcal._core with mypy's stubgen (the mypy that
# scripts/setup.sh installs, pinned there and in pyproject.toml, so that a fresh set-up writes
# the same text). Run it after changing bindings/ and a rebuild (make setup):
#   bash scripts/gen-stubs.sh            # writes python/pdcal/_core.pyi
#   bash scripts/gen-stubs.sh OUT.pyi    # writes OUT.pyi (tests/python/test_stubs.py compares)
# PYTHON: the interpreter whose pdcal is stubbed (default .venv/bin/python).
# The one change to stubgen's text: it reads pybind11's array annotation 'flags.c_contiguous'
# (a string in typing.Annotated) as a module and writes `import flags`, which does not exist.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
py=${PYTHON:-$root/.venv/bin/python}
out=${1:-python/pdcal/_core.pyi}
case $out in /*) ;; *) out=$root/$out ;; esac
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# From an empty directory: the installed package, not the source tree's python/pdcal.
(cd "$tmp" && "$py" -c "import sys; from mypy.stubgen import main; main(sys.argv[1:])" \
  -m pdcal._core -o "$tmp/stubs" >/dev/null)
grep -v "^import flags$" "$tmp/stubs/pdcal/_core.pyi" > "$tmp/_core.pyi"
mv "$tmp/_core.pyi" "$out"
echo "wrote $out"
