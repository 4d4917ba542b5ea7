// The plant's own Jacobian of the dynamics (PlantConfig::Jacobian::kPlant) against central
// differences of the full dynamics, and runs with it against runs with CPodes' finite-difference
// Jacobian: as accurate against a reference run at a tighter tolerance, for a fraction of the work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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

// The Newton iterations converge to the same tolerance with either Jacobian: against a reference
// run at a hundredth of the tolerance (Simbody's integrator, finite differences), the plant's
// trajectory is as accurate as the finite-difference one, and the plant's Jacobian takes a
// fraction of the evaluations of the dynamics (each finite-difference Jacobian costs one per state
// variable). Two runs at the same tolerance differ by their errors, which a stiff sole turns into
// force spikes of a few percent where a point lands a step earlier or later; the reference
// separates those from a Jacobian that would cost accuracy.
TEST(PlantJacobian, AsAccurateAsFiniteDifferencesForLessWork) {
  struct Error {
    double dq = 0, dfz = 0, sq = 0;  // largest joint error, largest and squared sum of Fz errors
    long n = 0;
    double rms() const { return std::sqrt(sq / std::max(n, 1L)); }
  };
  auto compare = [](const SensorFrame& ref, const SensorFrame& x, Error* e) {
    e->dq = std::max(e->dq, (ref.q - x.q).cwiseAbs().maxCoeff());
    for (size_t k = 0; k < ref.wrenches.size(); ++k) {
      const double d = ref.wrenches[k].f_S.z() - x.wrenches[k].f_S.z();
      e->dfz = std::max(e->dfz, std::abs(d));
      e->sq += d * d;
      ++e->n;
    }
  };
  for (const Case& c : cases(0.1)) {
    PlantConfig fine = pushed(c, PlantConfig::Jacobian::kFiniteDifference);
    fine.accuracy = 1e-5;
    Plant ref(*c.robot, fine);
    Plant fd(*c.robot, pushed(c, PlantConfig::Jacobian::kFiniteDifference));
    Plant own(*c.robot, pushed(c, PlantConfig::Jacobian::kPlant));
    SensorFrame r, a, b;
    Error ea, eb;
    double fz = 0;
    while (ref.time() < 1.0) {
      ref.step(&r, nullptr);
      fd.step(&a, nullptr);
      own.step(&b, nullptr);
      compare(r, a, &ea);
      compare(r, b, &eb);
      for (const auto& w : r.wrenches) fz = std::max(fz, std::abs(w.f_S.z()));
    }
    const PlantIntegratorStats x = fd.integratorStats(), y = own.integratorStats();
    std::printf(
        "%s: against the reference, finite differences |dq| %.2e rad, Fz %.3f N rms, %.3f N max; "
        "plant |dq| %.2e rad, Fz %.3f N rms, %.3f N max (of %.0f N); evaluations %ld / %ld, "
        "steps %ld / %ld, plant Jacobians %ld\n",
        c.name, ea.dq, ea.rms(), ea.dfz, eb.dq, eb.rms(), eb.dfz, fz, x.realizations,
        y.realizations, x.steps, y.steps, y.jacobians);
    // As accurate: within twice the finite-difference run's errors, or where both are that close
    // within 1e-5 rad, an rms of 0.1 % of the load and a largest error of 1 % of it.
    EXPECT_LT(eb.dq, std::max(2.0 * ea.dq, 1e-5)) << c.name;
    EXPECT_LT(eb.rms(), std::max(2.0 * ea.rms(), 1e-3 * fz)) << c.name;
    EXPECT_LT(eb.dfz, std::max(2.0 * ea.dfz, 0.01 * fz)) << c.name;
    EXPECT_EQ(x.jacobians, 0) << c.name;
    EXPECT_GT(y.jacobians, 0) << c.name;
    EXPECT_LT(y.realizations, 0.6 * x.realizations) << c.name;
  }
}

}  // namespace
}  // namespace proprio
