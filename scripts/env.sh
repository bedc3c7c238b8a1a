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
