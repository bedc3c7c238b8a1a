#!/usr/bin/env bash
# emtc's test command (the README's, and the only thing .ci/run calls): installs what is missing,
# builds each configuration once: with catkin (gcc, Release: the tools, nodes, benchmarks and the
# tests that need them), first; then, in the compute lane, the library's GoogleTest suites under
# AddressSanitizer and UndefinedBehaviorSanitizer (clang, a plain CMake build), the threads test
# under ThreadSanitizer, the fuzzers, and the nodelets under ThreadSanitizer. Two lanes share the
# cores:
#   - the compute lane, in the background at the lowest priority: the sanitized build and its
#     ctest run, then the threads test under ThreadSanitizer; the catkin build's ctest run (tools,
#     golden outputs, the metal replay); the fuzzers (built and run briefly); the nodelets built
#     under ThreadSanitizer (gcc, a catkin workspace of their own);
#   - the ROS lane, in the foreground: the rostests against a real roscore, launch file checks, a
#     master restart, the plain CMake package a C++ engine installs (find_package,
#     add_subdirectory), `rosrun emtc ...`, and those nodelets under ThreadSanitizer with ~reload
#     called while transforms stream. These mostly wait (on the master, on rates), so the
#     compute lane takes the cores they leave idle; at nice 0 against 19 they get a core whenever
#     they ask for one.
# Then, alone, a 2-minute soak of the nodelet (its latencies are only worth reporting on an idle
# machine).
# Every stage prints its start, in minutes since the command began.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
stage() { printf '== [%2d:%02d] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }
stage "dependencies"
"$HERE/install_deps.sh"
source "$HERE/env.sh"

stage "catkin (gcc, Release): the tools, nodes and benchmarks, and the tests that need them"
emtc_build_catkin ci

# ---- the compute lane (background, nice 19) --------------------------------------------------
LANE=$EMTC_BUILD/lanes
rm -rf "$LANE" && mkdir -p "$LANE"
# Any sanitizer report fails its test (-fno-sanitize-recover); leaks are reported at exit.
# Then the threads test under ThreadSanitizer (a report fails it).
sanitized_lane() {
  emtc_build_sanitized || return 1
  (cd "$EMTC_BUILD/sanitized" && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j "$JOBS") || return 1
  echo "== ThreadSanitizer: test_threads"
  emtc_build_tsan && emtc_run_tsan
}
lowest() { renice -n 19 -p "$BASHPID" >/dev/null; set +e; }  # (first in each lane: what it starts inherits it)
(lowest; sanitized_lane >"$LANE/sanitized.log" 2>&1; echo $? >"$LANE/sanitized.rc") &
SANITIZED_PID=$!
(lowest; cd "$EMTC_WS/build" && ctest --output-on-failure -j "$JOBS" -E '^_ctest_' >"$LANE/catkin_ctest.log" 2>&1; echo $? >"$LANE/catkin_ctest.rc") &
CATKIN_CTEST_PID=$!
# The fuzzers (clang, ASan + UBSan), 15 s each.
(lowest; "$HERE/fuzz.sh" 15 >"$LANE/fuzz.log" 2>&1; echo $? >"$LANE/fuzz.rc") &
FUZZ_PID=$!
# The nodelets built under ThreadSanitizer (gcc), for the ROS lane to run once it is done.
(lowest; "$EMTC_ROOT/bench/tsan_node.sh" --build >"$LANE/tsan_node_build.log" 2>&1; echo $? >"$LANE/tsan_node_build.rc") &
TSAN_NODE_PID=$!
# A failure in the ROS lane exits at once: the compute lane's processes go with it, not on
# running (and holding the cores) after the command has failed.
descendants() { local c; for c in $(pgrep -P "$1" || true); do descendants "$c"; echo "$c"; done; }
stop_lanes() {
  local p
  for p in $SANITIZED_PID $CATKIN_CTEST_PID $FUZZ_PID $TSAN_NODE_PID; do kill $(descendants "$p") "$p" 2>/dev/null || true; done
}
trap stop_lanes EXIT
lane_result() {  # lane_result NAME PID: waits for it, prints its summary, fails on its failure
  wait "$2" || true
  local rc; rc=$(cat "$LANE/$1.rc" 2>/dev/null || echo 1)
  if [ "$rc" != 0 ]; then
    tail -80 "$LANE/$1.log"
    echo "== $1: FAILED"
    return 1
  fi
}

# ---- the ROS lane (foreground) ----------------------------------------------------------------
stage "ROS tests (rostests against a real roscore, one at a time; launch file checks)"
(cd "$EMTC_WS" && catkin_make run_tests -j"$JOBS" >"$EMTC_WS/run_tests.log" 2>&1) || { tail -50 "$EMTC_WS/run_tests.log"; exit 1; }
catkin_test_results "$EMTC_WS/build/test_results"
stage "roscore restart (the master killed -9 and restarted under a running correction node)"
"$EMTC_ROOT/test/ros/roscore_restart.sh"
stage "plain CMake: the installed package, consumed by find_package and add_subdirectory"
emtc_configure_package
for mode in find_package add_subdirectory; do
  cmake -DEMTC_SOURCE="$EMTC_ROOT" -DEMTC_BUILD="$EMTC_BUILD/plain_package" -DWORK="$EMTC_BUILD/plain_package/consumer_$mode" \
    -DMODE=$mode -P "$EMTC_ROOT/test/consumer/run.cmake" >"$EMTC_BUILD/plain_package/consumer_$mode.log" 2>&1 ||
    { tail -30 "$EMTC_BUILD/plain_package/consumer_$mode.log"; exit 1; }
done
stage "rosrun"
(
  emtc_source_ros
  rosrun emtc emtc_fit --help >/dev/null
  rosrun emtc emtc_fit "$EMTC_ROOT/data/cave_calibration.csv" -o "$EMTC_WS/rosrun_check.yaml" --length-unit ft >/dev/null
  rosrun emtc emtc_eval "$EMTC_WS/rosrun_check.yaml" "$EMTC_ROOT/data/cave_validation.csv" --json >/dev/null
  rospack plugins --attrib=plugin nodelet | grep -q "^emtc "
)
stage "ThreadSanitizer over the correction nodelet (a manager of 4 threads, ~reload every 0.5 s while 16 sensors stream, 1 minute)"
lane_result tsan_node_build $TSAN_NODE_PID || exit 1
"$EMTC_ROOT/bench/tsan_node.sh" --run 1

# ---- the compute lane's results ----------------------------------------------------------------
status=0
stage "fuzzers (ASan + UBSan; invariants, not only crashes)"
lane_result fuzz $FUZZ_PID || status=1
grep "^fuzz_" "$LANE/fuzz.log" || true
stage "tool, golden and metal-replay tests (catkin build): ctest"
lane_result catkin_ctest $CATKIN_CTEST_PID || status=1
grep -E "tests passed|Total Test time" "$LANE/catkin_ctest.log" || true
stage "the library's suites (sanitized: clang, ASan + UBSan, -O2): ctest"
lane_result sanitized $SANITIZED_PID || status=1
grep -E "tests passed|Total Test time" "$LANE/sanitized.log" || true
grep -E "^\[  PASSED  \]|^\[  FAILED  \]" "$LANE/sanitized.log" | tail -1 | sed 's/^/ThreadSanitizer, test_threads: /'
trap - EXIT  # (every lane has been waited for: their ids may be reused)
[ "$status" = 0 ] || exit 1
# Last, alone: beside the compute lane its latencies were 20-30 times those of an idle machine.
stage "soak, 2 minutes (16 sensors x 240 Hz, ~reload every 10 s: no drop, memory flat)"
EMTC_SOAK_NO_BUILD=1 "$EMTC_ROOT/bench/soak.sh" 2
stage "all emtc tests passed"
