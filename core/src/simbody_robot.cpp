#include "simbody_robot.h"

#include <stdexcept>

namespace proprio::detail {

SimTK::Rotation toSim(const Eigen::Matrix3d& R) {
  SimTK::Mat33 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R(i, j);
  return SimTK::Rotation(m, true);
}

Eigen::Matrix3d toEigen(const SimTK::Rotation& R) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = R.asMat33()(i, j);
  return m;
}

SimTK::Transform toSim(const Eigen::Isometry3d& X) {
  return SimTK::Transform(toSim(Eigen::Matrix3d(X.linear())),
                          toSim(Eigen::Vector3d(X.translation())));
}

Eigen::Isometry3d toEigen(const SimTK::Transform& X) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = toEigen(X.R());
  out.translation() = toEigen(X.p());
  return out;
}

namespace {

// A rotation whose `axis_index` column (0 = x, 2 = z) is the unit vector a.
Eigen::Matrix3d frameWithAxis(const Eigen::Vector3d& a, int axis_index) {
  const Eigen::Vector3d n = a.normalized();
  const Eigen::Matrix3d R =
      Eigen::Quaterniond::FromTwoVectors(
          axis_index == 2 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX(), n)
          .toRotationMatrix();
  return R;
}

SimTK::MassProperties massProperties(const SpatialInertia& in, double mass_scale,
                                     const Eigen::Vector3d& com_offset, bool regularize) {
  double m = in.mass * mass_scale;
  Eigen::Vector3d c = in.p_BBcm + com_offset;
  Eigen::Matrix3d I = in.I_BBcm_B * mass_scale;
  if (m <= 0.0) {
    if (!regularize) return SimTK::MassProperties(0, SimTK::Vec3(0), SimTK::Inertia(0));
    m = 1e-6;
    I = Eigen::Matrix3d::Identity() * 1e-9;
  }
  SimTK::Mat33 Im;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Im(i, j) = 0.5 * (I(i, j) + I(j, i));
  const SimTK::Inertia I_Bcm(Im);
  // Inertia about the body origin: shift from the mass centre by -c.
  const SimTK::Inertia I_Bo = I_Bcm.shiftFromMassCenter(-toSim(c), m);
  return SimTK::MassProperties(m, toSim(c), I_Bo);
}

}  // namespace

void buildSimbodyRobot(const RobotModel& robot, const BuildOptions& options, SimbodyRobot* sb) {
  if (robot.bodies.empty()) throw std::invalid_argument("buildSimbodyRobot: robot has no bodies");
  sb->matter.setShowDefaultGeometry(false);
  const auto body_info = [&](int b) {
    const double s = options.mass_scale.empty() ? 1.0 : options.mass_scale[b];
    const Eigen::Vector3d d =
        options.com_offset_B.empty() ? Eigen::Vector3d::Zero() : options.com_offset_B[b];
    const bool reg = options.regularize_massless && (b > 0 || robot.floating_base);
    return SimTK::Body::Rigid(massProperties(robot.bodies[b].inertia, s, d, reg));
  };
  sb->bodies.clear();
  sb->bodies.reserve(robot.bodies.size());
  if (robot.floating_base)
    sb->bodies.push_back(SimTK::MobilizedBody::Free(sb->matter.Ground(), SimTK::Transform(),
                                                    body_info(0), SimTK::Transform()));
  else
    sb->bodies.push_back(SimTK::MobilizedBody::Weld(sb->matter.Ground(), SimTK::Transform(),
                                                    body_info(0), SimTK::Transform()));
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.child_body != static_cast<int>(k) + 1)
      throw std::invalid_argument(
          "buildSimbodyRobot: joint '" + j.name + "' breaks the topological order (child body " +
          std::to_string(j.child_body) + ", expected " + std::to_string(k + 1) + ")");
    SimTK::MobilizedBody& parent = sb->bodies[j.parent_body];
    if (j.type == JointType::kPrismatic) {
      Eigen::Isometry3d X_JF = Eigen::Isometry3d::Identity();
      X_JF.linear() = frameWithAxis(j.axis_J, 0);
      sb->bodies.push_back(SimTK::MobilizedBody::Slider(parent, toSim(j.X_PJ * X_JF),
                                                        body_info(j.child_body), toSim(X_JF)));
    } else {
      Eigen::Isometry3d X_JF = Eigen::Isometry3d::Identity();
      X_JF.linear() = frameWithAxis(j.axis_J, 2);
      sb->bodies.push_back(SimTK::MobilizedBody::Pin(parent, toSim(j.X_PJ * X_JF),
                                                     body_info(j.child_body), toSim(X_JF)));
    }
  }
  for (const Joint& j : robot.joints) {
    if (!j.isMimic()) continue;
    // q_mimic - multiplier * q_master - offset = 0
    SimTK::Vector coef(3);
    coef[0] = 1.0;
    coef[1] = -j.mimic.multiplier;
    coef[2] = -j.mimic.offset;
    SimTK::Array_<SimTK::MobilizedBodyIndex> mobods;
    mobods.push_back(sb->bodies[j.child_body].getMobilizedBodyIndex());
    mobods.push_back(sb->bodies[robot.joints[j.mimic.master].child_body].getMobilizedBodyIndex());
    SimTK::Array_<SimTK::MobilizerQIndex> qs(2, SimTK::MobilizerQIndex(0));
    SimTK::Constraint::CoordinateCoupler(sb->matter, new SimTK::Function::Linear(coef), mobods, qs);
  }
}

void indexState(const RobotModel& robot, const SimTK::State& state, SimbodyRobot* sb) {
  sb->joint_q.assign(robot.joints.size(), -1);
  sb->joint_u.assign(robot.joints.size(), -1);
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const auto& mb = sb->bodies[robot.joints[k].child_body];
    sb->joint_q[k] = mb.getFirstQIndex(state);
    sb->joint_u[k] = mb.getFirstUIndex(state);
  }
  if (robot.floating_base) {
    sb->base_q = sb->bodies[0].getFirstQIndex(state);
    sb->base_u = sb->bodies[0].getFirstUIndex(state);
  }
  sb->nu = state.getNU();
}

void writeState(const RobotModel& robot, const SimbodyRobot& sb, const RobotState& x,
                SimTK::State* state) {
  const int n = robot.dof();
  if (x.q.size() != n || x.dq.size() != n)
    throw std::invalid_argument("setState: expected " + std::to_string(n) +
                                " joint positions and rates, got " + std::to_string(x.q.size()) +
                                " and " + std::to_string(x.dq.size()));
  if (robot.floating_base) {
    sb.bodies[0].setQToFitTransform(*state, toSim(x.X_WB));
    sb.bodies[0].setUToFitVelocity(*state, SimTK::SpatialVec(toSim(x.w_WB), toSim(x.v_WB)));
  }
  SimTK::Vector& q = state->updQ();
  SimTK::Vector& u = state->updU();
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic()) {
      const int c = robot.joints[j.mimic.master].coordinate;
      q[sb.joint_q[k]] = j.mimic.multiplier * x.q[c] + j.mimic.offset;
      u[sb.joint_u[k]] = j.mimic.multiplier * x.dq[c];
    } else {
      q[sb.joint_q[k]] = x.q[j.coordinate];
      u[sb.joint_u[k]] = x.dq[j.coordinate];
    }
  }
}

void readState(const RobotModel& robot, const SimbodyRobot& sb, const SimTK::State& state,
               RobotState* x) {
  const int n = robot.dof();
  x->q.resize(n);
  x->dq.resize(n);
  if (robot.floating_base) {
    x->X_WB = toEigen(sb.bodies[0].getBodyTransform(state));
    const SimTK::SpatialVec& V = sb.bodies[0].getBodyVelocity(state);
    x->w_WB = toEigen(V[0]);
    x->v_WB = toEigen(V[1]);
  }
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic()) continue;
    x->q[j.coordinate] = state.getQ()[sb.joint_q[k]];
    x->dq[j.coordinate] = state.getU()[sb.joint_u[k]];
  }
}

}  // namespace proprio::detail
