# LCM executables: thin adapters between messages and the core (robot_agent.hpp, simulator.hpp).

# Signed envelopes (docs/security.md): libsodium's Ed25519; the generated message headers need no liblcm.
# (PkgConfig::SODIUM: found by the top-level CMakeLists, which skips the nodes without it.)
find_package(tomlplusplus REQUIRED)
add_library(copulacov_signing STATIC signing.cc)
target_link_libraries(copulacov_signing PUBLIC copulacov::core copulacov_msgs PkgConfig::SODIUM
                      PRIVATE tomlplusplus::tomlplusplus copulacov_warnings)

add_library(copulacov_node_common STATIC lcm_io.cc)
target_link_libraries(copulacov_node_common PUBLIC copulacov::kernels copulacov::scenario copulacov_msgs lcm-static
                      copulacov_signing CLI11::CLI11 PRIVATE copulacov_warnings)

foreach(node robot mocap_sim)
  string(REPLACE "_" "-" exe "copulacov-${node}")
  add_executable(${exe} ${node}_node.cc)
  target_link_libraries(${exe} PRIVATE copulacov_node_common copulacov_warnings)
  if(SKBUILD)
    install(TARGETS ${exe} RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
  else()
    install(TARGETS ${exe} RUNTIME DESTINATION bin)
  endif()
endforeach()

# ROS 1 bridge (copulacov-ros-bridge, copulacov-ros-unicycle-sim; docs/ros.md). COPULACOV_BUILD_ROS = AUTO builds
# it when roscpp and the geometry/nav/visualization message headers are found (Debian: tools/setup.sh --ros),
# except in the wheel: it links the machine's ROS libraries, so it stays a CMake-only target there.
set(COPULACOV_BUILD_ROS AUTO CACHE STRING "Build the ROS 1 bridge: AUTO (when roscpp is found), ON or OFF")
set_property(CACHE COPULACOV_BUILD_ROS PROPERTY STRINGS AUTO ON OFF)
if(COPULACOV_BUILD_ROS STREQUAL "OFF" OR (SKBUILD AND COPULACOV_BUILD_ROS STREQUAL "AUTO"))
  if(SKBUILD AND COPULACOV_BUILD_ROS STREQUAL "AUTO")
    message(STATUS "ROS 1 bridge: not built into the wheel (build it with CMake; docs/ros.md)")
  else()
    message(STATUS "ROS 1 bridge: not built (COPULACOV_BUILD_ROS=OFF)")
  endif()
  return()
endif()
find_package(roscpp CONFIG QUIET)
set(_ros_missing "")
if(NOT roscpp_FOUND)
  string(APPEND _ros_missing " roscpp (libroscpp-dev)")
endif()
foreach(header geometry_msgs/PoseStamped.h nav_msgs/OccupancyGrid.h visualization_msgs/MarkerArray.h)
  string(MAKE_C_IDENTIFIER "COPULACOV_ROS_${header}" var)
  find_path(${var} ${header})
  if(NOT ${var})
    string(REGEX REPLACE "/.*" "" package "${header}")
    string(REPLACE "_" "-" debian "${package}")
    string(APPEND _ros_missing " ${package} (lib${debian}-dev)")
  endif()
endforeach()
if(NOT _ros_missing STREQUAL "")
  if(COPULACOV_BUILD_ROS STREQUAL "ON")
    message(FATAL_ERROR "COPULACOV_BUILD_ROS=ON, but the ROS 1 bridge needs:${_ros_missing}")
  endif()
  message(STATUS "ROS 1 bridge: not built, missing:${_ros_missing} (tools/setup.sh --ros installs them)")
  return()
endif()
message(STATUS "ROS 1 bridge: building copulacov-ros-bridge and copulacov-ros-unicycle-sim (roscpp ${roscpp_VERSION})")

# roscpp's catkin-generated config gives plain include dirs and libraries; the message packages are headers
# only (their CMake configs would pull catkin into this project, so only their headers are looked up).
add_library(copulacov_ros_common STATIC ros_io.cc)
target_include_directories(copulacov_ros_common SYSTEM PUBLIC ${roscpp_INCLUDE_DIRS})
target_link_libraries(copulacov_ros_common PUBLIC copulacov_node_common ${roscpp_LIBRARIES} PRIVATE copulacov_warnings)

# A ROS package `copulacov` in the build tree for roslaunch/rosrun: ROS_PACKAGE_PATH=<build>/cpp/nodes/ros
# (source <build>/cpp/nodes/ros/setup.sh) finds its launch files and every node, copulacov-robot included.
set(COPULACOV_ROS_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/ros/copulacov CACHE INTERNAL "ROS package in the build tree")
file(MAKE_DIRECTORY ${COPULACOV_ROS_PACKAGE_DIR})
file(CREATE_LINK ${PROJECT_SOURCE_DIR}/package.xml ${COPULACOV_ROS_PACKAGE_DIR}/package.xml SYMBOLIC)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/ros/launch ${COPULACOV_ROS_PACKAGE_DIR}/launch SYMBOLIC)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/ros/setup.sh
     "# Source this to run the copulacov ROS package of this build: roslaunch copulacov copulacov.launch ...\n"
     "export ROS_PACKAGE_PATH=\"${CMAKE_CURRENT_BINARY_DIR}/ros\${ROS_PACKAGE_PATH:+:\$ROS_PACKAGE_PATH}\"\n")

foreach(node ros_bridge ros_unicycle_sim)
  string(REPLACE "_" "-" exe "copulacov-${node}")
  add_executable(${exe} ${node}_node.cc)
  target_link_libraries(${exe} PRIVATE copulacov_ros_common copulacov_warnings)
  install(TARGETS ${exe} RUNTIME DESTINATION lib/copulacov)
endforeach()
foreach(exe copulacov-robot copulacov-ros-bridge copulacov-ros-unicycle-sim)
  add_custom_command(TARGET ${exe} POST_BUILD
                     COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:${exe}> ${COPULACOV_ROS_PACKAGE_DIR}/${exe})
endforeach()
# Installed, it is a catkin-style package: lib/copulacov (executables) and share/copulacov (manifest, launch).
install(TARGETS copulacov-robot RUNTIME DESTINATION lib/copulacov)
install(FILES ${PROJECT_SOURCE_DIR}/package.xml DESTINATION share/copulacov)
install(DIRECTORY ros/launch DESTINATION share/copulacov)
