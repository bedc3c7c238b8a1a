#!/usr/bin/env bash
# bench/replay/run.sh false_alarms|live_vs_offline|physics_scenes|relearn_bound [ARGS...]: compiles one harness
# (header-only emtc, -O2) into build/replay and runs it. Minutes per 520-s walk; not a test.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
name=$1
shift
mkdir -p "$ROOT/build/replay"
out=$ROOT/build/replay/$name
if [ ! -x "$out" ] || [ "$HERE/$name.cpp" -nt "$out" ] || [ -n "$(find "$ROOT/include" -newer "$out" -name '*.hpp' | head -1)" ]; then
  g++ -std=c++17 -O2 -DNDEBUG -I"$ROOT/include" -I/usr/include/eigen3 "$HERE/$name.cpp" -o "$out" -lpthread
fi
exec "$out" "$@"
