#!/usr/bin/env bash
# Debian 12 packages endoddc builds against (DESIGN.md §1). Sourced by the other scripts.

ENDODDC_APT_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libtorch-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev libhdf5-dev libgtest-dev libcli11-dev
  ros-base-dev catkin libnodelet-dev libcv-bridge-dev libimage-transport-dev libmessage-filters-dev
  libtf2-ros-dev libtf2-sensor-msgs-dev libpcl-conversions-dev libpcl-dev libdiagnostic-updater-dev
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure librosbag-dev python3-rostest
  libgloo-dev libnodeletlib-tools libdepth-image-proc-dev python3-torch python3-rosbag python3-roslaunch
)

endoddc_install_deps() {
  local missing=()
  local pkg
  for pkg in "${ENDODDC_APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "endoddc: installing ${#missing[@]} missing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}
