#include "observer_dynamics.h"

#include "body_jacobian.h"

namespace proprio::detail {

TreeDynamics::TreeDynamics(const RobotModel& robot, double gravity)
    : robot_(robot), g_(0, 0, -gravity), off_(robot.floating_base ? 6 : 0) {
  const size_t nb = robot.bodies.size(), nj = robot.joints.size();
  X_.assign(nb, Eigen::Isometry3d::Identity());
  w_.assign(nb, Eigen::Vector3d::Zero());
  alpha_ = a_ = F_ = N_ = w_;
  axis_W_.assign(nj, Eigen::Vector3d::Zero());
  p_WJ_ = axis_W_;
  qd_.assign(nj, 0.0);
  for (const Body& b : robot.bodies) I_Bcm_.push_back(b.inertia.I_BBcm_B);
  for (const Joint& j : robot.joints) axis_J_.push_back(j.axis_J.normalized());
}

double TreeDynamics::jointValue(const Joint& j, const Eigen::VectorXd& v, int offset,
                                bool position) const {
  if (!j.isMimic()) return v[offset + j.coordinate];
  return j.mimic.multiplier * v[offset + robot_.joints[j.mimic.master].coordinate] +
         (position ? j.mimic.offset : 0.0);
}

void TreeDynamics::setState(const Eigen::Isometry3d& X_WB, const Eigen::Vector3d& w_WB,
                            const Eigen::VectorXd& q, const Eigen::VectorXd& dq) {
  X_[0] = robot_.floating_base ? X_WB : Eigen::Isometry3d::Identity();
  w_[0] = robot_.floating_base ? w_WB : Eigen::Vector3d::Zero();
  for (size_t k = 0; k < robot_.joints.size(); ++k) {
    const Joint& j = robot_.joints[k];
    const int p = j.parent_body, c = j.child_body;
    const double qk = jointValue(j, q, 0, true);
    qd_[k] = jointValue(j, dq, 0, false);
    const Eigen::Isometry3d X_WJ = X_[p] * j.X_PJ;
    const Eigen::Vector3d ax = X_WJ.linear() * axis_J_[k];
    axis_W_[k] = ax;
    p_WJ_[k] = X_WJ.translation();
    X_[c] = X_WJ;
    if (j.type == JointType::kPrismatic) {
      X_[c].translation() += qk * ax;
      w_[c] = w_[p];
    } else {
      X_[c].linear() = Eigen::AngleAxisd(qk, ax).toRotationMatrix() * X_WJ.linear();
      w_[c] = w_[p] + ax * qd_[k];
    }
  }
}

void TreeDynamics::residual(const Eigen::VectorXd& nu_dot, const Eigen::VectorXd& tau,
                            const std::vector<AppliedWrench>& wrenches, Eigen::VectorXd* out) {
  const size_t nb = robot_.bodies.size();
  if (robot_.floating_base) {
    alpha_[0] = nu_dot.head<3>();
    a_[0] = nu_dot.segment<3>(3);
  } else {
    alpha_[0].setZero();
    a_[0].setZero();
  }
  for (size_t k = 0; k < robot_.joints.size(); ++k) {
    const Joint& j = robot_.joints[k];
    const int p = j.parent_body, c = j.child_body;
    const double qdd = jointValue(j, nu_dot, off_, false);
    const Eigen::Vector3d& ax = axis_W_[k];
    const Eigen::Vector3d r = X_[c].translation() - X_[p].translation();
    const Eigen::Vector3d wxr = w_[p].cross(r);
    if (j.type == JointType::kPrismatic) {
      alpha_[c] = alpha_[p];
      a_[c] =
          a_[p] + alpha_[p].cross(r) + w_[p].cross(wxr) + 2.0 * w_[p].cross(ax * qd_[k]) + ax * qdd;
    } else {
      alpha_[c] = alpha_[p] + ax * qdd + w_[p].cross(ax * qd_[k]);
      a_[c] = a_[p] + alpha_[p].cross(r) + w_[p].cross(wxr);
    }
  }
  for (size_t b = 0; b < nb; ++b) {
    const SpatialInertia& in = robot_.bodies[b].inertia;
    const Eigen::Matrix3d& R = X_[b].linear();
    const Eigen::Vector3d rc = R * in.p_BBcm;
    const Eigen::Vector3d a_cm = a_[b] + alpha_[b].cross(rc) + w_[b].cross(w_[b].cross(rc));
    const Eigen::Matrix3d I_W = R * I_Bcm_[b] * R.transpose();
    F_[b] = in.mass * (a_cm - g_);
    N_[b] = I_W * alpha_[b] + w_[b].cross(I_W * w_[b]) + rc.cross(F_[b]);
  }
  for (const AppliedWrench& w : wrenches) {
    const Eigen::Vector3d r = X_[w.body].linear() * w.p_BQ;
    F_[w.body] -= w.f_W;
    N_[w.body] -= r.cross(w.f_W) + w.tau_W;
  }
  out->setZero();
  for (size_t k = robot_.joints.size(); k-- > 0;) {
    const Joint& j = robot_.joints[k];
    const int p = j.parent_body, c = j.child_body;
    const double s = j.isMimic() ? j.mimic.multiplier : 1.0;
    const int row = off_ + (j.isMimic() ? robot_.joints[j.mimic.master].coordinate : j.coordinate);
    (*out)[row] +=
        s * (j.type == JointType::kPrismatic ? axis_W_[k].dot(F_[c]) : axis_W_[k].dot(N_[c]));
    N_[p] += N_[c] + (X_[c].translation() - X_[p].translation()).cross(F_[c]);
    F_[p] += F_[c];
  }
  if (robot_.floating_base) {
    out->head<3>() = N_[0];
    out->segment<3>(3) = F_[0];
  }
  out->tail(tau.size()) -= tau;
}

void TreeDynamics::jacobian(int body, Eigen::Matrix<double, 6, Eigen::Dynamic>* J) const {
  fillBodyJacobian(
      robot_, body, X_[body].translation(), X_[0].translation(),
      [this](int k) { return axis_W_[k]; }, [this](int k) { return p_WJ_[k]; }, J);
}

}  // namespace proprio::detail
