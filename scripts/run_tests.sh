#!/usr/bin/env bash
# emtc's test command (the README's, and the only thing .ci/run calls): installs what is missing,
# builds with plain CMake and runs every library, tool and golden test with ctest, then builds the
# same package with catkin and runs the ROS tests there (rostests against a real roscore, launch
# file checks), and checks that `rosrun emtc ...` works.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"

echo "== plain CMake: build and ctest"
emtc_build_plain
(cd "$EMTC_BUILD/plain" && ctest --output-on-failure -j "$JOBS")

echo "== catkin: build, run_tests (rostests, launch checks), rosrun"
emtc_build_catkin
(cd "$EMTC_WS" && catkin_make run_tests -j"$JOBS" >"$EMTC_WS/run_tests.log" 2>&1) || { tail -50 "$EMTC_WS/run_tests.log"; exit 1; }
catkin_test_results "$EMTC_WS/build/test_results"
(
  emtc_source_ros
  rosrun emtc emtc_fit --help >/dev/null
  rosrun emtc emtc_fit "$EMTC_ROOT/data/cave_calibration.csv" -o "$EMTC_WS/rosrun_check.yaml" --length-unit ft >/dev/null
  rosrun emtc emtc_eval "$EMTC_WS/rosrun_check.yaml" "$EMTC_ROOT/data/cave_validation.csv" --json >/dev/null
  rospack plugins --attrib=plugin nodelet | grep -q "^emtc "
)
echo "== all emtc tests passed"
