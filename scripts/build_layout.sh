#!/usr/bin/env bash
# Where a configured build keeps its executables and its devel space: CMake writes them into
# <build>/endoddc_layout.sh (CMakeLists.txt), from catkin's own variables, so the scripts work the
# same on this repository's build/ folder and on a catkin workspace's build/ (catkin_make). Sourced.
#   endoddc_load_layout BUILD    sets ENDODDC_TOOLS_DIR, ENDODDC_DEVEL_SPACE ("" without catkin) and
#                                ENDODDC_TORCHRUN (the torchrun of the build's libtorch, "" if none)
endoddc_load_layout() {
  local layout="$1/endoddc_layout.sh"
  if [ ! -f "$layout" ]; then
    echo "endoddc: $1 is not a configured endoddc build (no endoddc_layout.sh): build first (scripts/run_tests.sh)" >&2
    return 1
  fi
  # shellcheck source=/dev/null
  source "$layout"
}
