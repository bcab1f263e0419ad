#!/usr/bin/env bash
# Regenerates python/pdcal/_core.pyi from the built module (run after changing bindings/).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
(cd "$tmp" && "$OLDPWD/.venv/bin/stubgen" -m pdcal._core -o "$tmp" >/dev/null)
grep -v "^import flags$" "$tmp/pdcal/_core.pyi" > python/pdcal/_core.pyi
rm -rf "$tmp"
echo "wrote python/pdcal/_core.pyi"
