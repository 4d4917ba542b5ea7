// The RobotModel -> Simbody conversion checked against an independent computation: a test-only
// recursive Newton-Euler written from the URDF data with Eigen (world-frame, classical vectors),
// compared with the Simbody residual at random states, on the project's robot and on JVRC-1.

#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

constexpr double kGravity = 9.81;

struct Motion {
  RobotState x;
  Eigen::Vector3d alpha_WB = Eigen::Vector3d::Zero();  // base angular acceleration, W
  Eigen::Vector3d a_WB = Eigen::Vector3d::Zero();      // base origin acceleration, W
  Eigen::VectorXd ddq;
};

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
  const Eigen::Vector3d g(0, 0, -kGravity);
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

class MultibodyOnRobot : public ::testing::TestWithParam<std::string> {
 protected:
  static RobotModel load(const std::string& which) {
    LoadOptions opt;
    opt.load_meshes = false;
    if (which == "jvrc1") {
      opt.packages["jvrc_description"] = test::jvrcPackageDir();
      return loadUrdf(test::jvrcUrdf(), opt);
    }
    return loadUrdf(test::ownModelUrdf(), opt);
  }
};

TEST_P(MultibodyOnRobot, ResidualMatchesRecursiveNewtonEulerAt100RandomStates) {
  const RobotModel robot = load(GetParam());
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  std::mt19937_64 rng(20261214);
  Eigen::VectorXd residual(model.nv());
  const Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.dof());
  double worst = 0.0;
  for (int trial = 0; trial < 100; ++trial) {
    const Motion m = randomMotion(robot, rng);
    setState(model, ws, m.x);
    calcResidual(model, ws, packNuDot(robot, m), tau0, {}, &residual);
    const Eigen::VectorXd expected = rnea(robot, m);
    const double rel = (residual - expected).norm() / expected.norm();
    worst = std::max(worst, rel);
    ASSERT_LT(rel, 1e-9) << "trial " << trial << "\nsimbody " << residual.transpose()
                         << "\nrnea    " << expected.transpose();
  }
  std::ostringstream text;
  text << std::scientific << worst;
  RecordProperty("worst_relative_error", text.str());
}

TEST_P(MultibodyOnRobot, BaseRowsAtRestCarryExactlyTheWeight) {
  const RobotModel robot = load(GetParam());
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  setState(model, ws, RobotState::zero(robot));
  Eigen::VectorXd residual(model.nv());
  calcResidual(model, ws, Eigen::VectorXd::Zero(model.nv()), Eigen::VectorXd::Zero(robot.dof()), {},
               &residual);
  const double mg = robot.totalMass() * kGravity;
  EXPECT_NEAR(residual[3], 0.0, 1e-12 * mg);
  EXPECT_NEAR(residual[4], 0.0, 1e-12 * mg);
  EXPECT_NEAR(residual[5], mg, 1e-12 * mg);
  EXPECT_NEAR(weight(model), mg, 1e-12 * mg);
}

TEST_P(MultibodyOnRobot, AppliedWrenchesAndTorquesEnterWithTheirSigns) {
  const RobotModel robot = load(GetParam());
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  std::mt19937_64 rng(7);
  const Motion m = randomMotion(robot, rng);
  setState(model, ws, m.x);
  const Eigen::VectorXd nd = packNuDot(robot, m);
  Eigen::VectorXd r0(model.nv()), r1(model.nv());
  calcResidual(model, ws, nd, Eigen::VectorXd::Zero(robot.dof()), {}, &r0);
  // A force f at point p on the last body enters as -J_p^T f; a joint torque as -tau.
  const int body = static_cast<int>(robot.bodies.size()) - 1;
  AppliedWrench w;
  w.body = body;
  w.p_BQ = Eigen::Vector3d(0.01, -0.02, 0.03);
  w.f_W = Eigen::Vector3d(3.0, -4.0, 5.0);
  Eigen::VectorXd tau = Eigen::VectorXd::LinSpaced(robot.dof(), -1.0, 1.0);
  calcResidual(model, ws, nd, tau, {w}, &r1);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv());
  calcBodyJacobian(model, ws, body, &J);
  const Eigen::Vector3d r_W = calcBodyPose(model, ws, body).linear() * w.p_BQ;
  Eigen::VectorXd Jt_f =
      J.bottomRows<3>().transpose() * w.f_W + J.topRows<3>().transpose() * r_W.cross(w.f_W);
  Eigen::VectorXd expected = r0 - Jt_f;
  expected.tail(robot.dof()) -= tau;
  EXPECT_LT((r1 - expected).norm(), 1e-9 * r0.norm());
}

TEST_P(MultibodyOnRobot, JacobianMapsVelocitiesAsSimbodyDoes) {
  const RobotModel robot = load(GetParam());
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  std::mt19937_64 rng(11);
  const Motion m = randomMotion(robot, rng);
  setState(model, ws, m.x);
  Eigen::VectorXd nu(model.nv());
  nu << m.x.w_WB, m.x.v_WB, m.x.dq;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv());
  for (int b = 0; b < static_cast<int>(robot.bodies.size()); ++b) {
    calcBodyJacobian(model, ws, b, &J);
    const Eigen::Matrix<double, 6, 1> V = calcBodyVelocity(model, ws, b);
    EXPECT_LT((J * nu - V).norm(), 1e-10 * (1.0 + V.norm())) << robot.bodies[b].name;
  }
}

TEST_P(MultibodyOnRobot, MassMatrixIsSymmetricPositiveDefiniteAndMatchesNewtonEuler) {
  const RobotModel robot = load(GetParam());
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  std::mt19937_64 rng(3);
  Motion m = randomMotion(robot, rng);
  setState(model, ws, m.x);
  Eigen::MatrixXd M;
  calcMassMatrix(model, ws, &M);
  EXPECT_LT((M - M.transpose()).norm(), 1e-10 * M.norm());
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(M).info(), Eigen::Success);
  // M nu_dot = RNEA(nu_dot) - RNEA(0) for the same position and velocity.
  const Eigen::VectorXd nd = packNuDot(robot, m);
  const Eigen::VectorXd full = rnea(robot, m);
  m.alpha_WB.setZero();
  m.a_WB.setZero();
  m.ddq.setZero();
  const Eigen::VectorXd bias = rnea(robot, m);
  EXPECT_LT((M * nd - (full - bias)).norm(), 1e-9 * full.norm());
  Eigen::VectorXd h(model.nv());
  calcBiasForces(model, ws, &h);
  EXPECT_LT((h - bias).norm(), 1e-9 * bias.norm());
}

INSTANTIATE_TEST_SUITE_P(Robots, MultibodyOnRobot, ::testing::Values("proprio_humanoid", "jvrc1"));

TEST(Multibody, FixedBaseResidualMatchesRecursiveNewtonEuler) {
  LoadOptions opt;
  opt.load_meshes = false;
  opt.floating_base = false;
  opt.packages["jvrc_description"] = test::jvrcPackageDir();
  const RobotModel robot = loadUrdf(test::jvrcUrdf(), opt);
  const Multibody model(robot);
  ASSERT_EQ(model.nv(), robot.dof());
  MultibodyWorkspace ws(model);
  std::mt19937_64 rng(42);
  Eigen::VectorXd residual(model.nv());
  for (int trial = 0; trial < 20; ++trial) {
    const Motion m = randomMotion(robot, rng);
    setState(model, ws, m.x);
    calcResidual(model, ws, packNuDot(robot, m), Eigen::VectorXd::Zero(robot.dof()), {}, &residual);
    const Eigen::VectorXd expected = rnea(robot, m);
    ASSERT_LT((residual - expected).norm(), 1e-9 * expected.norm()) << "trial " << trial;
  }
}

TEST(Multibody, SizeMismatchNamesWhatWasExpected) {
  LoadOptions opt;
  opt.load_meshes = false;
  const RobotModel robot = loadUrdf(test::ownModelUrdf(), opt);
  const Multibody model(robot);
  MultibodyWorkspace ws(model);
  RobotState x = RobotState::zero(robot);
  x.q.resize(3);
  try {
    setState(model, ws, x);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected 37"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace proprio
