# Every test/<component>/<unit>_test.cpp is one gtest executable, endoddc_<unit>_test. With catkin
# each test is registered as catkin registers its own (catkin_run_tests_target: a `run_tests` target
# writing a JUnit file under CATKIN_TEST_RESULTS_DIR, and a CTest entry _ctest_endoddc_<type>_<name>),
# so `catkin_make run_tests`, `catkin_test_results` and ctest all see the same tests; the test
# executables are built by the `tests` target (catkin_make tests, run_tests), not by `all`.
find_package(GTest REQUIRED)
if(NOT TARGET tests)
  add_custom_target(tests)
endif()
set(ENDODDC_JUNIT_WRAPPER "${CMAKE_CURRENT_SOURCE_DIR}/support/run_as_junit.sh")

# endoddc_register_test(<type> <name> <command...>): one test, a gtest binary (type gtest, which
# writes its own JUnit file) or a command judged by its exit status (type script). Sets
# ENDODDC_CTEST_NAME in the caller to the CTest entry's name.
function(endoddc_register_test type name)
  set(command ${ARGN})
  if(ENDODDC_BUILD_ROS)
    set(results "${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/${type}-${name}.xml")
    if(type STREQUAL "gtest")
      list(APPEND command "--gtest_output=xml:${results}")
    else()
      set(command bash "${ENDODDC_JUNIT_WRAPPER}" ${name} "${results}" ${command})
    endif()
    # run_tests.py runs the command through a shell: every word is quoted.
    set(shell_command "")
    foreach(word IN LISTS command)
      string(APPEND shell_command " '${word}'")
    endforeach()
    catkin_run_tests_target(${type} ${name} ${type}-${name}.xml COMMAND "${shell_command}"
                            WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
    set(ENDODDC_CTEST_NAME _ctest_${PROJECT_NAME}_${type}_${name} PARENT_SCOPE)
  else()
    add_test(NAME ${name} COMMAND ${command} WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
    set(ENDODDC_CTEST_NAME ${name} PARENT_SCOPE)
  endif()
endfunction()


# A test's own code is glue around the core and libtorch, which keep the build type's -O3: at -O1 a
# test compiles faster (evaluator_test: 22 s against 33 s) and runs as fast, and CI builds every
# test twice. -O1 and -O3 define the same macros, so the precompiled libtorch header
# still applies (a Debug build keeps its -O0).
function(endoddc_use_torch_in_test target)
  endoddc_use_torch(${target})
  target_compile_options(${target} PRIVATE $<$<OR:$<CONFIG:Release>,$<CONFIG:RelWithDebInfo>>:-O1>)
endfunction()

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
endoddc_use_torch_in_test(endoddc_test_support)

file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
foreach(source IN LISTS test_sources)
  get_filename_component(unit "${source}" NAME_WE)
  # Named after the package (endoddc_<unit>), as catkin's targets share one namespace.
  if(unit MATCHES "^${PROJECT_NAME}_")
    set(name ${unit})
  else()
    set(name ${PROJECT_NAME}_${unit})
  endif()
  # test/<component>/<unit>_test.cpp links endoddc_core_<component> (and what it depends on).
  file(RELATIVE_PATH rel "${CMAKE_CURRENT_SOURCE_DIR}" "${source}")
  get_filename_component(folder "${rel}" DIRECTORY)
  # The ROS wing's tests need catkin; rostest nodes are declared below.
  if(folder MATCHES "^rostest" OR (folder MATCHES "^ros(/|$)" AND NOT TARGET endoddc_ros))
    continue()
  endif()
  add_executable(${name} EXCLUDE_FROM_ALL "${source}")
  add_dependencies(tests ${name})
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
  endoddc_use_torch_in_test(${name})
  endoddc_register_test(gtest ${name} "$<TARGET_FILE:${name}>")
  # One intra-op thread: on 2 shared cores OpenMP's spinning workers make small tensors many times
  # slower, and the parity tests are small.
  set_tests_properties(${ENDODDC_CTEST_NAME} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()

# The command-line list of the paper preset equals the reference list (first two columns).
if(TARGET endoddc_convert)
  endoddc_register_test(script convert_list_parameters_matches_reference bash -c
    "diff <(\"$0\" --list-parameters --preset paper) <(cut -f1,2 \"$1\")"
    "$<TARGET_FILE:endoddc_convert>" "${ENDODDC_SHARED_DIR}/reference/endoddc_state_dict.tsv")
endif()

# The ROS message fuzzer's corpus replay runs the fuzzer's own harness (fuzz/ros_messages_harness.*).
if(TARGET endoddc_ros_messages_corpus_test)
  target_sources(endoddc_ros_messages_corpus_test PRIVATE "${PROJECT_SOURCE_DIR}/fuzz/ros_messages_harness.cpp")
  target_include_directories(endoddc_ros_messages_corpus_test PRIVATE "${PROJECT_SOURCE_DIR}/fuzz")
endif()

# The trainer's ranks under the real torchrun (endoddc_torchrun: CMakeLists.txt) in every launch mode.
# torchrun 1.13's --standalone rendezvous always takes localhost:29400, so these tests never run
# at the same time (RESOURCE_LOCK).
if(endoddc_torchrun AND TARGET endoddc_distributed_test)
  endoddc_register_test(script torchrun_launch_modes bash "${CMAKE_CURRENT_SOURCE_DIR}/train/torchrun_launch_modes.sh"
    "$<TARGET_FILE:endoddc_distributed_test>" "${endoddc_torchrun}")
  set_tests_properties(${ENDODDC_CTEST_NAME} PROPERTIES TIMEOUT 900 RESOURCE_LOCK torchrun_standalone_port)
endif()
if(endoddc_torchrun AND TARGET endoddc_trainer_test)
  endoddc_register_test(script torchrun_training_ranks bash "${CMAKE_CURRENT_SOURCE_DIR}/train/torchrun_training_ranks.sh"
    "$<TARGET_FILE:endoddc_trainer_test>" "${endoddc_torchrun}")
  set_tests_properties(${ENDODDC_CTEST_NAME} PROPERTIES TIMEOUT 900 RESOURCE_LOCK torchrun_standalone_port)
endif()
# One rank SIGKILLed mid-epoch: torchrun's restart resumes to the unbroken run's model files.
if(endoddc_torchrun AND TARGET endoddc_train)
  endoddc_register_test(script torchrun_fault_restart bash "${CMAKE_CURRENT_SOURCE_DIR}/train/torchrun_fault_restart.sh"
    "$<TARGET_FILE:endoddc_train>" "${endoddc_torchrun}")
  set_tests_properties(${ENDODDC_CTEST_NAME} PROPERTIES TIMEOUT 900 RESOURCE_LOCK torchrun_standalone_port)
endif()

# The layering check passes on this tree and rejects an upward include (diffusion naming model/).
get_property(endoddc_layers GLOBAL PROPERTY ENDODDC_LAYERS)
list(JOIN endoddc_layers " " endoddc_layers_arg)
endoddc_register_test(script layering_check_passes_on_the_tree ${CMAKE_COMMAND} "-DROOT=${PROJECT_SOURCE_DIR}"
  "-DLAYERS=${endoddc_layers_arg}" -P "${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake")
endoddc_register_test(script layering_check_rejects_an_upward_include bash
  "${CMAKE_CURRENT_SOURCE_DIR}/layering/rejects_an_upward_include.sh" ${CMAKE_COMMAND}
  "${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake" "${endoddc_layers_arg}")

if(ENDODDC_BUILD_ROS)
  # package.xml, rosdep/endoddc.yaml and scripts/install_deps.sh agree with what CMake finds.
  list(JOIN ENDODDC_ROS_COMPONENTS " " endoddc_components_text)
  endoddc_register_test(script dependencies_match_package_xml bash
    "${CMAKE_CURRENT_SOURCE_DIR}/package/dependencies_match_package_xml.sh" "${PROJECT_SOURCE_DIR}"
    "${endoddc_components_text}")
  # launch/endoddc.launch's arguments set a parameter only when given (roslaunch, no master).
  endoddc_register_test(script launch_arguments_override_only_when_given bash
    "${CMAKE_CURRENT_SOURCE_DIR}/launch/launch_arguments.sh" "${PROJECT_SOURCE_DIR}/launch")
endif()

# rostest integration tests (test/rostest/<name>.test + its test node endoddc_<name>_rostest, from
# <name>_rostest.cpp), registered with add_rostest: rostest's summary must exist and report no
# failure or error.
if(TARGET endoddc_nodelet)
  find_package(rostest REQUIRED)
  file(GLOB rostest_launches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/rostest/*.test")
  foreach(launch IN LISTS rostest_launches)
    get_filename_component(name "${launch}" NAME_WE)
    set(node ${PROJECT_NAME}_${name}_rostest)
    add_executable(${node} EXCLUDE_FROM_ALL "${CMAKE_CURRENT_SOURCE_DIR}/rostest/${name}_rostest.cpp")
    add_dependencies(tests ${node})
    target_link_libraries(${node} PRIVATE endoddc_ros endoddc_test_support GTest::gtest)
    endoddc_use_torch_in_test(${node})
    add_dependencies(${node} endoddc_nodelet)
    add_rostest(${launch} DEPENDENCIES ${node} endoddc_nodelet)
    file(RELATIVE_PATH rostest_name "${PROJECT_SOURCE_DIR}" "${launch}")
    string(REPLACE "/" "_" rostest_name "${rostest_name}")
    set_tests_properties(_ctest_${PROJECT_NAME}_rostest_${rostest_name} PROPERTIES
      ENVIRONMENT "ROS_HOME=${CMAKE_BINARY_DIR}/ros_home" TIMEOUT 900)
  endforeach()
endif()

# The README's first command at a reduced size: a 12-frame bag replayed through the nodelet,
# recorded, evaluated against its ground truth; fails on a missing output or a lost comparison.
if(TARGET endoddc_evaluate_bag AND TARGET endoddc_nodelet)
  endoddc_register_test(script run_demo_reduced env "ENDODDC_BUILD_DIR=${CMAKE_BINARY_DIR}"
    "ENDODDC_DEMO_OUT=${CMAKE_BINARY_DIR}/demo_test" ENDODDC_DEMO_FRAMES=12
    bash "${PROJECT_SOURCE_DIR}/scripts/run_demo.sh" --no-build)
  set_tests_properties(${ENDODDC_CTEST_NAME} PROPERTIES TIMEOUT 600)
endif()
