#!/usr/bin/env bash
# emtc's test command (the README's, and the only thing .ci/run calls): installs what is missing,
# builds twice, each configuration once: with catkin (gcc, Release: the tools, nodes, benchmarks
# and the tests that need them) and the library's GoogleTest suites under AddressSanitizer and
# UndefinedBehaviorSanitizer (clang, a plain CMake build); runs both builds' ctest tests side by
# side, then the ROS tests (rostests against a real roscore, launch file checks, a master
# restart), the fuzzers (briefly) and a 2-minute soak, then checks the plain CMake package a C++
# engine installs (find_package and add_subdirectory) and that `rosrun emtc ...` works.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"

echo "== catkin (gcc, Release): the tools, nodes and benchmarks, and the tests that need them"
emtc_build_catkin ci
echo "== sanitized (clang, ASan + UBSan, -O2): the library's suites"
emtc_build_sanitized
# The fuzzers (clang, ASan + UBSan), 15 s each, in the background at the lowest priority: they
# take the cores the tests leave idle (the rostests mostly wait), and are waited for below.
nice -n 19 "$HERE/fuzz.sh" 15 >"$EMTC_BUILD/fuzz.log" 2>&1 &
FUZZ_PID=$!
echo "== library suites (sanitized), tool, golden and metal-replay tests (catkin): ctest, side by side"
# Any sanitizer report fails its test (-fno-sanitize-recover); leaks are reported at exit.
export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1
(cd "$EMTC_WS/build" && ctest --output-on-failure -j "$JOBS" -E '^_ctest_' >"$EMTC_WS/ctest.log" 2>&1) &
CATKIN_CTEST_PID=$!
status=0
(cd "$EMTC_BUILD/sanitized" && ctest --output-on-failure -j "$JOBS") || status=1
wait "$CATKIN_CTEST_PID" || { cat "$EMTC_WS/ctest.log"; status=1; }
grep -E "tests passed|Total Test time" "$EMTC_WS/ctest.log"
[ "$status" = 0 ] || exit 1
unset ASAN_OPTIONS UBSAN_OPTIONS
echo "== ROS tests (rostests against a real roscore, one at a time; launch file checks)"
(cd "$EMTC_WS" && catkin_make run_tests -j"$JOBS" >"$EMTC_WS/run_tests.log" 2>&1) || { tail -50 "$EMTC_WS/run_tests.log"; exit 1; }
catkin_test_results "$EMTC_WS/build/test_results"
echo "== roscore restart (the master killed -9 and restarted under a running correction node)"
"$EMTC_ROOT/test/ros/roscore_restart.sh"
echo "== fuzzers (ASan + UBSan; invariants, not only crashes)"
wait "$FUZZ_PID" || { cat "$EMTC_BUILD/fuzz.log"; exit 1; }
grep "^fuzz_" "$EMTC_BUILD/fuzz.log"
echo "== soak, 2 minutes (16 sensors x 240 Hz, ~reload every 10 s: no drop, memory flat)"
EMTC_SOAK_NO_BUILD=1 "$EMTC_ROOT/bench/soak.sh" 2
echo "== plain CMake: the installed package, consumed by find_package and add_subdirectory"
emtc_configure_package
for mode in find_package add_subdirectory; do
  cmake -DEMTC_SOURCE="$EMTC_ROOT" -DEMTC_BUILD="$EMTC_BUILD/plain_package" -DWORK="$EMTC_BUILD/plain_package/consumer_$mode" \
    -DMODE=$mode -P "$EMTC_ROOT/test/consumer/run.cmake" >"$EMTC_BUILD/plain_package/consumer_$mode.log" 2>&1 ||
    { tail -30 "$EMTC_BUILD/plain_package/consumer_$mode.log"; exit 1; }
done
echo "== rosrun"
(
  emtc_source_ros
  rosrun emtc emtc_fit --help >/dev/null
  rosrun emtc emtc_fit "$EMTC_ROOT/data/cave_calibration.csv" -o "$EMTC_WS/rosrun_check.yaml" --length-unit ft >/dev/null
  rosrun emtc emtc_eval "$EMTC_WS/rosrun_check.yaml" "$EMTC_ROOT/data/cave_validation.csv" --json >/dev/null
  rospack plugins --attrib=plugin nodelet | grep -q "^emtc "
)
echo "== all emtc tests passed"
