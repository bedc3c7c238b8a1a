#!/usr/bin/env bash
# Start-up time (not a test): bench/startup.sh [RUNS] (default 5) starts correction_node with each
# bundled calibration (data/*.yaml) against a simulated tracker already streaming at 240 Hz, and
# reports, per calibration, the median time from just before the process is started to the first
# corrected transform it publishes (its own log line, wall clock): process start, reading the
# calibration, connecting to the master and the tracker, and the first message (<= 4.2 ms at 240 Hz).
# Builds the catkin workspace's nodes unless EMTC_SOAK_NO_BUILD=1.
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
RUNS=${1:-5}
source "$HERE/env.sh"
if [ "${EMTC_SOAK_NO_BUILD:-0}" != 1 ]; then
  "$HERE/install_deps.sh"
  emtc_build_catkin nodes
fi
EMTC_WS=$EMTC_BUILD/catkin_ws
emtc_source_ros
PORT=${EMTC_STARTUP_PORT:-11498}
emtc_private_master "$PORT"
roscore -p "$PORT" >"$WORK/roscore.out" 2>&1 &
PIDS+=($!)
emtc_wait_master || { echo "startup: roscore did not start on port $PORT"; exit 1; }
rosrun emtc simulated_tracker __name:=simulated_tracker tf:=tf_raw >"$WORK/tracker.out" 2>&1 &
PIDS+=($!)
sleep 2
printf "%-28s %8s %10s %10s %10s\n" calibration model "median ms" "min ms" "max ms"
for cal in "$EMTC_ROOT"/data/*.yaml; do
  model=$(sed -n 's/^model: //p' "$cal" | head -1)
  times=()
  for run in $(seq "$RUNS"); do
    rosparam delete /emtc_correction >/dev/null 2>&1 || true
    rosparam set /emtc_correction/calibration "$cal"
    rosparam set /emtc_correction/tracker_frame tracker
    rosparam set /emtc_correction/sensors '[sensor_1, sensor_2]'
    log=$WORK/node_$run.out
    t0=$(date +%s.%N)
    # The executable itself (rosrun adds its own package look-up, about 0.3 s here), line-buffered.
    stdbuf -oL "$EMTC_WS/devel/lib/emtc/correction_node" __name:=emtc_correction >"$log" 2>&1 &
    node=$!
    for _ in $(seq 300); do grep -q "first corrected transform published" "$log" && break; sleep 0.02; done
    t1=$(sed -n 's/.*first corrected transform published at wall time \([0-9.]*\) s.*/\1/p' "$log" | head -1)
    kill "$node" 2>/dev/null || true
    wait "$node" 2>/dev/null || true
    [ -n "$t1" ] || { echo "no corrected transform from $(basename "$cal") within 6 s"; tail -5 "$log"; exit 1; }
    times+=("$(/usr/bin/python3 -c "print(round(1000 * ($t1 - $t0), 1))")")
  done
  sorted=($(printf "%s\n" "${times[@]}" | sort -g))
  printf "%-28s %8s %10s %10s %10s\n" "$(basename "$cal")" "$model" "${sorted[$((RUNS / 2))]}" "${sorted[0]}" "${sorted[$((RUNS - 1))]}"
done
