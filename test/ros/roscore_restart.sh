#!/usr/bin/env bash
# The ROS master killed (-9) and restarted under a running correction node (issue 13, item 8).
# roscpp registers topics and services with the master once; the node notices the restart and
# registers them again, so that (a) it keeps correcting over the connections it had, (b) a node
# started after the restart finds its corrected tf, (c) a tracker driver restarted after the
# master reaches it, and (d) its ~reload answers. Exits 1 on the first check that fails.
# Run by scripts/run_tests.sh on the catkin workspace it built: test/ros/roscore_restart.sh
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../../scripts" && pwd)
source "$HERE/env.sh"
EMTC_WS=$EMTC_BUILD/catkin_ws
emtc_source_ros
PORT=${EMTC_RESTART_PORT:-11497}
emtc_private_master "$PORT"
fail() {
  echo "roscore restart: FAILED: $*"
  for f in "$WORK"/*.out; do echo "--- $f"; tail -15 "$f"; done
  exit 1
}

start_master() {
  roscore -p "$PORT" >"$WORK/roscore.out" 2>&1 &
  MASTER=$!
  PIDS+=("$MASTER")
  emtc_wait_master || fail "roscore did not start on port $PORT"
}
kill_master() {
  kill -9 "$MASTER"
  pkill -9 -f "rosmaster --core -p $PORT" || true
  pkill -9 -f "rosout __name:=rosout" || true
  while rosparam get /run_id >/dev/null 2>&1; do sleep 0.1; done
}
start_tracker() {
  rosrun emtc simulated_tracker __name:=simulated_tracker tf:=tf_raw >"$WORK/tracker_$1.out" 2>&1 &
  TRACKER=$!
  PIDS+=("$TRACKER")
}
# One corrected transform of sensor_1 on /tf, read by a subscriber started now (rostopic).
corrected_arrives() {
  timeout 20 rostopic echo -n 1 /tf 2>/dev/null | grep -q "child_frame_id: \"sensor_"
}

start_master
rosparam set /emtc_correction/calibration "$EMTC_ROOT/data/cave_order3.yaml"
rosparam set /emtc_correction/tracker_frame tracker
rosparam set /emtc_correction/sensors '[sensor_1, sensor_2]'
rosrun emtc correction_node __name:=emtc_correction >"$WORK/node.out" 2>&1 &
NODE=$!
PIDS+=("$NODE")
start_tracker 1
corrected_arrives || fail "no corrected tf before the restart"
echo "roscore restart: corrected tf flows"

# A subscriber from before the restart keeps receiving while the master is gone and after.
timeout 60 rostopic hz /tf >"$WORK/hz.out" 2>&1 &
HZ=$!
PIDS+=("$HZ")
sleep 4
kill_master
echo "roscore restart: master killed (-9)"
sleep 4
kill -0 "$NODE" 2>/dev/null || fail "the correction node exited when the master died"
start_master
echo "roscore restart: master restarted"
sleep 3  # the node looks once a second
kill -0 "$NODE" 2>/dev/null || fail "the correction node exited after the restart"
grep -q "registering this process's topics and services" "$WORK/node.out" || fail "the node did not see the restart"
# (b): a subscriber that only the new master knows of.
corrected_arrives || fail "a subscriber started after the restart receives no corrected tf"
echo "roscore restart: a new subscriber receives corrected tf"
# (a): the subscriber from before: rates printed after the master died.
sleep 2
kill "$HZ" 2>/dev/null || true
rates=$(grep -c "average rate" "$WORK/hz.out" || true)
[ "$rates" -ge 8 ] || fail "the subscriber from before the restart saw $rates rate reports (expected >= 8 over ~13 s)"
echo "roscore restart: the subscriber from before kept receiving ($rates rate reports)"
# (c): the tracker driver restarted after the master: the node's subscription must be known.
kill -9 "$TRACKER"
sleep 1
start_tracker 2
corrected_arrives || fail "no corrected tf from a tracker driver started after the restart"
echo "roscore restart: a tracker driver started after the restart is corrected"
# (d): the services are registered again.
reload=$(timeout 20 rosservice call /emtc_correction/reload 2>&1 || true)
grep -q "success: True" <<<"$reload" || fail "~reload does not answer after the restart: $reload"
echo "roscore restart: ~reload answers"
echo "roscore restart: passed"
