#!/usr/bin/env bash
# The node benchmark (not a test): builds the catkin workspace, then runs bench/ros_bench.launch.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"
emtc_build_catkin nodes
emtc_source_ros
# The benchmark ends the launch when it is done (required="true"); only its report is shown.
if [ "${1:-}" = refit ]; then
  # The correction nodelet while the self-calibration refits beside it: a 300-station table of
  # the random-orientation scene (the true poses as the reference, X = Y = identity) to refit from.
  WORK=/tmp/emtc_ros_bench
  rm -rf "$WORK" && mkdir -p "$WORK"
  "$EMTC_WS/devel/lib/emtc/emtc_simulate" random-orientation --stations 300 -o "$WORK" >/dev/null
  roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" refit:=true table:="$WORK/random-orientation_calibration.csv" work:="$WORK" 2>&1 |
    grep -E "^(  run |emtc CorrectionNodelet with|  latency|  highest rate|  /bench)" || true
  exit 0
fi
if [ "${1:-}" = compare ]; then
  # The node beside a minimal C++ relay (bench/tf_relay.cpp), A B A B; with the order-3 CAVE
  # calibration and with the default (--model auto) calibration of a simulated dense table (1331
  # stations asked, 1277 kept in the tracker's range).
  WORK=/tmp/emtc_ros_bench
  rm -rf "$WORK" && mkdir -p "$WORK"
  # (--stations sizes only the dense scenario: `cave --stations 1331` was the CAVE's own 88.)
  "$EMTC_WS/devel/lib/emtc/emtc_simulate" dense --stations 1331 -o "$WORK" >/dev/null
  /usr/bin/time -f "emtc_fit --model auto on the dense table: %e s" "$EMTC_WS/devel/lib/emtc/emtc_fit" "$WORK/dense_calibration.csv" \
    -o "$WORK/auto1331.yaml" 2>&1 | grep -E "^(chose|compiled|not compiled|emtc_fit --model)" || true
  roslaunch --screen "$EMTC_ROOT/bench/ros_compare.launch" rounds:="${2:-5}" auto_calibration:="$WORK/auto1331.yaml" 2>&1 |
    grep -E "^(emtc node beside|  round|medians|  emtc)" || true
  exit 0
fi
roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" 2>&1 |
  grep -E "^(emtc node benchmark|path |topic_tools relay|emtc CorrectionNodelet|added by emtc|rate sweep|  (topic_tools|emtc)|highest rate)" || true
