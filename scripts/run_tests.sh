#!/usr/bin/env bash
# Installs what the build needs (Debian 12 packages, when missing), builds endoddc and runs every test.
#   scripts/run_tests.sh            build folder: build/ (override with ENDODDC_BUILD_DIR)
# Extra CMake arguments may be passed in ENDODDC_CMAKE_ARGS (e.g. -DTorch_DIR=... for another libtorch).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"
jobs="${ENDODDC_JOBS:-$(nproc)}"

# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
endoddc_install_deps

# A pyenv or virtualenv Python first on PATH lacks catkin_pkg; the system one has it.
export PATH="/usr/bin:$PATH"
export ROS_HOME="$build/ros_home"
mkdir -p "$ROS_HOME"

# Debian's pluginlib (pulled in by nodelet) runs ament's Python helpers: they need the system Python.
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DPython3_EXECUTABLE=/usr/bin/python3 ${ENDODDC_CMAKE_ARGS:-}
cmake --build "$build" -j "$jobs"

# Each test binary is one CTest entry; libtorch's thread pool is kept small on small machines.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
ctest --test-dir "$build" --output-on-failure --timeout 1800 -j 1
