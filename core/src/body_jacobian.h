#pragma once
// Internal: the geometric Jacobian of a body frame from the joint axes and points in W, shared by
// the Simbody adaptor (multibody.cpp) and the observer's allocation-free dynamics.

#include <Eigen/Core>

#include "proprio/core/robot_model.h"

namespace proprio::detail {

/// Fills J (6 x nv, preallocated) with rows [w; v of the body origin] in W and columns the
/// independent velocities ([w_WB; v_WB; dq] for a floating base). p_WBo is the body origin,
/// p_WRo the root origin; axis_W(k) and point_W(k) give joint k's unit axis and a point on it,
/// in W. Mimic joints add to their master's column, scaled by the multiplier. O(chain), no
/// allocation.
template <class AxisW, class PointW>
void fillBodyJacobian(const RobotModel& robot, int body, const Eigen::Vector3d& p_WBo,
                      const Eigen::Vector3d& p_WRo, AxisW&& axis_W, PointW&& point_W,
                      Eigen::Matrix<double, 6, Eigen::Dynamic>* J) {
  J->setZero();
  const int off = robot.floating_base ? 6 : 0;
  if (robot.floating_base) {
    // v = v_root + w x r = v_root - r x w
    const Eigen::Vector3d r = p_WBo - p_WRo;
    J->block<3, 3>(0, 0).setIdentity();
    (*J)(3, 1) = r.z();
    (*J)(3, 2) = -r.y();
    (*J)(4, 0) = -r.z();
    (*J)(4, 2) = r.x();
    (*J)(5, 0) = r.y();
    (*J)(5, 1) = -r.x();
    J->block<3, 3>(3, 3).setIdentity();
  }
  for (int b = body; robot.bodies[b].parent_joint >= 0;) {
    const int k = robot.bodies[b].parent_joint;
    const Joint& j = robot.joints[k];
    const double s = j.isMimic() ? j.mimic.multiplier : 1.0;
    const int c = off + (j.isMimic() ? robot.joints[j.mimic.master].coordinate : j.coordinate);
    const Eigen::Vector3d a = axis_W(k);
    if (j.type == JointType::kPrismatic) {
      J->block<3, 1>(3, c) += s * a;
    } else {
      J->block<3, 1>(0, c) += s * a;
      J->block<3, 1>(3, c) += s * a.cross(p_WBo - point_W(k));
    }
    b = j.parent_body;
  }
}

}  // namespace proprio::detail
