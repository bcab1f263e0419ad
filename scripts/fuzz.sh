#!/usr/bin/env bash
# Runs the fuzz targets of build/sanitize (tests/fuzz/fuzz_*.cpp) for SECONDS each and prints the
# executions per target; fails when a target finds a crash, a hang or a broken contract.
# Usage: scripts/fuzz.sh SECONDS [TARGET...]   (used by `make fuzz` and `make test-fuzz`)
# New corpus entries go to build/sanitize/corpus/TARGET; findings to build/sanitize/findings/.
set -uo pipefail
cd "$(dirname "$0")/.."
secs=${1:?usage: scripts/fuzz.sh SECONDS [TARGET...]}
shift
build=build/sanitize
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in tests/fuzz/fuzz_*.cpp; do t=${f#tests/fuzz/fuzz_}; targets+=("${t%.cpp}"); done
fi
mkdir -p "$build/logs" "$build/findings"
# Leaks inside libraries pdcal cannot fix (urdfdom's, on a file it rejects): tests/fuzz/lsan.supp.
export LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
failed=()
# Two targets at a time (the machine's two cores), then the table in the targets' order.
jobs=${FUZZ_JOBS:-2}
run_one() {
  local t=$1 bin=$build/tests/fuzz/fuzz_$1 log=$build/logs/$1.log
  mkdir -p "$build/corpus/$t"
  local opts=(-max_total_time="$secs" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1
              -artifact_prefix="$build/findings/$t-")
  [ -f "tests/fuzz/$t.dict" ] && opts+=(-dict="tests/fuzz/$t.dict")
  "$bin" "${opts[@]}" "$build/corpus/$t" "tests/fuzz/corpus/$t" >"$log" 2>&1
  echo $? >"$build/logs/$t.rc"
}
running=0
for t in "${targets[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
done
wait
printf '%-14s %12s %10s %8s %s\n' target executions exec/s cov result
for t in "${targets[@]}"; do
  log=$build/logs/$t.log
  rc=$(cat "$build/logs/$t.rc" 2>/dev/null || echo 1)
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  if [ "$rc" -eq 0 ]; then result=ok; else result="FAILED (exit $rc, log $log)"; failed+=("$t"); fi
  printf '%-14s %12s %10s %8s %s\n' "$t" "${runs:-?}" "${rate:-?}" "${cov:-?}" "$result"
done
if [ ${#failed[@]} -gt 0 ]; then
  for t in "${failed[@]}"; do echo "== $t"; grep -v '^#\|^INFO\|^stat::' "$build/logs/$t.log" | tail -40; done
  echo "fuzz: findings in ${failed[*]} (inputs in $build/findings/); fix them and add each to tests/fuzz/corpus/TARGET"
  exit 1
fi
