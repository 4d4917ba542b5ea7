// The plant's own Jacobian of the dynamics (PlantConfig::Jacobian::kPlant) against central
// differences of the full dynamics, and runs with it against runs with CPodes' finite-difference
// Jacobian: the same trajectory within the integrator's accuracy, for a fraction of the work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const RobotModel& ownModel() {
  static const RobotModel model = loadUrdf(test::ownModelUrdf());
  return model;
}

struct Case {
  const char* name;
  const RobotModel* robot;
  double modulus;
  /// Joint friction on every joint: 0 none, else the Coulomb level (N m; static 1.5 times it).
  double friction;
  bool welded;
};

// Realistic joint friction (0.1 N m, single_vs_multi.yaml's) leaves some joints slipping at
// their limit, where the torque has a kink that central differences straddle; the comparison of
// the Jacobians takes friction high enough that every joint sticks.
std::vector<Case> cases(double friction) {
  return {
      {"own, sink", &ownModel(), 0.0, 0.0, false},
      {"own, rubber", &ownModel(), PlantContact::kRubberModulus, 0.0, false},
      {"own, rubber, joint friction", &ownModel(), PlantContact::kRubberModulus, friction, false},
      {"own, welded feet", &ownModel(), 0.0, 0.0, true},
      {"JVRC-1 (mimic joints), rubber", &test::jvrcRobot(), PlantContact::kRubberModulus, 0.0,
       false}};
}

PlantConfig pushed(const Case& c, PlantConfig::Jacobian jacobian) {
  PlantConfig config;
  config.settle_time = 0.5;
  config.contact.sole_modulus = c.modulus;
  config.feet = c.welded ? PlantConfig::Feet::kWelded : PlantConfig::Feet::kCompliant;
  config.jacobian = jacobian;
  if (c.friction > 0)
    for (const Joint& j : c.robot->joints)
      if (!j.isMimic())
        config.joint_friction[j.name] = JointFriction{c.friction, 0.05, 1.5 * c.friction, 0.0};
  ExternalForce push;
  push.link = c.robot->hasFrame("r_elbow_link") ? "r_elbow_link" : "R_ELBOW_P_S";
  push.f = Eigen::Vector3d(0.0, 30.0, 0.0);
  push.start = 0.1;
  push.ramp = 0.2;
  push.end = 5.0;
  config.contacts = {push};
  return config;
}

// Relative Frobenius error of a block.
double relError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

// At a pushed state, the blocks of d(ydot)/dy the plant builds agree with central differences of
// the full dynamics (which include gravity, Coriolis and the constraint forces): d qdot / du = N
// exactly, the udot rows within the neglected soft terms.
TEST(PlantJacobian, StiffTermsMatchTheFiniteDifferences) {
  for (const Case& c : cases(50.0)) {
    Plant plant(*c.robot, pushed(c, PlantConfig::Jacobian::kPlant));
    SensorFrame s;
    while (plant.time() < 0.4) plant.step(&s, nullptr);
    const Eigen::MatrixXd Jp = plant.dynamicsJacobian(false);
    const Eigen::MatrixXd Jf = plant.dynamicsJacobian(true);
    const int ny = static_cast<int>(Jf.rows());
    const int nq = (ny + 1) / 2;  // nq = nu + 1 (the base quaternion)
    const int nu = ny - nq;
    const double e_qu = relError(Jp.block(0, nq, nq, nu), Jf.block(0, nq, nq, nu));
    const double e_uu = relError(Jp.block(nq, nq, nu, nu), Jf.block(nq, nq, nu, nu));
    const double e_uq = relError(Jp.block(nq, 0, nu, nq), Jf.block(nq, 0, nu, nq));
    const double qq = Jf.block(0, 0, nq, nq).norm() / Jf.norm();
    std::printf("%s: |dJ|/|J| qu %.2e uu %.2e uq %.2e; |J_qq|/|J| %.2e\n", c.name, e_qu, e_uu, e_uq,
                qq);
    EXPECT_LT(e_qu, 1e-6) << c.name;
    EXPECT_LT(e_uu, 1e-2) << c.name;
    EXPECT_LT(e_uq, 1e-2) << c.name;
    EXPECT_LT(qq, 1e-4) << c.name;
  }
}

// The Newton iterations converge to the same tolerance with either Jacobian: the trajectories
// agree within the integrator's accuracy, and the plant's Jacobian takes a fraction of the
// evaluations of the dynamics (each finite-difference Jacobian costs one per state variable).
TEST(PlantJacobian, SameTrajectoryWithinTheAccuracyForLessWork) {
  for (const Case& c : cases(0.1)) {
    Plant fd(*c.robot, pushed(c, PlantConfig::Jacobian::kFiniteDifference));
    Plant own(*c.robot, pushed(c, PlantConfig::Jacobian::kPlant));
    SensorFrame a, b;
    TruthFrame ta, tb;
    double dq = 0, dfz = 0, fz = 0;
    while (fd.time() < 1.0) {
      fd.step(&a, &ta);
      own.step(&b, &tb);
      dq = std::max(dq, (a.q - b.q).cwiseAbs().maxCoeff());
      for (size_t k = 0; k < a.wrenches.size(); ++k) {
        dfz = std::max(dfz, std::abs(a.wrenches[k].f_S.z() - b.wrenches[k].f_S.z()));
        fz = std::max(fz, std::abs(a.wrenches[k].f_S.z()));
      }
    }
    const PlantIntegratorStats x = fd.integratorStats(), y = own.integratorStats();
    std::printf(
        "%s: |dq| %.2e rad, |dFz| %.3f N of %.0f N; finite differences: steps %ld, iterations %ld, "
        "evaluations %ld; plant: steps %ld, iterations %ld, evaluations %ld, Jacobians %ld\n",
        c.name, dq, dfz, fz, x.steps, x.iterations, x.realizations, y.steps, y.iterations,
        y.realizations, y.jacobians);
    EXPECT_LT(dq, 1e-3) << c.name;
    EXPECT_LT(dfz, 0.01 * fz) << c.name;
    EXPECT_EQ(x.jacobians, 0) << c.name;
    EXPECT_GT(y.jacobians, 0) << c.name;
    EXPECT_LT(y.realizations, 0.6 * x.realizations) << c.name;
  }
}

}  // namespace
}  // namespace proprio
