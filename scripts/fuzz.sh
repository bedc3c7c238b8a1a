#!/usr/bin/env bash
# scripts/fuzz.sh [SECONDS] [HARNESS...]: builds the libFuzzer harnesses of test/fuzz (clang,
# AddressSanitizer + UndefinedBehaviorSanitizer) in build/fuzz and runs each for SECONDS
# (default 60), two at a time, from a copy of its seed corpus (test/fuzz/corpus/NAME; what the
# run adds stays in build/fuzz/corpus). Prints executions and coverage per harness; exits 1 if
# any found a crash, a sanitizer report or a broken invariant (the input is kept in
# build/fuzz/artifacts: make it a regression test). Not a test: run_tests.sh runs it briefly.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
source "$HERE/env.sh"
SECONDS_EACH=${1:-60}
[ $# -gt 0 ] && shift
HARNESSES=(table_csv calibration_yaml pose_stream tf_corrector urdf_check)
[ $# -gt 0 ] && HARNESSES=("$@")
OUT=$EMTC_BUILD/fuzz
cmake -S "$EMTC_ROOT/test/fuzz" -B "$OUT" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE= >/dev/null
cmake --build "$OUT" -j "$JOBS" -- $(printf 'fuzz_%s ' "${HARNESSES[@]}") >"$OUT/build.log" 2>&1 || { tail -30 "$OUT/build.log"; exit 1; }
mkdir -p "$OUT/artifacts" "$OUT/logs"
# Leaks are reported (libFuzzer's default), except urdfdom's own (test/fuzz/lsan.supp says why).
export LSAN_OPTIONS="suppressions=$EMTC_ROOT/test/fuzz/lsan.supp:print_suppressions=0"
# No stack recorded at each allocation: in the calibration reader's run it was a third of the time
# (yaml-cpp allocates a node per scalar), for executions 1.4 times as many. Every error is still
# caught and its input kept; only a report's "allocated by" stack is missing: rerun the input with
# ASAN_OPTIONS= for it.
export ASAN_OPTIONS=${ASAN_OPTIONS-malloc_context_size=0}
run_one() {
  local name=$1 seconds=$2 out=$3 root=$4
  mkdir -p "$out/corpus/$name"
  cp -n "$root/test/fuzz/corpus/$name/"* "$out/corpus/$name/" 2>/dev/null || true
  # A fixed seed per run of the script would repeat itself; -seed=0 takes one from the clock.
  "$out/fuzz_$name" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 -max_len=65536 -print_final_stats=1 \
    -artifact_prefix="$out/artifacts/${name}-" "$out/corpus/$name" >"$out/logs/$name.log" 2>&1
}
export -f run_one
status=0
printf '%s\n' "${HARNESSES[@]}" | xargs -P "$JOBS" -I{} bash -c "run_one {} $SECONDS_EACH '$OUT' '$EMTC_ROOT'" || status=1
for name in "${HARNESSES[@]}"; do
  log=$OUT/logs/$name.log
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -oE '(cov|ft): [0-9]+' "$log" | tail -2 | tr '\n' ' ')
  if grep -qE 'ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer)|runtime error|emtc fuzz invariant broken' "$log"; then
    echo "fuzz_$name: FAILED after $execs executions (see $log and $OUT/artifacts/$name-*)"
    grep -E 'invariant broken|runtime error|ERROR:' "$log" | head -5
    status=1
  else
    echo "fuzz_$name: $execs executions in ${SECONDS_EACH} s, $cov, 0 crashes"
  fi
done
exit $status
