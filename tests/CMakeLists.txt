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
  # The installed library as a user's CMake project sees it (headers alone and pedantic, GCC and Clang).
  add_test(NAME installed_library
           COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/installed/check_installed.py ${PROJECT_BINARY_DIR}
                   ${CMAKE_CXX_COMPILER} ${PROJECT_SOURCE_DIR})
  set_tests_properties(installed_library PROPERTIES TIMEOUT 900)
  if(TARGET copulacov-ros-bridge)
    # test_ros_bridge.py runs the ROS package of this build (it skips itself, saying why, without one).
    set_tests_properties(integration PROPERTIES ENVIRONMENT "COPULACOV_ROS_PACKAGE_DIR=${COPULACOV_ROS_PACKAGE_DIR}")
  endif()
endif()
