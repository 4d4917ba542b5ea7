#pragma once
// Internal to the observer: an allocation-free recursive Newton-Euler residual and body Jacobians
// on a RobotModel, in the project's coordinates (multibody.h). Simbody's inverse dynamics
// (calcResidualForceIgnoringConstraints) allocates temporaries on every call, which the observer's
// per-sample path must not; this computes the same quantity (checked against Multibody's
// calcResidual to rounding in tests/core/test_observer.cpp).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "proprio/core/multibody.h"
#include "proprio/core/robot_model.h"

namespace proprio::detail {

class TreeDynamics {
 public:
  TreeDynamics(const RobotModel& robot, double gravity);

  /// Positions and velocities (base linear velocity does not enter: Galilean invariance).
  /// Cost O(n), no allocation.
  void setState(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& w_WB,
                const Eigen::VectorXd& q, const Eigen::VectorXd& dq);
  const Eigen::Isometry3d& pose(int body) const { return X_[body]; }

  /// residual = M nu_dot + h - [0; tau] - sum_i J_i^T w_i, as Multibody's calcResidual. O(n).
  void residual(const Eigen::VectorXd& nu_dot, const Eigen::VectorXd& tau,
                const std::vector<AppliedWrench>& wrenches, Eigen::VectorXd* out);

  /// J_WB of `body`, rows [w; v of the body origin] in W, 6 x nv (preallocated). O(chain).
  void jacobian(int body, Eigen::Matrix<double, 6, Eigen::Dynamic>* J) const;

 private:
  double jointValue(const Joint& j, const Eigen::VectorXd& v, int offset, bool position) const;

  const RobotModel& robot_;
  Eigen::Vector3d g_;
  int off_ = 6;
  std::vector<Eigen::Isometry3d> X_;                     // body poses
  std::vector<Eigen::Vector3d> w_, alpha_, a_, F_, N_;   // per body
  std::vector<Eigen::Vector3d> axis_J_, axis_W_, p_WJ_;  // per joint
  std::vector<double> qd_;                               // per joint rate (mimic expanded)
  std::vector<Eigen::Matrix3d> I_Bcm_;                   // per body
};

}  // namespace proprio::detail
