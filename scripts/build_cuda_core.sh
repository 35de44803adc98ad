#!/usr/bin/env bash
# Builds the ROS-free core, its tools and its tests against a CUDA libtorch: the one inside PyPI's
# torch wheel (scripts/pypi_torch.sh: torch==2.9.1 unless ENDODDC_TORCH_VERSION says otherwise),
# installed into a virtual environment (build-cuda/venv) unless ENDODDC_TORCH_DIR
# names a libtorch already here (a folder with share/cmake/Torch). On a machine without a GPU or
# the CUDA runtime this compile-checks and links the CUDA code paths (ENDODDC_WITH_CUDA); on a
# GPU machine the same build runs the *_CUDA tests and endoddc_bench --device cuda.
#   scripts/build_cuda_core.sh [cmake --build args...]     (build folder: ENDODDC_CUDA_BUILD_DIR or build-cuda)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_CUDA_BUILD_DIR:-$root/build-cuda}"
mkdir -p "$build"
# shellcheck source=scripts/build_jobs.sh
source "$root/scripts/build_jobs.sh"

# shellcheck source=scripts/pypi_torch.sh
source "$root/scripts/pypi_torch.sh"
torch_dir="${ENDODDC_TORCH_DIR:-}"
[ -n "$torch_dir" ] || torch_dir="$(endoddc_pypi_torch "$build/venv")"
cmake_dir="$torch_dir/share/cmake/Torch"
[ -f "$cmake_dir/TorchConfig.cmake" ] || { echo "no TorchConfig.cmake under $cmake_dir" >&2; exit 1; }

# ENDODDC_LINK_FLAGS and ENDODDC_CMAKE_ARGS come from scripts/gpu_bundle.sh --activate on a machine
# without the core's system libraries.
link_flags="${ENDODDC_LINK_FLAGS:-} $(endoddc_pypi_torch_link_flags)"
read -r -a extra_args <<<"${ENDODDC_CMAKE_ARGS:-}"
export PATH="/usr/bin:$PATH"
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DENDODDC_BUILD_ROS=OFF \
  -DTorch_DIR="$cmake_dir" -DCMAKE_EXE_LINKER_FLAGS="$link_flags" -DCMAKE_SHARED_LINKER_FLAGS="$link_flags" \
  "${extra_args[@]}"
cmake --build "$build" -j "$(endoddc_build_jobs)" "$@"
echo "CUDA core built in $build against $torch_dir"
