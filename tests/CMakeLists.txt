find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per module test file.
function(pomona_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE pomona::pomona GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    POMONA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    POMONA_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
    POMONA_CLI="$<$<TARGET_EXISTS:pomona_cli>:$<TARGET_FILE:pomona_cli>>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

pomona_test(test_types)
pomona_test(test_io_frame)
target_link_libraries(test_io_frame PRIVATE ${OpenCV_LIBS})  # writes malformed images
pomona_test(test_io_pcd)
target_include_directories(test_io_pcd PRIVATE ${PCL_INCLUDE_DIRS})  # io/pcl_adapter.hpp
target_link_libraries(test_io_pcd PRIVATE ${PCL_LIBRARIES})
pomona_test(test_io_json)
pomona_test(test_io_safe_output)
pomona_test(test_cloud)
target_include_directories(test_cloud PRIVATE ${PROJECT_SOURCE_DIR}/src)  # util/robust_stats.hpp
pomona_test(test_sim)
pomona_test(test_lift)
pomona_test(test_fruit_colour)
pomona_test(test_box_looseness)
pomona_test(test_fit)
pomona_test(test_size_prior)
pomona_test(test_pipeline)
pomona_test(test_detect)
pomona_test(test_cluster)
target_include_directories(test_cluster PRIVATE ${PROJECT_SOURCE_DIR}/src)  # the private kd-tree
pomona_test(test_map)
pomona_test(test_plan)
pomona_test(test_fusion)
pomona_test(test_calib)
pomona_test(test_report)
pomona_test(test_cloud3d)
target_include_directories(test_report PRIVATE ${PCL_INCLUDE_DIRS})  # reads the PLY with PCL's reader
target_link_libraries(test_report PRIVATE ${PCL_LIBRARIES})
if(TARGET pomona_cli)
  pomona_test(test_cli)
  add_dependencies(test_cli pomona_cli)
  pomona_test(test_bad_input)
  add_dependencies(test_bad_input pomona_cli)
endif()

# The folder include graph (scripts/include_graph.py) has no include from a lower layer to a higher one.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME include_graph_layers COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/include_graph.py --check)
endif()

# The installed package works for an outside project: install into a scratch prefix,
# then configure, build and run tests/consumer against it.
set(_prefix ${CMAKE_CURRENT_BINARY_DIR}/install_check)
add_test(NAME install_tree_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${_prefix}
    -DCONSUMER_SRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DCONSUMER_BUILD=${CMAKE_CURRENT_BINARY_DIR}/consumer_build
    "-DCONSUMER_FLAGS=${POMONA_SANITIZER_FLAGS}"
    -DCONSUMER_CXX=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(install_tree_consumer PROPERTIES TIMEOUT 600)

# The controller example (examples/controller.cpp) on the sample frame, three times: a target each time.
if(TARGET pomona_controller_example)
  add_test(NAME example_controller_cpp
    COMMAND pomona_controller_example ${PROJECT_SOURCE_DIR}/data/samples/d415_orchard ${PROJECT_SOURCE_DIR}/data/samples/d415_orchard)
  set_tests_properties(example_controller_cpp PROPERTIES
    PASS_REGULAR_EXPRESSION "d415_orchard: [0-9]+ -?[0-9.]+ -?[0-9.]+ [0-9.]+\n.*d415_orchard: [0-9]+ " TIMEOUT 120)
endif()

# The Python module and examples/controller.py (pytest), with the module from build/python.
if(TARGET pomona_python)
  find_program(POMONA_PYTEST NAMES pytest-3 pytest)
  if(NOT POMONA_PYTEST)
    message(FATAL_ERROR "pytest not found: scripts/install-deps.sh installs python3-pytest")
  endif()
  add_test(NAME python_bindings
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_bindings PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;POMONA_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/tmp;POMONA_CONTROLLER_EXAMPLE=$<TARGET_FILE:pomona_controller_example>")
endif()
