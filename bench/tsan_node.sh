#!/usr/bin/env bash
# ThreadSanitizer over the correction nodelet (issue 13; the test command runs it for a minute):
# bench/tsan_node.sh [--build | --run] [MINUTES]
# (default 1) builds the nodelets with -fsanitize=thread into $EMTC_BUILD/tsan_ws, runs the soak
# (16 sensors x 240 Hz) with the manager's runtime preloaded, 4 worker threads and ~reload every
# 0.5 s while transforms stream, and counts ThreadSanitizer's reports (exit 1 on any with emtc code in
# its stacks). roscpp,
# boost and the nodelet manager are Debian's, not instrumented: their locks are seen (pthread is
# intercepted), their inlined atomics are not, so reports inside them are suppressed
# (bench/tsan.supp names each; none is emtc's).
# `--build` only builds, `--run` only runs what was built (the test command builds in its compute
# lane and runs in its ROS lane).
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
MODE=all
case "${1:-}" in --build | --run) MODE=${1#--}; shift ;; esac
MINUTES=${1:-1}
source "$HERE/env.sh"
EMTC_WS=$EMTC_BUILD/tsan_ws
if [ "$MODE" != run ]; then
  "$HERE/install_deps.sh"
  emtc_link_package "$EMTC_WS"
  echo "tsan: building the nodelets and the benchmark with -fsanitize=thread in $EMTC_WS"
  # -O1 -g1 (line tables): the stacks TSan reports name file and line, at 3.5 core-minutes of
  # compiling against 6.6 at -O2 -g.
  (cd "$EMTC_WS" && catkin_make -DCMAKE_BUILD_TYPE=TsanNode -DCMAKE_CXX_FLAGS_TSANNODE="-O1 -g1" -DCMAKE_CXX_FLAGS="-fsanitize=thread" -DEMTC_BUILD_TESTS=OFF \
    -DEMTC_BUILD_BENCHMARKS=ON -j"$JOBS" emtc_nodelets emtc_ros_bench >"$EMTC_WS/build.log" 2>&1) || { tail -40 "$EMTC_WS/build.log"; exit 1; }
  [ "$MODE" = build ] && exit 0
fi
emtc_source_ros
TSAN_LIB=$(gcc -print-file-name=libtsan.so)
LOG=$(mktemp)
REPORTS=$(mktemp -d)
# Reports go to files (log_path), one per process, so that none is lost in roslaunch's screen.
roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" soak_minutes:="$MINUTES" reload_period:=0.5 manager_threads:=4 \
  manager_prefix:="env LD_PRELOAD=$TSAN_LIB TSAN_OPTIONS=halt_on_error=0:report_signal_unsafe=0:suppressions=$EMTC_ROOT/bench/tsan.supp:log_path=$REPORTS/tsan" >"$LOG" 2>&1 || true
grep -aE "^(emtc soak|soak:)" "$LOG" || { tail -30 "$LOG"; exit 1; }
# A report with an emtc frame in a stack of the racing accesses (or the locks taken) is emtc's to
# answer for. One whose emtc frames are only where an object was made (the mutex of a
# subscription emtc created, a message it allocated, a thread it started) while roscpp's own
# threads race on it (destroying its subscription queues while its poll thread lets go of them,
# say) is Debian's, and counted apart.
read -r ours theirs < <(cat "$REPORTS"/tsan* 2>/dev/null |
  awk 'BEGIN { RS = "==================" }
       /WARNING: ThreadSanitizer/ {
         n = split($0, line, "\n"); origin = 0; mine = 0
         for (i = 1; i <= n; i++) {
           if (line[i] ~ /^  [^ #]/) origin = line[i] ~ /(created at|allocated by|created by)/
           else if (line[i] ~ /^    #[0-9]/ && !origin && line[i] ~ /libemtc/) mine = 1
         }
         if (mine) o++; else t++
       }
       END { print o + 0, t + 0 }')
echo "tsan: $ours ThreadSanitizer reports with emtc code racing, $theirs between Debian's libraries only (report files in $REPORTS)"
[ "$ours" = 0 ]
