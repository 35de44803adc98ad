# libFuzzer targets. Configure a separate build folder with clang:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DENDODDC_BUILD_FUZZERS=ON -DCATKIN_ENABLE_TESTING=OFF
# See fuzz/README.md for running them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ENDODDC_BUILD_FUZZERS needs clang: configure with CC=clang CXX=clang++")
endif()

set(ENDODDC_SANITIZERS address,undefined)
set(ENDODDC_FUZZ_COMPILE_FLAGS -fsanitize=fuzzer-no-link,${ENDODDC_SANITIZERS} -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)

# The code under test is compiled again with coverage and sanitizers (libtorch itself stays
# uninstrumented); no precompiled header, since its flags would differ.
add_library(endoddc_fuzz_io STATIC "${PROJECT_SOURCE_DIR}/src/core/io/safetensors.cpp"
                                   "${PROJECT_SOURCE_DIR}/src/core/io/shape_format.cpp")
target_include_directories(endoddc_fuzz_io PUBLIC "${PROJECT_SOURCE_DIR}/include")
target_compile_options(endoddc_fuzz_io PUBLIC ${TORCH_CXX_FLAGS_LIST} PRIVATE ${ENDODDC_FUZZ_COMPILE_FLAGS})
target_link_libraries(endoddc_fuzz_io PUBLIC nlohmann_json::nlohmann_json "${TORCH_LIBRARIES}")

# The fuzz target: parse_safetensors on arbitrary bytes, plus a round trip of what it accepts.
add_executable(safetensors_fuzzer safetensors_fuzzer.cpp)
target_compile_options(safetensors_fuzzer PRIVATE ${ENDODDC_FUZZ_COMPILE_FLAGS})
target_link_options(safetensors_fuzzer PRIVATE -fsanitize=fuzzer,${ENDODDC_SANITIZERS})
target_link_libraries(safetensors_fuzzer PRIVATE endoddc_fuzz_io)

# Writes a small seed corpus at run time (valid files derived from the golden files).
add_executable(safetensors_seed_corpus safetensors_seed_corpus.cpp)
target_compile_options(safetensors_seed_corpus PRIVATE -fsanitize=${ENDODDC_SANITIZERS} -g)
target_link_options(safetensors_seed_corpus PRIVATE -fsanitize=${ENDODDC_SANITIZERS})
target_link_libraries(safetensors_seed_corpus PRIVATE endoddc_fuzz_io)

set_target_properties(safetensors_fuzzer safetensors_seed_corpus PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")

# The ROS message conversions the nodelet's callbacks run (Image, CameraInfo, PointCloud2 and the
# frame checks around them), compiled again with coverage and sanitizers; ROS, PCL and libtorch
# stay uninstrumented. projection.cpp only resolves dense_cloud's back_project, which is not fuzzed.
if(catkin_FOUND)
  add_library(endoddc_fuzz_ros STATIC
    "${PROJECT_SOURCE_DIR}/src/ros/image_conversions.cpp"
    "${PROJECT_SOURCE_DIR}/src/ros/cloud_conversions.cpp"
    "${PROJECT_SOURCE_DIR}/src/ros/frame_input.cpp"
    "${PROJECT_SOURCE_DIR}/src/core/pipeline/projection.cpp")
  target_include_directories(endoddc_fuzz_ros PUBLIC "${PROJECT_SOURCE_DIR}/include")
  target_include_directories(endoddc_fuzz_ros SYSTEM PUBLIC "${CATKIN_DEVEL_PREFIX}/include" ${catkin_INCLUDE_DIRS}
                             ${Boost_INCLUDE_DIRS} ${PCL_INCLUDE_DIRS})
  target_compile_options(endoddc_fuzz_ros PUBLIC ${TORCH_CXX_FLAGS_LIST} PRIVATE ${ENDODDC_FUZZ_COMPILE_FLAGS})
  target_link_libraries(endoddc_fuzz_ros PUBLIC ${catkin_LIBRARIES} ${PCL_LIBRARIES} "${TORCH_LIBRARIES}")

  # Bytes -> messages -> conversions, judged by ros_messages_harness.cpp (also the corpus test's).
  add_executable(ros_messages_fuzzer ros_messages_fuzzer.cpp ros_messages_harness.cpp)
  target_compile_options(ros_messages_fuzzer PRIVATE ${ENDODDC_FUZZ_COMPILE_FLAGS})
  target_link_options(ros_messages_fuzzer PRIVATE -fsanitize=fuzzer,${ENDODDC_SANITIZERS})
  target_link_libraries(ros_messages_fuzzer PRIVATE endoddc_fuzz_ros)
  set_target_properties(ros_messages_fuzzer PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")

  # The corpus replay test (test/ros/ros_messages_corpus_test.cpp) under the sanitizers, without
  # libFuzzer: the committed corpus checked in this build as well as in the main one.
  find_package(GTest QUIET)
  if(GTest_FOUND)
    add_executable(ros_messages_corpus_replay "${PROJECT_SOURCE_DIR}/test/ros/ros_messages_corpus_test.cpp"
                                              ros_messages_harness.cpp)
    target_include_directories(ros_messages_corpus_replay PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_compile_definitions(ros_messages_corpus_replay PRIVATE ENDODDC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_compile_options(ros_messages_corpus_replay PRIVATE ${ENDODDC_FUZZ_COMPILE_FLAGS})
    target_link_options(ros_messages_corpus_replay PRIVATE -fsanitize=${ENDODDC_SANITIZERS})
    target_link_libraries(ros_messages_corpus_replay PRIVATE endoddc_fuzz_ros GTest::gtest_main)
    set_target_properties(ros_messages_corpus_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
  endif()
endif()
