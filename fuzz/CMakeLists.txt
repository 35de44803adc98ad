# libFuzzer targets. Configure a separate build folder with clang:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DENDODDC_BUILD_FUZZERS=ON -DENDODDC_BUILD_TESTS=OFF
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
