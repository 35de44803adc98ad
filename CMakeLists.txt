cmake_minimum_required(VERSION 3.16)
project(endoddc VERSION 0.1.0 LANGUAGES C CXX)

# libtorch code at -O0 is unusably slow, and catkin sets no build type.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Tests: with catkin, catkin's CATKIN_ENABLE_TESTING decides (ON by default); ENDODDC_BUILD_TESTS is
# the switch of the plain-CMake build of the ROS-free core.
option(ENDODDC_BUILD_TESTS "Build the unit and parity tests (plain CMake, without catkin)" ON)
option(ENDODDC_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(ENDODDC_USE_PCH "Precompile the libtorch headers" ON)
option(ENDODDC_BUILD_ROS "Build the ROS package (needs catkin; OFF: the ROS-free core only, plain CMake)" ON)
# Beside the checkout, also when a catkin workspace links the checkout into its src/.
get_filename_component(endoddc_checkout "${CMAKE_CURRENT_SOURCE_DIR}" REALPATH)
set(ENDODDC_SHARED_DIR "${endoddc_checkout}/../shared" CACHE PATH
    "Folder with design/, golden/ and reference/ (the parity tests read it)")

# ---------------------------------------------------------------------------------------------
# Dependencies of the ROS-free core.
# A libtorch chosen with -DTorch_DIR must not be mixed with another one installed system-wide: its
# TorchConfig searches the default paths before its own for Caffe2 and c10, so point both at it.
if(Torch_DIR)
  get_filename_component(endoddc_torch_prefix "${Torch_DIR}/../../.." ABSOLUTE)
  if(NOT Caffe2_DIR AND EXISTS "${Torch_DIR}/../Caffe2")
    get_filename_component(Caffe2_DIR "${Torch_DIR}/../Caffe2" ABSOLUTE CACHE)
  endif()
  # The same for the libraries TorchConfig looks up by name (it searches the system paths first).
  find_library(c10_LIBRARY c10 PATHS "${endoddc_torch_prefix}/lib" NO_DEFAULT_PATH)
  find_library(TORCH_LIBRARY torch PATHS "${endoddc_torch_prefix}/lib" NO_DEFAULT_PATH)
  # Installed executables and the nodelet find that libtorch without LD_LIBRARY_PATH.
  list(APPEND CMAKE_INSTALL_RPATH "${endoddc_torch_prefix}/lib")
endif()
find_package(Torch REQUIRED)
# CUDA-only code (device memory statistics, later graphs) compiles only against a CUDA libtorch.
if(TORCH_CUDA_LIBRARIES)
  set(ENDODDC_WITH_CUDA ON)
  message(STATUS "endoddc: libtorch has CUDA")
endif()
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(CLI11 QUIET)
find_package(Threads REQUIRED)

# The ROS package is built with catkin, the ordinary way; ENDODDC_BUILD_ROS=OFF builds the ROS-free
# core, its tools and its tests with plain CMake (a GPU machine without ROS).
set(ENDODDC_ROS_COMPONENTS
  roscpp roslib nodelet pluginlib std_msgs sensor_msgs geometry_msgs diagnostic_msgs image_transport message_filters
  tf2 tf2_ros tf2_msgs tf2_sensor_msgs pcl_conversions diagnostic_updater dynamic_reconfigure rosbag)
if(ENDODDC_BUILD_ROS)
  find_package(catkin REQUIRED COMPONENTS message_generation ${ENDODDC_ROS_COMPONENTS})
  find_package(Boost REQUIRED)
  message(STATUS "endoddc: building the ROS package")
  add_message_files(FILES CompletionStats.msg)
  generate_messages(DEPENDENCIES std_msgs)
  generate_dynamic_reconfigure_options(cfg/Endoddc.cfg)
  # No libraries are exported: the core and the adapters are static libraries private to this
  # package (their users are its executables and its nodelet). What other packages use is the
  # message, whose generated headers catkin exports itself.
  catkin_package(CATKIN_DEPENDS message_runtime std_msgs)
  set(ENDODDC_WITH_TESTS ${CATKIN_ENABLE_TESTING})
  set(ENDODDC_BIN_DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  set(ENDODDC_SHARE_DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
else()
  message(STATUS "endoddc: ENDODDC_BUILD_ROS=OFF, building the ROS-free core only")
  set(ENDODDC_WITH_TESTS ${ENDODDC_BUILD_TESTS})
  if(ENDODDC_WITH_TESTS)
    enable_testing()
  endif()
  set(ENDODDC_BIN_DESTINATION bin)
  set(ENDODDC_SHARE_DESTINATION share/${PROJECT_NAME})
endif()

include(cmake/EndoddcTargets.cmake)

# ---------------------------------------------------------------------------------------------
# The ROS-free core: one static library per concept folder, joined by the `endoddc_core` target.
# Only the core's own include folder is visible to it, so a ROS include fails to compile.
endoddc_core_component(io        DEPS yaml-cpp nlohmann_json::nlohmann_json)
endoddc_core_component(diffusion)
endoddc_core_component(data      DEPS ${OpenCV_LIBS} ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES} nlohmann_json::nlohmann_json
                                INCLUDES ${OpenCV_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
# The synthetic colon renderer, its datasets and writer (on top of data: samples, writers, sensors).
endoddc_core_component(synthetic DEPS endoddc_core_data)
endoddc_core_component(model     DEPS endoddc_core_diffusion endoddc_core_data endoddc_core_io)
endoddc_core_component(pipeline  DEPS endoddc_core_model endoddc_core_data endoddc_core_io)
endoddc_core_component(eval      DEPS endoddc_core_pipeline endoddc_core_data endoddc_core_model endoddc_core_io
                                ${OpenCV_LIBS} INCLUDES ${OpenCV_INCLUDE_DIRS})
endoddc_core_component(train     DEPS endoddc_core_eval endoddc_core_pipeline endoddc_core_model endoddc_core_synthetic
                                endoddc_core_data endoddc_core_io)
# The shipped default model, linked into the pipeline library (include/endoddc/pipeline/shipped_model.h).
set(ENDODDC_SHIPPED_MODEL "${PROJECT_SOURCE_DIR}/models/endoddc_cpu.safetensors")
enable_language(ASM)
configure_file(cmake/shipped_model.S.in "${CMAKE_CURRENT_BINARY_DIR}/shipped_model.S" @ONLY)
target_sources(endoddc_core_pipeline PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/shipped_model.S")
set_source_files_properties("${CMAKE_CURRENT_BINARY_DIR}/shipped_model.S" PROPERTIES
  OBJECT_DEPENDS "${ENDODDC_SHIPPED_MODEL}")
foreach(component IN ITEMS model pipeline train)
  if(ENDODDC_WITH_CUDA AND TARGET endoddc_core_${component})
    target_compile_definitions(endoddc_core_${component} PRIVATE ENDODDC_WITH_CUDA)
  endif()
endforeach()
# NCCL process groups for the trainer's ranks on GPUs: ProcessGroupNCCL.hpp includes nccl.h, which
# a PyPI libtorch keeps in the nvidia-nccl wheel beside it. Only libtorch's own NCCL is searched:
# the header's version macros shape ProcessGroupNCCL::Options, so another NCCL's would not match
# the library (set ENDODDC_NCCL_INCLUDE_DIR to the NCCL a libtorch was built with).
if(ENDODDC_WITH_CUDA)
  find_path(ENDODDC_NCCL_INCLUDE_DIR nccl.h
    PATHS "${endoddc_torch_prefix}/../nvidia/nccl/include" "${endoddc_torch_prefix}/include" NO_DEFAULT_PATH)
  if(ENDODDC_NCCL_INCLUDE_DIR)
    target_include_directories(endoddc_core_train SYSTEM PRIVATE "${ENDODDC_NCCL_INCLUDE_DIR}")
    message(STATUS "endoddc: NCCL header in ${ENDODDC_NCCL_INCLUDE_DIR}")
  else()
    message(STATUS "endoddc: no nccl.h: CUDA ranks train over Gloo")
  endif()
endif()

# A component may include only the components it declares (and the header-only common/ floor).
include(cmake/EndoddcLayering.cmake)
get_property(ENDODDC_LAYERS GLOBAL PROPERTY ENDODDC_LAYERS)
endoddc_check_layering("${PROJECT_SOURCE_DIR}" layering_violations ${ENDODDC_LAYERS})
if(layering_violations)
  list(JOIN layering_violations "\n  " layering_text)
  message(FATAL_ERROR "endoddc layering violations:\n  ${layering_text}")
endif()

add_library(endoddc_core INTERFACE)
target_link_libraries(endoddc_core INTERFACE ${ENDODDC_CORE_COMPONENTS})

# Tools of the core (one folder per executable under src/tools/<name>/), with the components each
# links when it needs less than the whole core.
set(ENDODDC_TOOL_synth_DEPS endoddc_core_synthetic)
set(ENDODDC_TOOL_convert_DEPS endoddc_core_model endoddc_core_io)
set(ENDODDC_TOOL_bench_DEPS endoddc_core_eval endoddc_core_synthetic)
set(ENDODDC_TOOL_evaluate_DEPS endoddc_core_eval)
set(ENDODDC_TOOL_train_DEPS endoddc_core_train)
endoddc_add_tools()

# The ROS wing (DESIGN.md §1), split like the core: the adapters (endoddc_ros: conversions,
# frame input, parameters, bag source and writer, stats), the nodelet plugin (src/ros/nodelet/,
# its class header private to it), and the ROS tools, one folder each under src/ros/tools/<tool>/
# built as the core's tools are (endoddc_<tool> + endoddc_ros_tool_<tool>). ROS headers are visible
# to these targets only.
if(ENDODDC_BUILD_ROS)
  find_package(PCL REQUIRED COMPONENTS common)
  file(GLOB endoddc_ros_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/ros/*.cpp")
  add_library(endoddc_ros STATIC ${endoddc_ros_sources})
  target_include_directories(endoddc_ros PUBLIC "${PROJECT_SOURCE_DIR}/include")
  target_include_directories(endoddc_ros SYSTEM PUBLIC "${CATKIN_DEVEL_PREFIX}/include" ${catkin_INCLUDE_DIRS}
                             ${Boost_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
  target_link_libraries(endoddc_ros PUBLIC endoddc_core ${catkin_LIBRARIES} ${PCL_LIBRARIES})
  endoddc_use_torch(endoddc_ros)
  add_dependencies(endoddc_ros ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)

  add_library(endoddc_nodelet SHARED "${PROJECT_SOURCE_DIR}/src/ros/nodelet/depth_completion_nodelet.cpp")
  target_link_libraries(endoddc_nodelet PRIVATE endoddc_ros)
  endoddc_use_torch(endoddc_nodelet)

  # The bag evaluator is endoddc_evaluate with another frame source.
  set(ENDODDC_TOOL_evaluate_bag_DEPS endoddc_ros endoddc_tool_evaluate)
  file(GLOB endoddc_ros_tool_dirs LIST_DIRECTORIES true "${PROJECT_SOURCE_DIR}/src/ros/tools/*")
  foreach(dir IN LISTS endoddc_ros_tool_dirs)
    if(IS_DIRECTORY "${dir}")
      endoddc_add_tool("${dir}" endoddc_ros_tool_ endoddc_ros)
    endif()
  endforeach()

  install(TARGETS endoddc_nodelet LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
  install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
  install(DIRECTORY launch rviz rosdep DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
endif()

# Every executable (the core's tools and the ROS tools), the configurations and the shipped model
# (also embedded in the pipeline library; a launch file may name the file).
get_property(ENDODDC_EXECUTABLES GLOBAL PROPERTY ENDODDC_EXECUTABLES)
install(TARGETS ${ENDODDC_EXECUTABLES} RUNTIME DESTINATION ${ENDODDC_BIN_DESTINATION})
install(DIRECTORY config models DESTINATION ${ENDODDC_SHARE_DESTINATION})

# The torchrun that launches the trainer's ranks (the tests, scripts/measure_training_throughput.sh)
# must be the one of the libtorch in use (the agent's store and the ranks' must speak one TCPStore
# protocol): a PyPI wheel's own, beside the libtorch given by Torch_DIR; else the one on PATH
# (Debian's python3-torch for Debian's libtorch).
set(endoddc_torchrun "")
if(endoddc_torch_prefix)
  find_program(ENDODDC_TORCHRUN_BESIDE_TORCH torchrun HINTS "${endoddc_torch_prefix}/../../../../bin" NO_DEFAULT_PATH)
  if(ENDODDC_TORCHRUN_BESIDE_TORCH)
    set(endoddc_torchrun "${ENDODDC_TORCHRUN_BESIDE_TORCH}")
  endif()
endif()
if(NOT endoddc_torchrun)
  find_program(ENDODDC_TORCHRUN torchrun)
  if(ENDODDC_TORCHRUN)
    set(endoddc_torchrun "${ENDODDC_TORCHRUN}")
  endif()
endif()

# Where this build put its executables and (with catkin) its devel space, for the scripts
# (scripts/build_layout.sh), whatever the layout: a plain build folder or a catkin workspace.
file(GENERATE OUTPUT "${CMAKE_BINARY_DIR}/endoddc_layout.sh" CONTENT
"# Written by CMake (endoddc): this build's layout, for scripts/build_layout.sh.
ENDODDC_TOOLS_DIR='$<TARGET_FILE_DIR:endoddc_evaluate>'
ENDODDC_DEVEL_SPACE='${CATKIN_DEVEL_PREFIX}'
ENDODDC_TORCHRUN='${endoddc_torchrun}'
")

if(ENDODDC_WITH_TESTS)
  add_subdirectory(test)
endif()
if(ENDODDC_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
