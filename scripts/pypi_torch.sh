#!/usr/bin/env bash
# The libtorch a GPU robot runs: the one inside PyPI's torch wheel (a CUDA build; its nvidia-*
# wheels carry the CUDA 12 libraries it loads, also on a machine without a GPU). Sourced by
# run_tests.sh and build_cuda_core.sh.
#   endoddc_pypi_torch VENV    installs torch==$ENDODDC_TORCH_VERSION (default 2.9.1, the newest
#                              libtorch that still compiles as C++17, which ROS 1's generated
#                              headers need) into VENV when it is not there, and prints the
#                              libtorch folder (the one with share/cmake/Torch)
#   endoddc_pypi_torch_link_flags   linker flags for a machine without the GPU driver

ENDODDC_TORCH_VERSION="${ENDODDC_TORCH_VERSION:-2.9.1}"

endoddc_pypi_torch() {
  local venv="$1"
  local python="$venv/bin/python"
  if [ ! -x "$python" ]; then
    /usr/bin/python3 -m venv "$venv" >&2
  fi
  local have
  have="$("$python" -c 'import torch; print(torch.__version__.split("+")[0])' 2>/dev/null || true)"
  if [ "$have" != "$ENDODDC_TORCH_VERSION" ]; then
    echo "endoddc: installing PyPI's torch==$ENDODDC_TORCH_VERSION (a CUDA build of libtorch) into $venv" >&2
    "$python" -m pip install --quiet --disable-pip-version-check "torch==$ENDODDC_TORCH_VERSION" >&2
  fi
  "$python" -c 'import os, torch; print(os.path.dirname(os.path.dirname(torch.utils.cmake_prefix_path)))'
}

# Two things the wheel's libtorch needs at link time:
# - libstdc++ first among the libraries: libtorch.so exports its own copy of std::filesystem, and an
#   executable that lists libtorch first binds std::filesystem::remove_all to it and crashes there
#   (a null call); listing libstdc++ first makes every std:: symbol the system's;
# - libcuda.so.1 comes with the GPU driver; without it the linker must accept the CUDA libraries'
#   reference to it, which the loader on a GPU machine resolves (libtorch opens it only for a device).
endoddc_pypi_torch_link_flags() {
  local flags="-Wl,--push-state,--no-as-needed -lstdc++ -Wl,--pop-state"
  # (a here-string: `ldconfig -p | grep -q` under a caller's pipefail fails when grep stops early)
  if ! grep -q 'libcuda\.so\.1' <<< "$(ldconfig -p 2>/dev/null)"; then flags="$flags -Wl,--allow-shlib-undefined"; fi
  echo "$flags"
}
