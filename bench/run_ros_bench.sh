#!/usr/bin/env bash
# The node benchmark (not a test): builds the catkin workspace, then runs bench/ros_bench.launch.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"
emtc_build_catkin
emtc_source_ros
# The benchmark ends the launch when it is done (required="true"); only its report is shown.
roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" 2>&1 |
  grep -E "^(emtc node benchmark|path |topic_tools relay|emtc CorrectionNodelet|added by emtc|rate sweep|  (topic_tools|emtc)|highest rate)" || true
