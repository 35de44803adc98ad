# Script mode of the layering check: cmake -DROOT=<tree> "-DLAYERS=io:common;model:io" -P check_layering.cmake
# Exits non-zero and lists every violation when a component includes a layer it does not depend on.
cmake_minimum_required(VERSION 3.16)
include("${CMAKE_CURRENT_LIST_DIR}/EndoddcLayering.cmake")
endoddc_check_layering("${ROOT}" violations ${LAYERS})
if(violations)
  list(JOIN violations "\n  " text)
  message(FATAL_ERROR "endoddc layering violations:\n  ${text}")
endif()
message(STATUS "endoddc layering: clean")
