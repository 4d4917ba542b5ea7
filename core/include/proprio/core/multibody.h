#pragma once
/// @file
/// The robot's rigid-body dynamics (Simbody behind a firewall). An immutable `Multibody` built once
/// from a RobotModel, and a per-thread `MultibodyWorkspace`; algorithms are free functions
/// `algo(model, workspace, inputs..., outputs*)` that do not allocate.
///
/// Generalized coordinates of the project (independent coordinates; mimic joints follow):
///  - velocity  nu = [w_WB; v_WB; dq]  (floating base: angular velocity and velocity of the base
///    origin, both in W; then one rate per independent joint); size RobotModel::nv().
///  - force     tau = [n_Bo_W; f_W; tau_joints]  (moment about the base origin and force, in W).
/// With a fixed base the 6 base entries are absent.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "proprio/core/robot_model.h"

namespace proprio {

/// Position and velocity of the robot in the project's generalized coordinates.
struct RobotState {
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< root body pose in W
  Eigen::Vector3d w_WB = Eigen::Vector3d::Zero();          ///< root angular velocity, in W
  Eigen::Vector3d v_WB = Eigen::Vector3d::Zero();          ///< velocity of the root origin, in W
  Eigen::VectorXd q;   ///< independent joint positions, size dof
  Eigen::VectorXd dq;  ///< independent joint rates, size dof

  /// A state at the zero posture (q = 0), at rest, with the root at the identity.
  static RobotState zero(const RobotModel& robot);
};

/// A wrench applied to a body: force f_W through point p_BQ (body frame), plus a free moment,
/// both in W.
struct AppliedWrench {
  int body = -1;
  Eigen::Vector3d p_BQ = Eigen::Vector3d::Zero();
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d tau_W = Eigen::Vector3d::Zero();
};

class MultibodyWorkspace;

class Multibody {
 public:
  /// Builds the multibody system: a free mobilizer for a floating base (weld otherwise), one
  /// mobilizer per joint, a linear coordinate coupler per mimic joint. Gravity -g along z of W.
  /// Cost: builds and realizes a Simbody system (milliseconds).
  explicit Multibody(RobotModel robot, double gravity = 9.81);
  ~Multibody();
  Multibody(const Multibody&) = delete;
  Multibody& operator=(const Multibody&) = delete;

  const RobotModel& robot() const { return robot_; }
  int nv() const { return robot_.nv(); }
  double gravity() const { return gravity_; }

 private:
  friend class MultibodyWorkspace;
  struct Impl;
  RobotModel robot_;
  double gravity_;
  std::unique_ptr<Impl> impl_;
};

/// Per-thread scratch: a Simbody State and preallocated buffers. Not shareable between threads.
class MultibodyWorkspace {
 public:
  explicit MultibodyWorkspace(const Multibody& model);
  ~MultibodyWorkspace();
  MultibodyWorkspace(const MultibodyWorkspace&) = delete;
  MultibodyWorkspace& operator=(const MultibodyWorkspace&) = delete;

  struct Impl;
  Impl& impl() { return *impl_; }
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Sets positions and velocities and realizes kinematics. Must precede every other call below.
/// @throws std::invalid_argument on size mismatch.
void setState(const Multibody& model, MultibodyWorkspace& ws, const RobotState& state);

/// Inverse-dynamics residual in independent coordinates:
///   residual = M nu_dot + h(q, nu) - [0; tau_joints] - sum_i J_i^T w_i
/// where h includes gravity and w_i are the applied wrenches. Constraints (mimic couplers) are
/// projected out: the rows are those of the independent coordinates. O(n).
void calcResidual(const Multibody& model, MultibodyWorkspace& ws, const Eigen::VectorXd& nu_dot,
                  const Eigen::VectorXd& tau_joints, const std::vector<AppliedWrench>& wrenches,
                  Eigen::VectorXd* residual);

/// Bias forces h(q, nu) = C(q, nu) nu + g(q) in independent coordinates (residual at nu_dot = 0,
/// no applied torques or wrenches).
void calcBiasForces(const Multibody& model, MultibodyWorkspace& ws, Eigen::VectorXd* h);

/// Mv = M(q) v in independent coordinates. O(n).
void multiplyByM(const Multibody& model, MultibodyWorkspace& ws, const Eigen::VectorXd& v,
                 Eigen::VectorXd* Mv);

/// Full mass matrix in independent coordinates (O(n^2); for tests and set-up, not per sample).
void calcMassMatrix(const Multibody& model, MultibodyWorkspace& ws, Eigen::MatrixXd* M);

/// Pose of body b in W.
Eigen::Isometry3d calcBodyPose(const Multibody& model, const MultibodyWorkspace& ws, int body);

/// Spatial velocity of body b: [w_WB; v_WBo], in W.
Eigen::Matrix<double, 6, 1> calcBodyVelocity(const Multibody& model, const MultibodyWorkspace& ws,
                                             int body);

/// Jacobian of body b's frame, rows [w; v of the body origin] in W, columns the independent
/// velocities: V_WB = J_WB nu. J must be 6 x nv (preallocated).
void calcBodyJacobian(const Multibody& model, const MultibodyWorkspace& ws, int body,
                      Eigen::Matrix<double, 6, Eigen::Dynamic>* J_WB);

/// Total mass times gravity, as a convenience.
double weight(const Multibody& model);

}  // namespace proprio
