#!/usr/bin/env bash
# Installs what the build needs (Debian 12 packages, when missing), builds endoddc and runs every test,
# twice: against Debian's libtorch (1.13, CPU), and against the libtorch a GPU robot runs, PyPI's
# torch==2.9.1 (a CUDA build: the CUDA code paths compile and link; the *_CUDA tests skip without a
# device), so neither build can break unseen.
# Between the two, scripts/check_workspace.sh builds and installs the package in a fresh catkin
# workspace and runs it from the install space.
#   scripts/run_tests.sh            build folders: build/ and build-pypi-torch/ (ENDODDC_BUILD_DIR,
#                                   ENDODDC_PYPI_BUILD_DIR); ENDODDC_PYPI_TORCH=0 skips the second,
#                                   ENDODDC_WORKSPACE_CHECK=0 the workspace check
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
cmake --build "$build" -j "$jobs" --target all tests

# Each test binary is one CTest entry; libtorch's thread pool is kept small on small machines.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
started=$(date +%s)
ctest --test-dir "$build" --output-on-failure --timeout 1800 -j 1
echo "endoddc: Debian's libtorch: tests passed in $(( $(date +%s) - started )) s"

if [ "${ENDODDC_WORKSPACE_CHECK:-1}" != 0 ]; then
  bash "$root/scripts/check_workspace.sh"
fi

[ "${ENDODDC_PYPI_TORCH:-1}" = 0 ] && exit 0
started=$(date +%s)
pypi_build="${ENDODDC_PYPI_BUILD_DIR:-$root/build-pypi-torch}"
# shellcheck source=scripts/pypi_torch.sh
source "$root/scripts/pypi_torch.sh"
torch_dir="$(endoddc_pypi_torch "$pypi_build/venv")"
link_flags="$(endoddc_pypi_torch_link_flags)"
export ROS_HOME="$pypi_build/ros_home"
mkdir -p "$ROS_HOME"
cmake -S "$root" -B "$pypi_build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DPython3_EXECUTABLE=/usr/bin/python3 -DTorch_DIR="$torch_dir/share/cmake/Torch" \
  -DCMAKE_EXE_LINKER_FLAGS="$link_flags" -DCMAKE_SHARED_LINKER_FLAGS="$link_flags" ${ENDODDC_CMAKE_ARGS:-}
cmake --build "$pypi_build" -j "$jobs" --target all tests
ctest --test-dir "$pypi_build" --output-on-failure --timeout 1800 -j 1
echo "endoddc: PyPI's torch==$ENDODDC_TORCH_VERSION: built and tests passed in $(( $(date +%s) - started )) s"
