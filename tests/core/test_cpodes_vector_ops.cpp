// CPodes' vector arithmetic on Simbody's vectors as proprio's raw loops
// (core/src/cpodes_vector_ops.cpp): active in the test binaries, the same bits as Simbody's own on
// CPodes' vectors, refused on vectors they do not handle, and plant trajectories identical to the
// bit with the loops switched off.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

// The test binaries link libproprio_core before libSimTKmath: CPodes calls the loops.
TEST(CPodesVectorOps, ActiveInTheTestBinaries) { EXPECT_TRUE(detail::fastCPodesVectorOps()); }

TEST(CPodesVectorOps, SameBitsAsSimbodyOnCPodesVectors) {
  const detail::CPodesVectorOpsCheck c = detail::checkCPodesVectorOps();
  EXPECT_TRUE(c.cpodes_vectors);
  // 9 x 9 scalar pairs x 5 aliasings (linear sum), 9 scalars x 5 (scale), 5 (abs).
  EXPECT_EQ(c.compared, 81 * 5 + 9 * 5 + 5);
  EXPECT_EQ(c.fast, c.compared);
  EXPECT_EQ(c.identical, c.compared);
  EXPECT_EQ(c.forward_cases, 4);  // strided, partly overlapping, mis-sized, foreign
  EXPECT_EQ(c.forwarded, c.forward_cases);
  EXPECT_EQ(c.forward_compared, 2);  // strided, partly overlapping
  EXPECT_EQ(c.forward_identical, c.forward_compared);
}

TEST(CPodesVectorOps, SwitchedOffTheLoopsDoNothing) {
  detail::setFastCPodesVectorOps(false);
  const bool active = detail::fastCPodesVectorOps();
  const detail::CPodesVectorOpsCheck c = detail::checkCPodesVectorOps();
  detail::setFastCPodesVectorOps(true);
  EXPECT_FALSE(active);
  EXPECT_TRUE(c.cpodes_vectors);
  EXPECT_GT(c.compared, 0);
  EXPECT_EQ(c.fast, 0);
  EXPECT_TRUE(detail::fastCPodesVectorOps());
}

struct Trajectory {
  std::vector<double> values;  ///< every sample's q, dq, tau and foot wrenches, in order
  PlantIntegratorStats stats;
};

Trajectory pushedRun(const RobotModel& robot, bool fast, PlantConfig::Jacobian jacobian) {
  detail::setFastCPodesVectorOps(fast);
  PlantConfig config;
  config.settle_time = 0.3;
  config.contact.sole_modulus = PlantContact::kRubberModulus;
  config.jacobian = jacobian;
  for (const Joint& j : robot.joints)
    if (!j.isMimic()) config.joint_friction[j.name] = JointFriction{0.1, 0.05, 0.15, 0.0};
  ExternalForce push;
  push.link = robot.hasFrame("r_elbow_link") ? "r_elbow_link" : "R_ELBOW_P_S";
  push.f = Eigen::Vector3d(0.0, 40.0, 0.0);
  push.start = 0.05;
  push.ramp = 0.1;
  push.end = 5.0;
  config.contacts = {push};
  Plant plant(robot, config);
  SensorFrame s;
  Trajectory run;
  while (plant.time() < 0.4) {
    plant.step(&s, nullptr);
    for (const Eigen::VectorXd* v : {&s.q, &s.dq, &s.tau})
      run.values.insert(run.values.end(), v->data(), v->data() + v->size());
    for (const WrenchReading& w : s.wrenches)
      run.values.insert(run.values.end(), w.f_S.data(), w.f_S.data() + 3);
  }
  run.stats = plant.integratorStats();
  detail::setFastCPodesVectorOps(true);
  return run;
}

// A pushed run on rubber soles with joint friction (CPodes' restarts, Newton failures, the
// plant's and the finite-difference Jacobian) is the same bits with and without the loops.
TEST(CPodesVectorOps, PlantTrajectoryIdenticalWithoutTheLoops) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  for (PlantConfig::Jacobian jacobian :
       {PlantConfig::Jacobian::kPlant, PlantConfig::Jacobian::kFiniteDifference}) {
    const Trajectory fast = pushedRun(robot, true, jacobian);
    const Trajectory slow = pushedRun(robot, false, jacobian);
    ASSERT_FALSE(fast.values.empty());
    ASSERT_EQ(fast.values.size(), slow.values.size());
    EXPECT_EQ(
        std::memcmp(fast.values.data(), slow.values.data(), fast.values.size() * sizeof(double)),
        0);
    EXPECT_EQ(fast.stats.steps, slow.stats.steps);
    EXPECT_EQ(fast.stats.iterations, slow.stats.iterations);
    EXPECT_EQ(fast.stats.realizations, slow.stats.realizations);
    EXPECT_GT(fast.stats.steps, 10);
  }
}

}  // namespace
}  // namespace proprio
