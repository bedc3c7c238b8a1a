#!/usr/bin/env bash
# ThreadSanitizer over the correction nodelet (not a test; issue 13): bench/tsan_node.sh [MINUTES]
# (default 1) builds the nodelets with -fsanitize=thread into $EMTC_BUILD/tsan_ws, runs the soak
# (16 sensors x 240 Hz) with the manager's runtime preloaded, 4 worker threads and ~reload every
# 0.5 s while transforms stream, and counts ThreadSanitizer's reports (exit 1 on any with emtc code in
# its stacks). roscpp,
# boost and the nodelet manager are Debian's, not instrumented: their locks are seen (pthread is
# intercepted), their inlined atomics are not, so reports inside them are suppressed
# (bench/tsan.supp names each; none is emtc's).
set -euo pipefail
HERE=$(cd "$(dirname "$0")/../scripts" && pwd)
MINUTES=${1:-1}
source "$HERE/env.sh"
"$HERE/install_deps.sh"
EMTC_WS=$EMTC_BUILD/tsan_ws
emtc_link_package "$EMTC_WS"
echo "tsan: building the nodelets and the benchmark with -fsanitize=thread in $EMTC_WS"
(cd "$EMTC_WS" && catkin_make -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS="-fsanitize=thread" -DEMTC_BUILD_TESTS=OFF \
  -DEMTC_BUILD_BENCHMARKS=ON -j"$JOBS" emtc_nodelets emtc_ros_bench >"$EMTC_WS/build.log" 2>&1) || { tail -40 "$EMTC_WS/build.log"; exit 1; }
emtc_source_ros
TSAN_LIB=$(gcc -print-file-name=libtsan.so)
LOG=$(mktemp)
REPORTS=$(mktemp -d)
# Reports go to files (log_path), one per process, so that none is lost in roslaunch's screen.
roslaunch --screen "$EMTC_ROOT/bench/ros_bench.launch" soak_minutes:="$MINUTES" reload_period:=0.5 manager_threads:=4 \
  manager_prefix:="env LD_PRELOAD=$TSAN_LIB TSAN_OPTIONS=halt_on_error=0:report_signal_unsafe=0:suppressions=$EMTC_ROOT/bench/tsan.supp:log_path=$REPORTS/tsan" >"$LOG" 2>&1 || true
grep -aE "^(emtc soak|soak:)" "$LOG" || { tail -30 "$LOG"; exit 1; }
# A report with an emtc frame in it is emtc's to answer for; one wholly inside Debian's libraries
# (roscpp destroying its own queues, say) is counted apart.
read -r ours theirs < <(cat "$REPORTS"/tsan* 2>/dev/null |
  awk 'BEGIN { RS = "==================" } /WARNING: ThreadSanitizer/ { if (/libemtc/) o++; else t++ } END { print o + 0, t + 0 }')
echo "tsan: $ours ThreadSanitizer reports with emtc code in them, $theirs wholly inside Debian's libraries (report files in $REPORTS)"
[ "$ours" = 0 ]
