#!/usr/bin/env bash
# emtc's test command (the README's, and the only thing .ci/run calls): installs what is missing,
# builds with plain CMake and runs every test with ctest, then builds the same package with
# catkin and runs its tests there, and checks that `rosrun emtc emtc_fit` works.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"

echo "== plain CMake: build and ctest"
emtc_build_plain
(cd "$EMTC_BUILD/plain" && ctest --output-on-failure -j "$JOBS")

echo "== catkin: build, run_tests, rosrun"
WS=$EMTC_BUILD/catkin_ws
emtc_link_package "$WS"
(cd "$WS" && catkin_make -DCMAKE_BUILD_TYPE=Release -DEMTC_BUILD_BENCHMARKS=OFF -j"$JOBS" >/dev/null)
(cd "$WS" && catkin_make run_tests -j"$JOBS" >"$WS/run_tests.log" 2>&1) || { tail -50 "$WS/run_tests.log"; exit 1; }
catkin_test_results "$WS/build/test_results"
(
  set +u
  source "$WS/devel/setup.bash"
  export ROS_PACKAGE_PATH=$ROS_PACKAGE_PATH:/usr/share
  rosrun emtc emtc_fit --help >/dev/null
  rosrun emtc emtc_fit "$EMTC_ROOT/data/cave_calibration.csv" -o "$WS/rosrun_check.yaml" --length-unit ft >/dev/null
  rosrun emtc emtc_eval "$WS/rosrun_check.yaml" "$EMTC_ROOT/data/cave_validation.csv" --json >/dev/null
)
echo "== all emtc tests passed"
