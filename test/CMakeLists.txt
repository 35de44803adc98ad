# Every test/<component>/<unit>_test.cpp is one gtest executable and one CTest entry.
find_package(GTest REQUIRED)

file(GLOB support_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp")
add_library(endoddc_test_support STATIC ${support_sources})
target_include_directories(endoddc_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
# The support library needs only the tensor-file reader, so a half-built component elsewhere in
# the core does not stop unrelated tests from building.
if(TARGET endoddc_core_io)
  target_link_libraries(endoddc_test_support PUBLIC endoddc_core_io)
endif()
target_link_libraries(endoddc_test_support PUBLIC GTest::gtest)
target_compile_definitions(endoddc_test_support PUBLIC
  ENDODDC_SHARED_DIR="${ENDODDC_SHARED_DIR}"
  ENDODDC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endoddc_use_torch(endoddc_test_support)

file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
foreach(source IN LISTS test_sources)
  get_filename_component(name "${source}" NAME_WE)
  # test/<component>/<unit>_test.cpp links endoddc_core_<component> (and what it depends on).
  file(RELATIVE_PATH rel "${CMAKE_CURRENT_SOURCE_DIR}" "${source}")
  get_filename_component(folder "${rel}" DIRECTORY)
  # The ROS wing's tests need catkin; rostest nodes are declared below.
  if(folder MATCHES "^rostest" OR (folder MATCHES "^ros(/|$)" AND NOT TARGET endoddc_ros))
    continue()
  endif()
  add_executable(${name} "${source}")
  # test/tools/<tool>/*_test.cpp links the tool's library, test/ros/tools/<tool>/ the ROS tool's.
  set(tool_library "")
  if(folder MATCHES "^tools/(.+)$")
    set(tool_library endoddc_tool_${CMAKE_MATCH_1})
  elseif(folder MATCHES "^ros/tools/(.+)$")
    set(tool_library endoddc_ros_tool_${CMAKE_MATCH_1})
  endif()
  if(folder STREQUAL "ros")
    set(component endoddc_ros)
  elseif(TARGET endoddc_core_${folder})
    set(component endoddc_core_${folder})
  elseif(tool_library AND TARGET ${tool_library})
    set(component ${tool_library})
  else()
    set(component endoddc_core)
  endif()
  # Rendered frames are every floor's test fixture, so the renderer is linked to every test.
  target_link_libraries(${name} PRIVATE ${component} endoddc_core_synthetic endoddc_test_support GTest::gtest_main)
  endoddc_use_torch(${name})
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  # One intra-op thread: on 2 shared cores OpenMP's spinning workers make small tensors many times
  # slower, and the parity tests are small.
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()

# The command-line list of the paper preset equals the reference list (first two columns).
if(TARGET endoddc_convert)
  add_test(NAME convert_list_parameters_cli
    COMMAND bash -c "diff <(\"$<TARGET_FILE:endoddc_convert>\" --list-parameters --preset paper) <(cut -f1,2 \"${ENDODDC_SHARED_DIR}/reference/endoddc_state_dict.tsv\")")
endif()

# The layering check passes on this tree and rejects an upward include (diffusion naming model/).
get_property(endoddc_layers GLOBAL PROPERTY ENDODDC_LAYERS)
string(REPLACE ";" "\\;" endoddc_layers_arg "${endoddc_layers}")
add_test(NAME layering_check_passes_on_the_tree
  COMMAND ${CMAKE_COMMAND} "-DROOT=${PROJECT_SOURCE_DIR}" "-DLAYERS=${endoddc_layers_arg}"
          -P "${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake")
add_test(NAME layering_check_rejects_an_upward_include
  COMMAND bash -c "set -e; tree=\$(mktemp -d); trap 'rm -rf \"\$tree\"' EXIT
    mkdir -p \"\$tree/include/endoddc/diffusion\" \"\$tree/src/core/model\"
    printf '#include \"endoddc/model/model_options.h\"\\n' > \"\$tree/include/endoddc/diffusion/bad.h\"
    printf '#include \"endoddc/diffusion/bad.h\"\\n' > \"\$tree/src/core/model/fine.cpp\"
    if out=\$(\"${CMAKE_COMMAND}\" -DROOT=\"\$tree\" '-DLAYERS=${endoddc_layers_arg}' -P '${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake' 2>&1); then
      echo 'the check accepted an upward include'; exit 1; fi
    echo \"\$out\" | grep -q 'include/endoddc/diffusion/bad.h: includes endoddc/model/'
    if echo \"\$out\" | grep -q 'fine.cpp'; then echo 'a legal include was reported'; exit 1; fi")

# rostest integration tests (test/rostest/<name>.test + its test node <name>_rostest.cpp): a CTest
# entry each, judged by rostest's exit status (not by `make run_tests`).
if(TARGET endoddc_nodelet)
  file(GLOB rostest_launches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/rostest/*.test")
  foreach(launch IN LISTS rostest_launches)
    get_filename_component(name "${launch}" NAME_WE)
    set(node ${name}_rostest)
    add_executable(${node} "${CMAKE_CURRENT_SOURCE_DIR}/rostest/${node}.cpp")
    target_link_libraries(${node} PRIVATE endoddc_ros endoddc_test_support GTest::gtest)
    endoddc_use_torch(${node})
    set_target_properties(${node} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CATKIN_DEVEL_PREFIX}/lib/${PROJECT_NAME}")
    add_dependencies(${node} endoddc_nodelet)
    # rostest's own exit status is not enough (a killed run can exit 0): the run must also leave
    # its result file, and catkin_test_results must find no failure or error in it.
    set(results "${CMAKE_BINARY_DIR}/rostest_results/${name}")
    add_test(NAME ${node}
      COMMAND bash -c "source '${CATKIN_DEVEL_PREFIX}/setup.bash' && export ROS_HOME='${CMAKE_BINARY_DIR}/ros_home' \
        && rm -rf '${results}' && export ROS_TEST_RESULTS_DIR='${results}' && rostest --text '${launch}' \
        && test -s '${results}/${PROJECT_NAME}/rosunit-${node}.xml' && catkin_test_results '${results}'")
  endforeach()
endif()

# The README's first command at a reduced size: a 12-frame bag replayed through the nodelet,
# recorded, evaluated against its ground truth; fails on a missing output or a lost comparison.
if(TARGET endoddc_evaluate_bag AND TARGET endoddc_nodelet)
  add_test(NAME run_demo_reduced
    COMMAND bash -c "ENDODDC_BUILD_DIR='${CMAKE_BINARY_DIR}' ENDODDC_DEMO_OUT='${CMAKE_BINARY_DIR}/demo_test' \
      ENDODDC_DEMO_FRAMES=12 '${PROJECT_SOURCE_DIR}/scripts/run_demo.sh' --no-build")
  set_tests_properties(run_demo_reduced PROPERTIES TIMEOUT 600)
endif()
