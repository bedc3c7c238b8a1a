#!/usr/bin/env bash
# emtc's main job: fit the bundled CAVE calibration table, then run the simulated CAVE tracker
# through the correction nodelet (demo.launch) for about 15 s, printing raw and corrected error
# against the simulated truth every second, and a before/after summary at the end.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"
SECONDS_TO_RUN=${EMTC_DEMO_SECONDS:-15}
echo "== building (catkin workspace in $EMTC_BUILD/catkin_ws)"
emtc_build_catkin
emtc_source_ros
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
