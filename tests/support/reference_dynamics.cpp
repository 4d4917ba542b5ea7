#include "support/reference_dynamics.h"

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace proprio::test {

Eigen::VectorXd packNuDot(const RobotModel& robot, const Motion& m) {
  Eigen::VectorXd nd(robot.nv());
  const int off = robot.floating_base ? 6 : 0;
  if (robot.floating_base)
    nd << m.alpha_WB, m.a_WB, m.ddq;
  else
    nd = m.ddq;
  (void)off;
  return nd;
}

// Recursive Newton-Euler: generalized force that produces the motion under gravity, in the
// project's coordinates ([moment about the base origin; force] in W, then independent joints).
Eigen::VectorXd rnea(const RobotModel& robot, const Motion& m) {
  const size_t nb = robot.bodies.size();
  std::vector<Eigen::Isometry3d> X(nb);
  std::vector<Eigen::Vector3d> w(nb), v(nb), alpha(nb), a(nb);
  X[0] = robot.floating_base ? m.x.X_WB : Eigen::Isometry3d::Identity();
  w[0] = robot.floating_base ? m.x.w_WB : Eigen::Vector3d::Zero();
  v[0] = robot.floating_base ? m.x.v_WB : Eigen::Vector3d::Zero();
  alpha[0] = robot.floating_base ? m.alpha_WB : Eigen::Vector3d::Zero();
  a[0] = robot.floating_base ? m.a_WB : Eigen::Vector3d::Zero();
  const auto jointValue = [&](const Joint& j, const Eigen::VectorXd& vec, bool position) {
    if (!j.isMimic()) return vec[j.coordinate];
    const double master = vec[robot.joints[j.mimic.master].coordinate];
    return j.mimic.multiplier * master + (position ? j.mimic.offset : 0.0);
  };
  std::vector<Eigen::Vector3d> axis_W(robot.joints.size());
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    const int p = j.parent_body, c = j.child_body;
    const double q = jointValue(j, m.x.q, true), qd = jointValue(j, m.x.dq, false),
                 qdd = jointValue(j, m.ddq, false);
    const Eigen::Isometry3d X_WJ = X[p] * j.X_PJ;
    const Eigen::Vector3d ax = X_WJ.linear() * j.axis_J.normalized();
    axis_W[k] = ax;
    Eigen::Isometry3d X_JC = Eigen::Isometry3d::Identity();
    if (j.type == JointType::kPrismatic)
      X_JC.translation() = q * j.axis_J.normalized();
    else
      X_JC.linear() = Eigen::AngleAxisd(q, j.axis_J.normalized()).toRotationMatrix();
    X[c] = X_WJ * X_JC;
    const Eigen::Vector3d r = X[c].translation() - X[p].translation();
    if (j.type == JointType::kPrismatic) {
      w[c] = w[p];
      alpha[c] = alpha[p];
      v[c] = v[p] + w[p].cross(r) + ax * qd;
      a[c] = a[p] + alpha[p].cross(r) + w[p].cross(w[p].cross(r)) + 2.0 * w[p].cross(ax * qd) +
             ax * qdd;
    } else {
      w[c] = w[p] + ax * qd;
      alpha[c] = alpha[p] + ax * qdd + w[p].cross(ax * qd);
      v[c] = v[p] + w[p].cross(r);
      a[c] = a[p] + alpha[p].cross(r) + w[p].cross(w[p].cross(r));
    }
  }
  // Net force and moment (about the body origin) each body needs, then accumulate leaf to root.
  const Eigen::Vector3d g(0, 0, -kReferenceGravity);
  std::vector<Eigen::Vector3d> f(nb), n(nb);
  for (size_t b = 0; b < nb; ++b) {
    const SpatialInertia& I = robot.bodies[b].inertia;
    const Eigen::Matrix3d R = X[b].linear();
    const Eigen::Vector3d rc = R * I.p_BBcm;
    const Eigen::Vector3d a_com = a[b] + alpha[b].cross(rc) + w[b].cross(w[b].cross(rc));
    const Eigen::Matrix3d I_W = R * I.I_BBcm_B * R.transpose();
    const Eigen::Vector3d F = I.mass * (a_com - g);
    const Eigen::Vector3d N = I_W * alpha[b] + w[b].cross(I_W * w[b]);
    f[b] = F;
    n[b] = N + rc.cross(F);
  }
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(robot.nv());
  const int off = robot.floating_base ? 6 : 0;
  for (int k = static_cast<int>(robot.joints.size()) - 1; k >= 0; --k) {
    const Joint& j = robot.joints[k];
    const int p = j.parent_body, c = j.child_body;
    const double t = j.type == JointType::kPrismatic ? axis_W[k].dot(f[c]) : axis_W[k].dot(n[c]);
    if (j.isMimic())
      tau[off + robot.joints[j.mimic.master].coordinate] += j.mimic.multiplier * t;
    else
      tau[off + j.coordinate] += t;
    f[p] += f[c];
    n[p] += n[c] + (X[c].translation() - X[p].translation()).cross(f[c]);
  }
  if (robot.floating_base) tau << n[0], f[0], tau.tail(robot.dof()).eval();
  return tau;
}

Motion randomMotion(const RobotModel& robot, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto vec3 = [&](double s) -> Eigen::Vector3d {
    return Eigen::Vector3d(u(rng), u(rng), u(rng)) * s;
  };
  Motion m;
  m.x = RobotState::zero(robot);
  Eigen::Quaterniond quat(u(rng), u(rng), u(rng), u(rng));
  quat.normalize();
  m.x.X_WB.linear() = quat.toRotationMatrix();
  m.x.X_WB.translation() = vec3(1.0);
  m.x.w_WB = vec3(2.0);
  m.x.v_WB = vec3(1.0);
  m.alpha_WB = vec3(5.0);
  m.a_WB = vec3(5.0);
  m.ddq.resize(robot.dof());
  for (int i = 0; i < robot.dof(); ++i) {
    const Joint& j = robot.joints[robot.jointOfCoordinate(i)];
    const double lo = std::isfinite(j.lower) ? j.lower : -3.0;
    const double hi = std::isfinite(j.upper) ? j.upper : 3.0;
    m.x.q[i] = lo + (hi - lo) * 0.5 * (u(rng) + 1.0);
    m.x.dq[i] = 2.0 * u(rng);
    m.ddq[i] = 10.0 * u(rng);
  }
  return m;
}

}  // namespace proprio::test
