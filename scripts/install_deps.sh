#!/usr/bin/env bash
# Installs, from Debian 12's own archive, the packages emtc needs to build, test and run.
# Only what is missing is installed; a machine that has everything is left alone (no network).
set -euo pipefail

PACKAGES=(
  cmake g++ make pkg-config
  libeigen3-dev libyaml-cpp-dev libgtest-dev libbenchmark-dev libcli11-dev
  python3-numpy python3-matplotlib python3-yaml
  # ROS 1 as Debian 12 packages it (see README): catkin, roscpp, nodelet, tf2, rostest, roslaunch
  catkin rosbash rospack-tools python3-catkin-pkg ros-core-dev
  libnodeletlib-dev libnodelet-dev libnodeletlib-tools pluginlib-dev
  libtf2-ros-dev libtf2-msgs-dev libgeometry-msgs-dev libstd-srvs-dev libdiagnostic-updater-dev
  librosbag-storage-dev libtf2-dev libvisualization-msgs-dev libstd-msgs-dev
  python3-rostest python3-rosmaster python3-roslaunch tf2-tools liburdfdom-dev topic-tools
  # rosservice call of ~reload, ~refit, ~reset (std_srvs/Trigger) from the shell
  python3-std-srvs
  # the fuzzers (scripts/fuzz.sh) and the sanitized suites: clang with libFuzzer and the sanitizers' runtimes
  # (llvm-symbolizer, for their reports, comes with clang)
  clang libclang-rt-14-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "emtc: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
