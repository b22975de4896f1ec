# LCM message types (package copulacov_msgs), generated with lcm-gen for C++ and Python at build time.
include(${LCM_USE_FILE})
file(GLOB COPULACOV_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
lcm_wrap_types(
  CPP_HEADERS copulacov_msgs_cpp
  PYTHON_SOURCES copulacov_msgs_python
  ${COPULACOV_LCM_TYPES})
lcm_add_library(copulacov_msgs CPP ${copulacov_msgs_cpp})
target_include_directories(copulacov_msgs SYSTEM INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
add_custom_target(copulacov_msgs_python ALL DEPENDS ${copulacov_msgs_python})
if(SKBUILD)
  # The generated Python package is importable as `copulacov_msgs` next to `copulacov`.
  install(FILES ${copulacov_msgs_python} DESTINATION copulacov_msgs)
endif()
