#!/usr/bin/env bash
# Builds the ROS-free core, its tools and its tests against a CUDA libtorch: the one inside PyPI's
# torch wheel, installed into a virtual environment (build-cuda/venv) unless ENDODDC_TORCH_DIR
# names a libtorch already here (a folder with share/cmake/Torch). On a machine without a GPU or
# the CUDA runtime this compile-checks and links the CUDA code paths (ENDODDC_WITH_CUDA); on a
# GPU machine the same build runs the *_CUDA tests and endoddc_bench --device cuda.
#   scripts/build_cuda_core.sh [cmake --build args...]     (build folder: ENDODDC_CUDA_BUILD_DIR or build-cuda)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_CUDA_BUILD_DIR:-$root/build-cuda}"
mkdir -p "$build"

torch_dir="${ENDODDC_TORCH_DIR:-}"
if [ -z "$torch_dir" ]; then
  venv="$build/venv"
  if [ ! -x "$venv/bin/python" ]; then
    /usr/bin/python3 -m venv "$venv" 2>/dev/null || python3 -m venv "$venv"
  fi
  if ! "$venv/bin/python" -c 'import torch' 2>/dev/null; then
    echo "endoddc: installing PyPI's torch wheel (CUDA build of libtorch) into $venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    "$venv/bin/pip" install --quiet torch
  fi
  torch_dir="$("$venv/bin/python" -c 'import torch, os; print(os.path.dirname(os.path.dirname(torch.utils.cmake_prefix_path)))')"
fi
cmake_dir="$torch_dir/share/cmake/Torch"
[ -f "$cmake_dir/TorchConfig.cmake" ] || { echo "no TorchConfig.cmake under $cmake_dir" >&2; exit 1; }

# Without a GPU driver, libcuda.so (a dependency of the CUDA libraries) is absent: let the linker
# accept that, as the loader on a GPU machine resolves it.
# ENDODDC_LINK_FLAGS and ENDODDC_CMAKE_ARGS come from scripts/gpu_bundle.sh --activate on a machine
# without the core's system libraries.
link_flags="${ENDODDC_LINK_FLAGS:-}"
if ! ldconfig -p 2>/dev/null | grep -q 'libcuda\.so\.1'; then link_flags="$link_flags -Wl,--allow-shlib-undefined"; fi
read -r -a extra_args <<<"${ENDODDC_CMAKE_ARGS:-}"
export PATH="/usr/bin:$PATH"
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DENDODDC_BUILD_ROS=OFF \
  -DTorch_DIR="$cmake_dir" -DCMAKE_EXE_LINKER_FLAGS="$link_flags" -DCMAKE_SHARED_LINKER_FLAGS="$link_flags" \
  "${extra_args[@]}"
cmake --build "$build" -j "${ENDODDC_JOBS:-$(nproc)}" "$@"
echo "CUDA core built in $build against $torch_dir"
