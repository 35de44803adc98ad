#!/usr/bin/env bash
# The core's system libraries for a GPU machine that has CUDA, PyTorch, CMake and ninja but none
# of Debian's development packages (yaml-cpp, nlohmann-json, CLI11, GoogleTest, HDF5, OpenCV).
#
#   scripts/gpu_bundle.sh [DIR]              here, with those packages installed (.ci/run installs
#                                            them): copies their headers, CMake files and libraries
#                                            into DIR (default .gpu-bundle, ignored by git)
#   source scripts/gpu_bundle.sh --activate DIR   there, before scripts/build_cuda_core.sh: points
#                                            CMake at DIR and the loader at the bundled libraries
#                                            the machine does not have itself
#
# What keeps it small: the GPU build links with --as-needed, and the executables it builds (the
# CUDA tests and the bench) reference neither OpenCV's image codecs nor HDF5, so those two are
# needed only to resolve the link line, not at run time; their long dependency chains (GDAL,
# curl, ...) stay behind (--allow-shlib-undefined). OpenCV core and imgproc are loaded, so their
# run-time dependencies travel.

arch_lib=/usr/lib/x86_64-linux-gnu

bundle_activate() {
  local dir
  dir="$(cd "$1" && pwd)"
  # Only the libraries the machine lacks go on the loader's path: its own libz, libssl, ... win.
  local overlay="$dir/missing" known lib soname
  rm -rf "$overlay"
  mkdir -p "$overlay"
  known="$(ldconfig -p | awk 'NR > 1 {print $1}')"
  for lib in "$dir"/runtime/*.so*; do
    soname="$(basename "$lib")"
    if ! grep -qxF "$soname" <<<"$known"; then ln -sf "$lib" "$overlay/$soname"; fi
  done
  local libs="$dir$arch_lib"
  export LD_LIBRARY_PATH="$overlay:$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export CMAKE_PREFIX_PATH="$dir/usr${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  export ENDODDC_CMAKE_ARGS="-DOpenCV_DIR=$dir/opencv -DHDF5_ROOT=$libs/hdf5/serial -DHDF5_NO_FIND_PACKAGE_CONFIG_FILE=ON"
  export ENDODDC_LINK_FLAGS="-Wl,--as-needed -Wl,--allow-shlib-undefined -Wl,-rpath-link,$overlay:$libs"
  echo "gpu bundle: $dir ($(find "$overlay" -mindepth 1 | wc -l) libraries the machine lacks)"
}

bundle_make() {
  local dir="$1"
  rm -rf "$dir"
  mkdir -p "$dir/runtime" "$dir/opencv"
  # A mirror of the files under /usr, so the CMake files, which find their prefix from their own
  # place, and the HDF5 layout's relative links keep working.
  local paths=(
    /usr/include/yaml-cpp /usr/include/nlohmann /usr/include/CLI /usr/include/gtest /usr/include/gmock
    /usr/include/opencv4 /usr/include/hdf5/serial
    "$arch_lib"/cmake/yaml-cpp "$arch_lib"/cmake/GTest /usr/share/cmake/nlohmann_json /usr/share/cmake/CLI11
    "$arch_lib"/libgtest*.a "$arch_lib"/libgmock*.a "$arch_lib"/libyaml-cpp.so*
    "$arch_lib"/libopencv_core.so* "$arch_lib"/libopencv_imgproc.so* "$arch_lib"/libopencv_imgcodecs.so*
    "$arch_lib"/hdf5/serial "$arch_lib"/libhdf5_serial.so* "$arch_lib"/libhdf5_serial_cpp.so*
  )
  cp -dR --parents "${paths[@]}" "$dir/"
  # OpenCV's own config requires every module of the distribution; this one names the three used.
  cat >"$dir/opencv/OpenCVConfig.cmake" <<'CMAKE'
# The three OpenCV modules endoddc uses, from scripts/gpu_bundle.sh.
get_filename_component(_endoddc_cv_root "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)
set(OpenCV_INCLUDE_DIRS "${_endoddc_cv_root}/usr/include/opencv4")
set(OpenCV_LIBS "")
foreach(_m core imgproc imgcodecs)
  if(NOT TARGET opencv_${_m})
    add_library(opencv_${_m} SHARED IMPORTED)
    set_target_properties(opencv_${_m} PROPERTIES
      IMPORTED_LOCATION "${_endoddc_cv_root}/usr/lib/x86_64-linux-gnu/libopencv_${_m}.so"
      INTERFACE_INCLUDE_DIRECTORIES "${OpenCV_INCLUDE_DIRS}")
  endif()
  list(APPEND OpenCV_LIBS opencv_${_m})
endforeach()
set(OpenCV_FOUND TRUE)
set(OpenCV_VERSION 4.6.0)
CMAKE
  # The run-time closure of what the executables load: yaml-cpp, OpenCV core and imgproc.
  local lib dep
  for lib in libyaml-cpp.so libopencv_core.so libopencv_imgproc.so; do
    for dep in $(ldd "$arch_lib/$lib" | awk '/=>/ {print $3}'); do
      case "$(basename "$dep")" in
        libc.so.*|libm.so.*|libdl.so.*|libpthread.so.*|librt.so.*|ld-linux*|libstdc++.so.*|libgcc_s.so.*) ;;
        *) cp -L "$dep" "$dir/runtime/" ;;
      esac
    done
  done
  echo "gpu bundle: $dir, $(du -sh "$dir" | cut -f1)"
}

if [ "${1:-}" = "--activate" ]; then
  bundle_activate "${2:?usage: source scripts/gpu_bundle.sh --activate DIR}"
else
  set -euo pipefail
  bundle_make "${1:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/.gpu-bundle}"
fi
