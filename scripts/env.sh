# Sourced by the emtc scripts: a shell fit for building and running ROS 1 on Debian 12.
# Debian's ROS Python modules are invisible to a pyenv python3 that may come first on PATH.
export PATH=/usr/bin:/bin:$PATH
EMTC_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
EMTC_BUILD=${EMTC_BUILD:-$EMTC_ROOT/build}
export EMTC_ROOT EMTC_BUILD
JOBS=$(nproc 2>/dev/null || echo 2)

# Plain CMake build of the library, tools, tests and benchmarks into $EMTC_BUILD/plain.
emtc_build_plain() {
  cmake -S "$EMTC_ROOT" -B "$EMTC_BUILD/plain" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$EMTC_BUILD/plain" -j "$JOBS"
}

# A catkin workspace at $1 whose src/emtc mirrors the checkout by symlinks, leaving out build/
# (a link to the checkout itself would contain the workspace: rospack's crawl would loop).
emtc_link_package() {
  local pkg=$1/src/emtc entry
  rm -rf "$pkg"
  mkdir -p "$pkg"
  for entry in "$EMTC_ROOT"/* "$EMTC_ROOT"/.ci; do
    [ "$(basename "$entry")" = build ] && continue
    ln -s "$entry" "$pkg/$(basename "$entry")"
  done
}

# The catkin workspace in $EMTC_BUILD/catkin_ws, built (Release): the nodes and tools, and with
# `tests` also every test and the benchmarks (the demo needs neither). With `ci`, what
# run_tests.sh runs there: the same without the library's suites, which it runs sanitized
# (emtc_build_sanitized), keeping the metal replay (minutes at -O3) and the header check.
emtc_build_catkin() {
  local what=${1:-nodes} tests=OFF library_tests=ON
  [ "$what" = tests ] && tests=ON
  [ "$what" = ci ] && tests=ON && library_tests=OFF
  EMTC_WS=$EMTC_BUILD/catkin_ws
  emtc_link_package "$EMTC_WS"
  (cd "$EMTC_WS" && catkin_make -DCMAKE_BUILD_TYPE=Release -DEMTC_BUILD_TESTS=$tests -DEMTC_BUILD_BENCHMARKS=$tests \
    -DEMTC_BUILD_LIBRARY_TESTS=$library_tests -j"$JOBS" >"$EMTC_WS/build.log" 2>&1) || { tail -40 "$EMTC_WS/build.log"; return 1; }
}

# The library's GoogleTest suites (no tools, nodes or benchmarks) built by clang under
# AddressSanitizer and UndefinedBehaviorSanitizer at -O2, in $EMTC_BUILD/sanitized: a plain CMake
# build, since the suites need no ROS. Without NDEBUG: Eigen's own assertions are on (index
# bounds, size mismatches, an uninitialised decomposition used), at little cost (842 s of tests
# against 795 s with NDEBUG, summed over the suites). Four of UBSan's checks are
# left out, measured on the 60-s self-calibration replay (Release 11.3 s; ASan alone 17.5 s;
# ASan + all of UBSan 175 s and twice the compile time; ASan + UBSan without these four 19.3 s):
#   - alignment and null (each one doubles the time beside ASan): x86-64 loads misaligned
#     scalars, and a misaligned vector load of Eigen's or a null dereference faults, which ASan
#     reports with its stack;
#   - object-size: ASan's redzones find the same overruns, exactly;
#   - pointer-overflow (arithmetic wrapping the address space; 1.8x): a wild pointer is reported
#     by ASan where it is dereferenced.
# The rest of UBSan stays: signed overflow, shifts, division by zero, float-to-int overflow,
# bool and enum values, array bounds, vptr, nonnull arguments, return and unreachable.
emtc_build_sanitized() {
  local out=$EMTC_BUILD/sanitized
  mkdir -p "$out"
  (cmake -S "$EMTC_ROOT" -B "$out" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Sanitize \
    -DCMAKE_CXX_FLAGS_SANITIZE="-O2 -gline-tables-only" -DEMTC_SANITIZE=address,undefined \
    -DEMTC_NO_SANITIZE=alignment,null,object-size,pointer-overflow -DEMTC_TEST_PCH=ON \
    -DEMTC_BUILD_TOOLS=OFF -DEMTC_BUILD_BENCHMARKS=OFF -DEMTC_BUILD_TESTS=ON &&
    cmake --build "$out" -j "$JOBS") >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; return 1; }
}

# The threads test (test/threads: model selection on parallelFor's threads, two at once, and the
# self-calibrator fed, collected, refitted and read on threads of its own) built by clang under
# ThreadSanitizer in $EMTC_BUILD/tsan (Eigen's assertions on, as above), and run: any report
# fails it (TSan's exit code 66).
emtc_build_tsan() {
  local out=$EMTC_BUILD/tsan
  mkdir -p "$out"
  (cmake -S "$EMTC_ROOT" -B "$out" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Tsan \
    -DCMAKE_CXX_FLAGS_TSAN="-O2 -gline-tables-only" -DEMTC_SANITIZE=thread \
    -DEMTC_BUILD_TOOLS=OFF -DEMTC_BUILD_BENCHMARKS=OFF -DEMTC_BUILD_TESTS=ON &&
    cmake --build "$out" -j "$JOBS" --target test_threads) >"$out/build.log" 2>&1 || { tail -40 "$out/build.log"; return 1; }
}
emtc_run_tsan() {
  (cd "$EMTC_ROOT/test" && TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" "$EMTC_BUILD/tsan/test/test_threads")
}

# The plain CMake configuration a C++ engine consumes, header-only (no tools, tests or
# benchmarks: the catkin build has built and run those), in $EMTC_BUILD/plain_package.
emtc_configure_package() {
  cmake -S "$EMTC_ROOT" -B "$EMTC_BUILD/plain_package" -DCMAKE_BUILD_TYPE=Release -DEMTC_BUILD_TOOLS=OFF -DEMTC_BUILD_TESTS=OFF \
    -DEMTC_BUILD_BENCHMARKS=OFF >/dev/null
}

# A shell that can run the workspace's ROS programs (trap 3 of the Debian notes: Debian's own
# packages live in /usr/share and must stay on ROS_PACKAGE_PATH after sourcing the workspace).
emtc_source_ros() {
  set +u
  source "$EMTC_WS/devel/setup.bash"
  set -u
  export ROS_PACKAGE_PATH=$ROS_PACKAGE_PATH:/usr/share
}

# For a script that runs its own ROS master (not a rostest): ROS_MASTER_URI on 127.0.0.1:PORT,
# logs and ROS_HOME in a fresh $WORK, and at exit every pid in $PIDS killed, the master too, and
# $WORK removed. emtc_wait_master waits (up to 20 s) until that master answers.
emtc_private_master() {
  EMTC_MASTER_PORT=$1
  export ROS_MASTER_URI=http://127.0.0.1:$EMTC_MASTER_PORT ROS_IP=127.0.0.1
  WORK=$(mktemp -d)
  export ROS_LOG_DIR=$WORK/log ROS_HOME=$WORK
  PIDS=()
  trap emtc_private_master_cleanup EXIT
}
emtc_private_master_cleanup() {
  disown -a 2>/dev/null || true  # (no "Killed" notices for the jobs ended here)
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  pkill -9 -f "rosmaster --core -p $EMTC_MASTER_PORT" 2>/dev/null || true
  # roscore killed with -9 leaves its rosout behind: known by its log, which is under $WORK.
  pkill -9 -f "rosout __name:=rosout __log:=$WORK/" 2>/dev/null || true
  rm -rf "$WORK"
}
emtc_wait_master() {
  for _ in $(seq 100); do rosparam get /run_id >/dev/null 2>&1 && return 0; sleep 0.2; done
  return 1
}
