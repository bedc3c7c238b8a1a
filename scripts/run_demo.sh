#!/usr/bin/env bash
# emtc's main job: fit the bundled CAVE calibration table, then run the simulated CAVE tracker
# through the correction nodelet (demo.launch) for about 15 s, printing raw and corrected error
# against the simulated truth every second, and a before/after summary at the end.
# `run_demo.sh self-calibration`: the self-calibration demo instead (launch/self_calibration_demo.launch).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"
MODE=${1:-main}
echo "== building (catkin workspace in $EMTC_BUILD/catkin_ws)"
emtc_build_catkin nodes
emtc_source_ros
if [ "$MODE" = self-calibration ]; then
  # Self-calibration while in use (launch/self_calibration_demo.launch): no calibration at the
  # start; stations, refits and swaps as they happen; raw and corrected error every second.
  SECONDS_TO_RUN=${EMTC_DEMO_SECONDS:-120}
  WORK=$EMTC_BUILD/self_calibration_demo
  rm -rf "$WORK"
  mkdir -p "$WORK"
  echo "== self-calibration from an optical reference, ${SECONDS_TO_RUN} s (table and calibration in $WORK)"
  timeout -s INT "$SECONDS_TO_RUN" roslaunch --screen emtc self_calibration_demo.launch work:="$WORK" 2>&1 |
    grep --line-buffered -E "^(t=|  raw|  corrected|emtc demo summary|  mean position)|candidate on|swapped in" || true
  exit 0
fi
if [ "$MODE" != main ]; then
  echo "usage: run_demo.sh [main|self-calibration]" >&2
  exit 2
fi
SECONDS_TO_RUN=${EMTC_DEMO_SECONDS:-15}
OUT=$EMTC_BUILD/demo
mkdir -p "$OUT"
echo "== fitting the calibration table"
# No --model and no --order: --model auto, every model chosen among by cross-validation.
rosrun emtc emtc_fit "$EMTC_ROOT/data/cave_calibration.csv" -o "$OUT/calibration.yaml" --length-unit ft
echo
echo "== the simulated tracker through the correction nodelet, ${SECONDS_TO_RUN} s"
# roslaunch starts its own roscore; SIGINT after the time is a clean shutdown, and the monitor
# prints its summary then. Only the monitor's lines are shown.
timeout -s INT "$SECONDS_TO_RUN" roslaunch --screen emtc demo.launch calibration:="$OUT/calibration.yaml" 2>&1 |
  grep -E "^(t=|  raw|  corrected|emtc demo summary|  mean position)" || true
