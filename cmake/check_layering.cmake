# Script mode of the layering check: cmake -DROOT=<tree> "-DLAYERS=io:common model:io" -P check_layering.cmake
# (the layers separated by spaces, so that the argument passes through shells and CMake lists whole).
# Exits non-zero and lists every violation when a component includes a layer it does not depend on.
cmake_minimum_required(VERSION 3.16)
include("${CMAKE_CURRENT_LIST_DIR}/EndoddcLayering.cmake")
separate_arguments(layers UNIX_COMMAND "${LAYERS}")
endoddc_check_layering("${ROOT}" violations ${layers})
if(violations)
  list(JOIN violations "\n  " text)
  message(FATAL_ERROR "endoddc layering violations:\n  ${text}")
endif()
message(STATUS "endoddc layering: clean")
