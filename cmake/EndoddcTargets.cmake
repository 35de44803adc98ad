# Helpers that keep the top-level CMakeLists short and every core folder built the same way.

set(ENDODDC_CORE_COMPONENTS "")
separate_arguments(TORCH_CXX_FLAGS_LIST UNIX_COMMAND "${TORCH_CXX_FLAGS}")

# A translation unit that includes torch costs ~30 s; one precompiled header, built once and reused
# by every target, cuts that to a few seconds. Reuse needs identical flags, so every C++ target of
# the project is position-independent code of the same kind (-fPIC, also for executables).
if(ENDODDC_USE_PCH)
  add_library(endoddc_torch_pch STATIC "${CMAKE_CURRENT_LIST_DIR}/torch_pch.cpp")
  target_link_libraries(endoddc_torch_pch PUBLIC "${TORCH_LIBRARIES}")
  target_compile_options(endoddc_torch_pch PUBLIC ${TORCH_CXX_FLAGS_LIST} -Winvalid-pch)
  target_precompile_headers(endoddc_torch_pch PRIVATE <torch/torch.h>)
endif()

function(endoddc_use_torch target)
  if(ENDODDC_USE_PCH)
    target_link_libraries(${target} PRIVATE endoddc_torch_pch)
    target_precompile_headers(${target} REUSE_FROM endoddc_torch_pch)
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      # Same -fPIC as the header's own target (CMake would use -fPIE here).
      set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
      target_compile_options(${target} PRIVATE -fPIC)
    endif()
  else()
    target_link_libraries(${target} PRIVATE "${TORCH_LIBRARIES}")
    target_compile_options(${target} PRIVATE ${TORCH_CXX_FLAGS_LIST})
  endif()
endfunction()

# endoddc_core_component(<name> [DEPS libs...] [INCLUDES dirs...])
# Builds src/core/<name>/*.cpp into the static library endoddc_core_<name>.
function(endoddc_core_component name)
  cmake_parse_arguments(ARG "" "" "DEPS;INCLUDES" ${ARGN})
  # The declared component dependencies feed the layering check (EndoddcLayering.cmake).
  set(layer_deps "")
  foreach(dep IN LISTS ARG_DEPS)
    if(dep MATCHES "^endoddc_core_(.+)$")
      list(APPEND layer_deps ${CMAKE_MATCH_1})
    endif()
  endforeach()
  list(JOIN layer_deps "," layer_text)
  set_property(GLOBAL APPEND PROPERTY ENDODDC_LAYERS "${name}:${layer_text}")
  file(GLOB sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/core/${name}/*.cpp")
  if(NOT sources)
    return()
  endif()
  set(target endoddc_core_${name})
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  target_include_directories(${target} SYSTEM PRIVATE ${ARG_INCLUDES})
  set(deps "")
  foreach(dep IN LISTS ARG_DEPS)
    if(TARGET ${dep} OR NOT dep MATCHES "^endoddc_core_")
      list(APPEND deps ${dep})
    endif()
  endforeach()
  target_link_libraries(${target} PUBLIC ${deps} "${TORCH_LIBRARIES}" Threads::Threads)
  target_compile_options(${target} PUBLIC ${TORCH_CXX_FLAGS_LIST})
  endoddc_use_torch(${target})
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  set(ENDODDC_CORE_COMPONENTS ${ENDODDC_CORE_COMPONENTS} ${target} PARENT_SCOPE)
endfunction()

# Every folder src/tools/<tool>/ (and src/ros/tools/<tool>/ with catkin) holds a tiny
# <tool>_main.cpp, which becomes the executable endoddc_<tool>, and the tool's logic in other .cpp
# files, which become the static library endoddc_tool_<tool> (endoddc_ros_tool_<tool>) that the
# executable and the tool's tests (test/tools/<tool>/, test/ros/tools/<tool>/) link; the folder
# above the tools' folders is on their include path ("evaluate/evaluate_tool.h").
# src/tools/common/ (no main) is the library every tool links: the one error boundary of mains.
# ENDODDC_TOOL_<tool>_DEPS names the libraries a tool needs instead of the default (the whole core
# for a core tool, endoddc_ros for a ROS tool).
function(endoddc_add_tool_library target sources deps include_root)
  add_library(${target} STATIC ${sources})
  target_include_directories(${target} PUBLIC "${include_root}")
  target_link_libraries(${target} PUBLIC ${deps})
  if(TARGET CLI11::CLI11)
    target_link_libraries(${target} PUBLIC CLI11::CLI11)
  endif()
  endoddc_use_torch(${target})
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()

# endoddc_add_tool(<folder> <library prefix> <default deps>): the library <prefix><tool> and the
# executable endoddc_<tool> of one tool folder (each only where the folder has sources for it).
function(endoddc_add_tool dir prefix default_deps)
  get_filename_component(tool "${dir}" NAME)
  get_filename_component(include_root "${dir}" DIRECTORY)
  file(GLOB mains CONFIGURE_DEPENDS "${dir}/*_main.cpp")
  file(GLOB sources CONFIGURE_DEPENDS "${dir}/*.cpp")
  if(mains)
    list(REMOVE_ITEM sources ${mains})
  endif()
  if(DEFINED ENDODDC_TOOL_${tool}_DEPS)
    set(deps ${ENDODDC_TOOL_${tool}_DEPS})
  else()
    set(deps ${default_deps})
  endif()
  list(APPEND deps endoddc_tool_common)
  if(sources)
    endoddc_add_tool_library(${prefix}${tool} "${sources}" "${deps}" "${include_root}")
    set(deps ${prefix}${tool})
  endif()
  if(mains)
    add_executable(endoddc_${tool} ${mains})
    set_property(GLOBAL APPEND PROPERTY ENDODDC_EXECUTABLES endoddc_${tool})
    target_link_libraries(endoddc_${tool} PRIVATE ${deps})
    target_include_directories(endoddc_${tool} PRIVATE "${include_root}")
    endoddc_use_torch(endoddc_${tool})
  endif()
endfunction()

# The core's tools: src/tools/common/ and every other folder of src/tools/.
function(endoddc_add_tools)
  file(GLOB common_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/tools/common/*.cpp")
  endoddc_add_tool_library(endoddc_tool_common "${common_sources}" "" "${PROJECT_SOURCE_DIR}/src/tools")
  file(GLOB tool_dirs LIST_DIRECTORIES true "${PROJECT_SOURCE_DIR}/src/tools/*")
  foreach(dir IN LISTS tool_dirs)
    get_filename_component(tool "${dir}" NAME)
    if(IS_DIRECTORY "${dir}" AND NOT tool STREQUAL "common")
      endoddc_add_tool("${dir}" endoddc_tool_ endoddc_core)
    endif()
  endforeach()
endfunction()
