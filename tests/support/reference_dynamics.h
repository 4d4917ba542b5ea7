#pragma once
// An independent rigid-body reference for the tests: a recursive Newton-Euler written from the
// RobotModel data with Eigen (world-frame, classical vectors), sharing no code with core/.

#include <Eigen/Core>
#include <random>

#include "proprio/core/multibody.h"
#include "proprio/core/robot_model.h"

namespace proprio::test {

constexpr double kReferenceGravity = 9.81;

/// A state and the accelerations of the base and the independent joints.
struct Motion {
  RobotState x;
  Eigen::Vector3d alpha_WB = Eigen::Vector3d::Zero();  // base angular acceleration, W
  Eigen::Vector3d a_WB = Eigen::Vector3d::Zero();      // base origin acceleration, W
  Eigen::VectorXd ddq;
};

/// The generalized acceleration in the project's order (base [alpha; a] in W, then joints).
Eigen::VectorXd packNuDot(const RobotModel& robot, const Motion& m);

/// Recursive Newton-Euler: generalized force that produces the motion under gravity (9.81 m/s^2
/// along -z of W), in the project's coordinates ([moment about the base origin; force] in W, then
/// independent joints).
Eigen::VectorXd rnea(const RobotModel& robot, const Motion& m);

/// A random base pose, twist and acceleration (a few m/s^2, rad/s^2) and joint positions within
/// their limits, velocities up to 2 and accelerations up to 10.
Motion randomMotion(const RobotModel& robot, std::mt19937_64& rng);

}  // namespace proprio::test
