#include "proprio/core/multibody.h"

#include <stdexcept>
#include <string>

#include "body_jacobian.h"
#include "simbody_robot.h"

namespace proprio {

using detail::toEigen;
using detail::toSim;

RobotState RobotState::zero(const RobotModel& robot) {
  RobotState x;
  x.q = Eigen::VectorXd::Zero(robot.dof());
  x.dq = Eigen::VectorXd::Zero(robot.dof());
  return x;
}

struct Multibody::Impl {
  detail::SimbodyRobot sb;
  SimTK::State default_state;
};

struct MultibodyWorkspace::Impl {
  const Multibody* model = nullptr;
  const detail::SimbodyRobot* sb = nullptr;
  SimTK::State state;
  SimTK::Vector udot, mobility_forces, residual, v, Mv;
  SimTK::Vector_<SimTK::SpatialVec> body_forces;
  SimTK::Vector_<SimTK::SpatialVec> gravity_forces;
};

Multibody::Multibody(RobotModel robot, double gravity)
    : robot_(std::move(robot)), gravity_(gravity), impl_(std::make_unique<Impl>()) {
  detail::buildSimbodyRobot(robot_, detail::BuildOptions{}, &impl_->sb);
  impl_->sb.system.realizeTopology();
  impl_->default_state = impl_->sb.system.getDefaultState();
  impl_->sb.system.realizeModel(impl_->default_state);
  detail::indexState(robot_, impl_->default_state, &impl_->sb);
}

Multibody::~Multibody() = default;

MultibodyWorkspace::MultibodyWorkspace(const Multibody& model) : impl_(std::make_unique<Impl>()) {
  impl_->model = &model;
  impl_->sb = &model.impl_->sb;
  impl_->state = model.impl_->default_state;
  const int nu = impl_->sb->nu;
  const int nb = impl_->sb->matter.getNumBodies();
  impl_->udot.resize(nu);
  impl_->mobility_forces.resize(nu);
  impl_->residual.resize(nu);
  impl_->v.resize(nu);
  impl_->Mv.resize(nu);
  impl_->body_forces.resize(nb);
  impl_->gravity_forces.resize(nb);
}

MultibodyWorkspace::~MultibodyWorkspace() = default;

namespace {

void checkSize(const Eigen::VectorXd& v, int n, const char* what, const char* fn) {
  if (v.size() != n)
    throw std::invalid_argument(std::string(fn) + ": expected " + what + " of size " +
                                std::to_string(n) + ", got " + std::to_string(v.size()));
}

// Independent velocities -> Simbody mobilities (mimic joints follow their masters).
void expand(const RobotModel& robot, const detail::SimbodyRobot& sb, const Eigen::VectorXd& nu,
            SimTK::Vector* u) {
  const int off = robot.floating_base ? 6 : 0;
  if (robot.floating_base)
    for (int i = 0; i < 6; ++i) (*u)[sb.base_u + i] = nu[i];
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    (*u)[sb.joint_u[k]] =
        j.isMimic() ? j.mimic.multiplier * nu[off + robot.joints[j.mimic.master].coordinate]
                    : nu[off + j.coordinate];
  }
}

// Simbody mobility forces -> independent generalized forces (G^T f).
void project(const RobotModel& robot, const detail::SimbodyRobot& sb, const SimTK::Vector& f,
             Eigen::VectorXd* out) {
  const int off = robot.floating_base ? 6 : 0;
  out->setZero();
  if (robot.floating_base)
    for (int i = 0; i < 6; ++i) (*out)[i] = f[sb.base_u + i];
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic())
      (*out)[off + robot.joints[j.mimic.master].coordinate] +=
          j.mimic.multiplier * f[sb.joint_u[k]];
    else
      (*out)[off + j.coordinate] += f[sb.joint_u[k]];
  }
}

void addGravity(const Multibody& model, MultibodyWorkspace::Impl& w) {
  const RobotModel& robot = model.robot();
  const SimTK::Vec3 g(0, 0, -model.gravity());
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const SpatialInertia& I = robot.bodies[b].inertia;
    if (I.mass <= 0.0) continue;
    const auto& mb = w.sb->bodies[b];
    const SimTK::Vec3 p_BoBcm_W = mb.getBodyRotation(w.state) * toSim(I.p_BBcm);
    const SimTK::Vec3 f = I.mass * g;
    w.body_forces[mb.getMobilizedBodyIndex()] += SimTK::SpatialVec(p_BoBcm_W % f, f);
  }
}

}  // namespace

void setState(const Multibody& model, MultibodyWorkspace& ws, const RobotState& x) {
  auto& w = ws.impl();
  detail::writeState(model.robot(), *w.sb, x, &w.state);
  w.sb->system.realize(w.state, SimTK::Stage::Velocity);
}

void calcResidual(const Multibody& model, MultibodyWorkspace& ws, const Eigen::VectorXd& nu_dot,
                  const Eigen::VectorXd& tau_joints, const std::vector<AppliedWrench>& wrenches,
                  Eigen::VectorXd* residual) {
  const RobotModel& robot = model.robot();
  checkSize(nu_dot, model.nv(), "nu_dot", "calcResidual");
  checkSize(tau_joints, robot.dof(), "tau_joints", "calcResidual");
  checkSize(*residual, model.nv(), "residual", "calcResidual");
  auto& w = ws.impl();
  expand(robot, *w.sb, nu_dot, &w.udot);
  w.mobility_forces.setToZero();
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (!j.isMimic()) w.mobility_forces[w.sb->joint_u[k]] = tau_joints[j.coordinate];
  }
  w.body_forces.setToZero();
  addGravity(model, w);
  for (const AppliedWrench& aw : wrenches) {
    if (aw.body < 0 || aw.body >= static_cast<int>(robot.bodies.size()))
      throw std::invalid_argument("calcResidual: wrench on body " + std::to_string(aw.body) +
                                  ", expected 0.." + std::to_string(robot.bodies.size() - 1));
    const auto& mb = w.sb->bodies[aw.body];
    const SimTK::Vec3 r_W = mb.getBodyRotation(w.state) * toSim(aw.p_BQ);
    const SimTK::Vec3 f = toSim(aw.f_W);
    w.body_forces[mb.getMobilizedBodyIndex()] += SimTK::SpatialVec(r_W % f + toSim(aw.tau_W), f);
  }
  w.sb->matter.calcResidualForceIgnoringConstraints(w.state, w.mobility_forces, w.body_forces,
                                                    w.udot, w.residual);
  project(robot, *w.sb, w.residual, residual);
}

void calcBiasForces(const Multibody& model, MultibodyWorkspace& ws, Eigen::VectorXd* h) {
  checkSize(*h, model.nv(), "h", "calcBiasForces");
  auto& w = ws.impl();
  w.udot.setToZero();
  w.mobility_forces.setToZero();
  w.body_forces.setToZero();
  addGravity(model, w);
  w.sb->matter.calcResidualForceIgnoringConstraints(w.state, w.mobility_forces, w.body_forces,
                                                    w.udot, w.residual);
  project(model.robot(), *w.sb, w.residual, h);
}

void multiplyByM(const Multibody& model, MultibodyWorkspace& ws, const Eigen::VectorXd& v,
                 Eigen::VectorXd* Mv) {
  checkSize(v, model.nv(), "v", "multiplyByM");
  checkSize(*Mv, model.nv(), "Mv", "multiplyByM");
  auto& w = ws.impl();
  expand(model.robot(), *w.sb, v, &w.v);
  w.sb->matter.multiplyByM(w.state, w.v, w.Mv);
  project(model.robot(), *w.sb, w.Mv, Mv);
}

void calcMassMatrix(const Multibody& model, MultibodyWorkspace& ws, Eigen::MatrixXd* M) {
  const int n = model.nv();
  M->resize(n, n);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n), col(n);
  for (int i = 0; i < n; ++i) {
    e[i] = 1.0;
    multiplyByM(model, ws, e, &col);
    M->col(i) = col;
    e[i] = 0.0;
  }
}

Eigen::Isometry3d calcBodyPose(const Multibody& model, const MultibodyWorkspace& ws, int body) {
  const auto& w = ws.impl();
  (void)model;
  return toEigen(w.sb->bodies.at(body).getBodyTransform(w.state));
}

Eigen::Matrix<double, 6, 1> calcBodyVelocity(const Multibody& model, const MultibodyWorkspace& ws,
                                             int body) {
  const auto& w = ws.impl();
  (void)model;
  const SimTK::SpatialVec& V = w.sb->bodies.at(body).getBodyVelocity(w.state);
  Eigen::Matrix<double, 6, 1> out;
  out << toEigen(V[0]), toEigen(V[1]);
  return out;
}

void calcBodyJacobian(const Multibody& model, const MultibodyWorkspace& ws, int body,
                      Eigen::Matrix<double, 6, Eigen::Dynamic>* J) {
  const RobotModel& robot = model.robot();
  if (J->cols() != model.nv())
    throw std::invalid_argument("calcBodyJacobian: expected J with " + std::to_string(model.nv()) +
                                " columns, got " + std::to_string(J->cols()));
  if (body < 0 || body >= static_cast<int>(robot.bodies.size()))
    throw std::invalid_argument("calcBodyJacobian: body " + std::to_string(body) + " out of range");
  const auto& w = ws.impl();
  const auto parentPose = [&](int k) -> const SimTK::Transform& {
    return w.sb->bodies[robot.joints[k].parent_body].getBodyTransform(w.state);
  };
  detail::fillBodyJacobian(
      robot, body, toEigen(w.sb->bodies[body].getBodyOriginLocation(w.state)),
      toEigen(w.sb->bodies[0].getBodyOriginLocation(w.state)),
      [&](int k) {
        const Joint& j = robot.joints[k];
        return Eigen::Vector3d(toEigen(parentPose(k).R()) * j.X_PJ.linear() * j.axis_J);
      },
      [&](int k) {
        return Eigen::Vector3d(
            toEigen(parentPose(k) * toSim(Eigen::Vector3d(robot.joints[k].X_PJ.translation()))));
      },
      J);
}

double weight(const Multibody& model) { return model.robot().totalMass() * model.gravity(); }

}  // namespace proprio
