find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB COPULACOV_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
add_executable(copulacov_tests ${COPULACOV_CPP_TESTS})
target_link_libraries(copulacov_tests PRIVATE copulacov::kernels copulacov::scenario GTest::gtest_main copulacov_warnings)
target_compile_definitions(copulacov_tests PRIVATE COPULACOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(copulacov_tests DISCOVERY_TIMEOUT 60)

# The ROS 1 nodes' conversions, when the bridge is built.
if(TARGET copulacov_ros_common)
  add_executable(copulacov_ros_tests ros/test_ros_io.cc)
  target_include_directories(copulacov_ros_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/nodes)
  target_link_libraries(copulacov_ros_tests PRIVATE copulacov_ros_common GTest::gtest_main copulacov_warnings)
  gtest_discover_tests(copulacov_ros_tests DISCOVERY_TIMEOUT 60)
endif()

# The nodes' message decoding and validation (cpp/nodes/lcm_io), when the nodes are built.
if(TARGET copulacov_node_common)
  add_executable(copulacov_node_tests nodes/test_lcm_decoders.cc nodes/test_signing.cc)
  target_link_libraries(copulacov_node_tests PRIVATE copulacov_node_common GTest::gtest_main copulacov_warnings)
  target_include_directories(copulacov_node_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/nodes)
  target_compile_definitions(copulacov_node_tests PRIVATE COPULACOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(copulacov_node_tests DISCOVERY_TIMEOUT 60)
endif()
