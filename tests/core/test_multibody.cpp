// The RobotModel -> Simbody conversion checked against an independent computation: a test-only
// recursive Newton-Euler written from the URDF data with Eigen (tests/support/reference_dynamics),
// compared with the Simbody residual at random states, on the project's robot and on JVRC-1.

#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "support/reference_dynamics.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::Motion;
using test::packNuDot;
using test::randomMotion;
using test::rnea;
constexpr double kGravity = test::kReferenceGravity;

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
