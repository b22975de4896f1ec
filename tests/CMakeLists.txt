# One ctest runs everything: the GoogleTest suite and the pytest suite.
add_subdirectory(cpp)

find_package(Python 3.9 COMPONENTS Interpreter)
if(Python_Interpreter_FOUND)
  add_test(NAME pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(pytest PROPERTIES TIMEOUT 1800)
  # Multi-process runs inside private network namespaces (they skip themselves where namespaces are missing).
  add_test(NAME integration
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/integration
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(integration PROPERTIES TIMEOUT 1800 RUN_SERIAL TRUE)
  if(TARGET copulacov-ros-bridge)
    # test_ros_bridge.py runs the ROS package of this build (it skips itself, saying why, without one).
    set_tests_properties(integration PROPERTIES ENVIRONMENT "COPULACOV_ROS_PACKAGE_DIR=${COPULACOV_ROS_PACKAGE_DIR}")
  endif()
endif()
