#!/usr/bin/env bash
# Installs what the build needs (Debian 12 packages, when missing), builds endoddc and runs every test,
# twice: against Debian's libtorch (1.13, CPU), and against the libtorch a GPU robot runs, PyPI's
# torch==2.9.1 (a CUDA build: the CUDA code paths compile and link; the *_CUDA tests skip without a
# device), so neither build can break unseen.
# The second leg is scripts/check_workspace.sh --pypi-torch: the package built with catkin_make in a
# fresh catkin workspace (a temporary folder) against the wheel's libtorch, every test run in that
# build, then catkin_make install and the checks of the install space; one build is both tested
# and installed.
#   scripts/run_tests.sh            build/ (ENDODDC_BUILD_DIR) and the wheel's venv in
#                                   build-pypi-torch/venv (ENDODDC_PYPI_BUILD_DIR);
#                                   ENDODDC_PYPI_TORCH=0 checks the workspace with Debian's libtorch
#                                   instead (tests off: the first leg ran them),
#                                   ENDODDC_WORKSPACE_CHECK=0 skips the second leg
# Extra CMake arguments may be passed in ENDODDC_CMAKE_ARGS (e.g. -DTorch_DIR=... for another libtorch).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"
# shellcheck source=scripts/build_jobs.sh
source "$root/scripts/build_jobs.sh"
jobs="$(endoddc_build_jobs)"

# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
endoddc_install_deps

# A pyenv or virtualenv Python first on PATH lacks catkin_pkg; the system one has it.
export PATH="/usr/bin:$PATH"
export ROS_HOME="$build/ros_home"
mkdir -p "$ROS_HOME"

# Debian's pluginlib (pulled in by nodelet) runs ament's Python helpers: they need the system Python.
started=$(date +%s)
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DPython3_EXECUTABLE=/usr/bin/python3 ${ENDODDC_CMAKE_ARGS:-}
cmake --build "$build" -j "$jobs" --target all tests
echo "endoddc: Debian's libtorch: built in $(( $(date +%s) - started )) s"

# Each test binary is one CTest entry; libtorch's thread pool is kept small on small machines.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
started=$(date +%s)
ctest --test-dir "$build" --output-on-failure --timeout 1800 -j 1
echo "endoddc: Debian's libtorch: tests passed in $(( $(date +%s) - started )) s"

[ "${ENDODDC_WORKSPACE_CHECK:-1}" = 0 ] && exit 0
if [ "${ENDODDC_PYPI_TORCH:-1}" = 0 ]; then
  exec bash "$root/scripts/check_workspace.sh"
fi
started=$(date +%s)
bash "$root/scripts/check_workspace.sh" --pypi-torch "${ENDODDC_PYPI_BUILD_DIR:-$root/build-pypi-torch}/venv"
echo "endoddc: PyPI's torch, in a catkin workspace: built, tests passed and installed in $(( $(date +%s) - started )) s"
