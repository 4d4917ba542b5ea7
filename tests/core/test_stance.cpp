// Stance awareness (issue 8): a push too strong for the robot topples it (stabilizer off); before
// the fall the estimate is right, during the fall it is kStanceLost and names no link. Ground truth
// (the push, the base tilt) comes from the plant.
#include <gtest/gtest.h>

#include <cmath>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

// The robust observer, push selection, with the stance check: what the toppling tests watch.
ObserverConfig robustWithStanceCheck(double rate) {
  ObserverConfig oc;
  oc.rate = rate;
  oc.isolation = ObserverConfig::Isolation::kRobust;
  oc.selection = ObserverConfig::Selection::kPush;
  oc.stance_check = true;
  return oc;
}

TEST(Stance, ATopplingPushEndsInStanceLostWithNoLink) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  pc.stabilizer.enabled = false;
  ExternalForce push;
  push.link = "torso_link";
  // On the back of the torso's cover (within 0.2 mm), where a forward push enters it.
  push.p_L = Eigen::Vector3d(-0.098, 0.0, 0.2);
  push.f = Eigen::Vector3d(60.0, 0.0, 0.0);  // 60 N forward at chest height: far too strong
  push.start = 0.5;
  push.ramp = 0.5;
  pc.contacts = {push};
  Plant plant(robot, pc);
  Observer observer(robot, plant.layout(), robustWithStanceCheck(pc.rate));
  const Eigen::Matrix3d R0 = plant.trueState().X_WB.linear();
  SensorFrame s;
  TruthFrame truth;
  int before = 0, before_right = 0, falling = 0, falling_lost = 0, falling_named = 0;
  double max_tilt = 0.0;
  while (plant.time() < 2.5) {
    plant.step(&s, &truth);
    const Estimate& e = observer.update(s);
    const double tilt = Eigen::AngleAxisd(R0.transpose() * plant.trueState().X_WB.linear()).angle();
    max_tilt = std::max(max_tilt, tilt);
    const double f_true = truth.contacts.empty() ? 0.0 : truth.contacts[0].f_W.norm();
    if (tilt < 0.01 && f_true > 20.0 && f_true < 40.0) {
      // Before the fall, pushed: detected, on the torso, force right within 20 % (the filter's
      // delay lags the 120 N/s ramp by about 2.5 N).
      ++before;
      if (e.status == EstimateStatus::kContact && robot.bodies[e.body].name == "torso_link" &&
          (e.f_W - truth.contacts[0].f_W).norm() < 0.2 * f_true)
        ++before_right;
    }
    if (tilt > 0.1) {
      ++falling;
      if (e.status == EstimateStatus::kStanceLost) ++falling_lost;
      if (e.body >= 0) ++falling_named;
    }
  }
  RecordProperty("max_tilt_rad", std::to_string(max_tilt));
  ASSERT_GT(max_tilt, 0.5) << "the push was meant to topple the robot";
  ASSERT_GT(before, 10);
  EXPECT_GT(before_right, 0.9 * before) << before_right << " of " << before;
  ASSERT_GT(falling, 10);
  EXPECT_EQ(falling_lost, falling);
  EXPECT_EQ(falling_named, 0);
}

// A push no stabilizer holds, with the stabilizer on (issue 8, the soak's blow-up): the robot
// falls and lies on the floor; the plant keeps stepping (no exception from the integrator), every
// PD reference stays finite and within its joint's limits, the stabilizer's internal model stays
// capturable (its DCM plus the push's ZMP offset inside the feet's hull, which reaches 0.18 m from
// its centre) instead of diverging as e^(omega t) until NaN references topple Simbody, and the
// observer says kStanceLost with no link while the robot is down.
TEST(Stance, AFallWithTheStabilizerOnLeavesFiniteReferencesAndStanceLost) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  ExternalForce push;
  push.link = "torso_link";
  // On the front of the torso's cover, where a backward push enters it.
  push.p_L = Eigen::Vector3d(0.0869, 0.0, 0.2);
  push.f = Eigen::Vector3d(-150.0, 0.0, 0.0);  // 150 N backward at chest height, for 1 s
  push.start = 0.5;
  push.end = 1.5;
  push.ramp = 0.2;
  pc.contacts = {push};
  Plant plant(robot, pc);
  ASSERT_TRUE(plant.stabilizer().running);
  Observer observer(robot, plant.layout(), robustWithStanceCheck(pc.rate));
  const Eigen::Matrix3d R0 = plant.trueState().X_WB.linear();
  SensorFrame s;
  int down = 0, down_lost = 0, down_named = 0, bad_references = 0;
  double max_tilt = 0.0, max_capture = 0.0;
  while (plant.time() < 4.0) {
    ASSERT_NO_THROW(plant.step(&s, nullptr)) << "at t = " << plant.time();
    const Estimate& e = observer.update(s);
    const Eigen::VectorXd q = plant.references();
    for (int i = 0; i < q.size(); ++i) {
      const Joint& j = robot.joints[robot.jointOfCoordinate(i)];
      if (!(std::isfinite(q[i]) && q[i] >= j.lower && q[i] <= j.upper)) ++bad_references;
    }
    const PlantStabilizerReading st = plant.stabilizer();
    const double capture = (st.dcm_model + st.d_hat - st.p_ref).norm();
    max_capture = std::max(max_capture, std::isfinite(capture) ? capture : 1e300);
    const double tilt = Eigen::AngleAxisd(R0.transpose() * plant.trueState().X_WB.linear()).angle();
    max_tilt = std::max(max_tilt, tilt);
    if (tilt > 0.5) {
      ++down;
      if (e.status == EstimateStatus::kStanceLost) ++down_lost;
      if (e.body >= 0) ++down_named;
    }
  }
  RecordProperty("max_tilt_rad", std::to_string(max_tilt));
  RecordProperty("max_capture_m", std::to_string(max_capture));
  ASSERT_GT(max_tilt, 1.0) << "the push was meant to topple the robot";
  ASSERT_GT(down, 200);
  EXPECT_EQ(bad_references, 0);
  EXPECT_LT(max_capture, 0.19) << "the stabilizer's model diverged";
  EXPECT_EQ(down_lost, down);
  EXPECT_EQ(down_named, 0);
}

TEST(Stance, StandingStillIsNeverStanceLost) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  pc.noise = NoiseConfig::realistic();
  Plant plant(robot, pc);
  ObserverConfig oc;
  oc.rate = pc.rate;
  oc.stance_check = true;
  Observer observer(robot, plant.layout(), oc);
  SensorFrame s;
  int lost = 0;
  while (plant.time() < 3.0) {
    plant.step(&s, nullptr);
    if (observer.update(s).status == EstimateStatus::kStanceLost) ++lost;
  }
  EXPECT_EQ(lost, 0);
}

}  // namespace
}  // namespace proprio
