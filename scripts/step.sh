#!/usr/bin/env bash
# Runs one step of `make test` and records its wall time: scripts/step.sh NAME COMMAND...
# The times go to build/test-times.tsv; `scripts/step.sh --report` prints them (make test does, at
# its end, passed or failed), so that everyone sees where the time goes.
set -uo pipefail
cd "$(dirname "$0")/.."
times=build/test-times.tsv
if [ "${1:-}" = "--report" ]; then
  [ -f "$times" ] || exit 0
  echo "== make test: the time of each step (wall; the two chains run side by side)"
  awk -F'\t' '{ printf "  %-34s %6.0f s  %5.1f min  %s\n", $1, $2, $2 / 60, $3 }' "$times"
  exit 0
fi
name=$1; shift
mkdir -p build
start=$(date +%s.%N)
"$@"
rc=$?
end=$(date +%s.%N)
status=passed; [ $rc -eq 0 ] || status="FAILED (exit $rc)"
printf "%s\t%s\t%s\n" "$name" "$(awk "BEGIN { print $end - $start }")" "$status" >>"$times"
exit $rc
