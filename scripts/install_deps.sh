#!/usr/bin/env bash
# Installs the Debian 12 packages Underfoot needs to build, test and run (nothing else is fetched).
set -euo pipefail
packages=(
  cmake ninja-build g++ pkg-config ccache
  clang clang-14 libclang-rt-14-dev clang-format-14
  libgtest-dev libgmock-dev libbenchmark-dev
  libfmt-dev nlohmann-json3-dev libtomlplusplus-dev libcli11-dev libkissfft-dev libeigen3-dev libsvm-dev libxgboost-dev
  python3 python3-numpy python3-scipy python3-sklearn python3-xgboost python3-websocket python3-pil
  python3-dev pybind11-dev python3-pytest python3-matplotlib python3-dask python3-distributed
  socat chromium
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib binutils-arm-none-eabi
  qemu-system-arm valgrind
  # ROS 1 (docs/ros.md): bags as recordings, `underfoot ros`, and the tools its test runs
  # (roscore, rosbag play, rospy).
  ros-core libroscpp-dev librosbag-dev libtopic-tools-dev libsensor-msgs-dev libgeometry-msgs-dev libstd-msgs-dev
  ros-std-msgs python3-gencpp python3-genmsg python3-rosbag python3-rospy python3-sensor-msgs python3-geometry-msgs
  python3-std-msgs
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} Debian packages present"
  exit 0
fi
echo "install_deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
