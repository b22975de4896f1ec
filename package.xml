<?xml version="1.0"?>
<package format="3">
  <name>copulacov</name>
  <version>0.1.0</version>
  <description>Multi-objective multi-robot coverage control with multiattribute utility copulas (Valicka et al. 2014)</description>
  <maintainer email="copulacov@example.org">copulacov developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>cmake</buildtool_depend>
  <depend>eigen</depend>
  <build_depend>tomlplusplus</build_depend>
  <test_depend>gtest</test_depend>
  <export>
    <build_type>cmake</build_type>
  </export>
</package>
