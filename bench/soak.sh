#!/usr/bin/env bash
# The soak (not a test): bench/soak.sh [MINUTES] (default 30) drives 16 sensors x 240 Hz through
# the correction nodelet in a manager, calls its ~reload every 10 s, and prints per minute the
# latency p50/p99, the transforms dropped and the manager's resident memory; exits 1 on any drop
# or failed reload. Builds the catkin workspace's nodes unless EMTC_SOAK_NO_BUILD=1 (run_tests.sh
# runs a 2-minute soak on the workspace it built).
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
# bench/soak.sh abuse [SECONDS] (default 60): bad sensor transforms of every kind instead; nothing
# invalid may come out, the good readings must, and memory must stay flat.
MODE=soak
if [ "${1:-}" = abuse ]; then MODE=abuse; shift; fi
MINUTES=${1:-30}
[ "$MODE" = abuse ] && SECS=${1:-60}
source "$HERE/env.sh"
if [ "${EMTC_SOAK_NO_BUILD:-0}" != 1 ]; then
  "$HERE/install_deps.sh"
  emtc_build_catkin nodes
fi
EMTC_WS=$EMTC_BUILD/catkin_ws
emtc_source_ros
LOG=$(mktemp)
if [ "$MODE" = abuse ]; then
  roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" abuse_seconds:="$SECS" >"$LOG" 2>&1 || true
  grep -aE "^(emtc abuse| +s +messages| +[0-9]+ +[0-9]+ +[0-9]+ |abuse:)" "$LOG" || { tail -30 "$LOG"; exit 1; }
  grep -aqE "^abuse: .* [1-9][0-9]* corrected sensor transforms out, 0 of them invalid" "$LOG"
  exit
fi
# The benchmark node ends the launch (required="true"); the report carries the verdict.
roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" soak_minutes:="$MINUTES" >"$LOG" 2>&1 || true
grep -aE "^(emtc soak|minute| +[0-9]+ +[0-9.]+ |soak:)" "$LOG" || { tail -30 "$LOG"; exit 1; }
# The node's exit status does not survive roslaunch: the verdict is read from the report.
grep -aqE "^soak: 0 transforms dropped in all; [0-9]+ reloads \(0 failed\); .* \(\+?-?[0-9]{1,3} kB\)$" "$LOG"
