// Conversions of the ROS 1 nodes (cpp/nodes/ros_io.hpp): quaternion headings, OccupancyGrid cells, topics.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "copulacov/errors.hpp"
#include "ros_io.hpp"

namespace copulacov::nodes {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(RosIo, YawOfAQuaternionIsTheHeadingInZeroToTwoPi) {
  for (double yaw : {0.0, 0.3, kPi / 2, 3 * kPi / 4, kPi - 1e-9, 4.0, 2 * kPi - 0.1}) {
    const std::vector<double> q = quaternion_from_yaw(yaw);
    EXPECT_NEAR(yaw_from_quaternion(q[0], q[1], q[2], q[3]), yaw, 1e-12) << yaw;
  }
  // A rotation by −π/2 is the heading 3π/2; q and −q are the same rotation.
  EXPECT_NEAR(yaw_from_quaternion(0, 0, -std::sin(kPi / 4), std::cos(kPi / 4)), 3 * kPi / 2, 1e-12);
  EXPECT_NEAR(yaw_from_quaternion(0, 0, -std::sin(0.2), -std::cos(0.2)), 0.4, 1e-12);
  // Slightly off unit length (a driver's rounding) is normalised.
  EXPECT_NEAR(yaw_from_quaternion(0, 0, 1.05 * std::sin(0.5), 1.05 * std::cos(0.5)), 1.0, 1e-12);
  // Upside down (a half turn about the horizontal axis at 0.25 rad): the yaw of the rotation, 0.5.
  EXPECT_NEAR(yaw_from_quaternion(std::cos(0.25), std::sin(0.25), 0, 0), 0.5, 1e-12);
}

TEST(RosIo, QuaternionsThatAreNoRotationAreRejected) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(yaw_from_quaternion(0, 0, 0, 0), InputError);
  EXPECT_THROW(yaw_from_quaternion(0, 0, 0, 2), InputError);
  EXPECT_THROW(yaw_from_quaternion(0, 0, nan, 1), InputError);
  EXPECT_THROW(yaw_from_quaternion(0, 0, 0, std::numeric_limits<double>::infinity()), InputError);
  try {
    yaw_from_quaternion(0, 0, 0, 0.5);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("norm 0.5"), std::string::npos) << e.what();
  }
}

TEST(RosIo, OccupancyCellsMark100ExactlyWhereCovered) {
  GridGeometry grid;
  grid.nx = 3;
  grid.ny = 2;
  CoverageMap map(grid, 2.0);  // C* = 2
  const std::vector<double> q{0.0, 1.0, 1.999, 2.0, 5.0, 0.019};
  for (int cell = 0; cell < grid.cells(); ++cell) map.set(cell, q[static_cast<size_t>(cell)]);
  const std::vector<std::int8_t> dut = occupancy_cells(map);
  EXPECT_EQ(dut, (std::vector<std::int8_t>{0, 50, 99, 100, 100, 0}));
  int covered = 0;
  for (std::int8_t v : dut) covered += v == 100;
  EXPECT_EQ(covered, grid.cells() - map.uncovered_cells());
}

TEST(RosIo, TopicPatternsNameTheRobot) {
  EXPECT_EQ(robot_topic("/{name}/pose", "tb3_0"), "/tb3_0/pose");
  EXPECT_EQ(robot_topic("/mocap_node/{name}/pose", "lab/r1"), "/mocap_node/lab/r1/pose");
  EXPECT_EQ(robot_topic("{name}_{name}", "a"), "a_a");
  EXPECT_EQ(robot_topic("/cmd_vel", "a"), "/cmd_vel");
}

}  // namespace
}  // namespace copulacov::nodes
