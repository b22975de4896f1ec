# LCM executables: thin adapters between messages and the core (robot_agent.hpp, simulator.hpp).

add_library(copulacov_node_common STATIC lcm_io.cc)
target_link_libraries(copulacov_node_common PUBLIC copulacov::core copulacov::scenario copulacov_msgs lcm-static
                      CLI11::CLI11 PRIVATE copulacov_warnings)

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
