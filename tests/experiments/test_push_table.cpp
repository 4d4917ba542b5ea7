// A representative part of the standing-push table of issue 8. The whole table comes from
// build/experiments/proprio_push_table, and docs/plant.md explains it. Here: 40 N at shoulder
// height, and two 30 N pushes on the elbows at once, ramped in over 0.5 s and held for 3 s (the
// largest sole motion comes in the first 1.5 s), from a few of the 8 directions, on both robots
// with the plant's stabilizer on (the default). No sole point may lift or slip by more than 2 mm,
// and the base may tilt by less than 2 degrees. Without the stabilizer the same forward push
// topples the project's robot. Everything is measured on the plant's true state.
#include <gtest/gtest.h>

#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/push_table.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const RobotModel& own() {
  static const RobotModel model = loadUrdf(test::ownModelUrdf());
  return model;
}

const RobotModel& jvrc() {
  static const RobotModel model = [] {
    LoadOptions o;
    o.packages["jvrc_description"] = test::jvrcPackageDir();
    return loadUrdf(test::jvrcUrdf(), o);
  }();
  return model;
}

PushResult push(const RobotModel& robot, bool paper, double direction_deg, bool stabilizer,
                PushSite site = PushSite::kShoulder) {
  PushCase c;
  c.site = site;
  c.force_N = site == PushSite::kShoulder ? 40.0 : 30.0;
  c.direction_deg = direction_deg;
  c.hold_s = 3.0;
  c.stabilizer = stabilizer;
  if (paper) c.posture = paperPosture(robot);
  return runPush(robot, c);
}

void expectHeld(const RobotModel& robot, bool paper, double direction_deg,
                PushSite site = PushSite::kShoulder) {
  const PushResult r = push(robot, paper, direction_deg, true, site);
  const std::string what = robot.name + (paper ? " paper " : " zero ") + toString(site) + " " +
                           std::to_string(static_cast<int>(direction_deg)) + " deg";
  ::testing::Test::RecordProperty(what + " sole_mm", std::to_string(r.max_sole_motion_m * 1e3));
  EXPECT_FALSE(r.fell) << what;
  EXPECT_LE(r.max_sole_lift_m, 2e-3) << what;
  EXPECT_LE(r.max_sole_slip_m, 2e-3) << what;
  EXPECT_TRUE(r.held()) << what << ": sole motion " << r.max_sole_motion_m * 1e3 << " mm";
  EXPECT_LT(r.max_tilt_rad, 2.0 * M_PI / 180.0) << what;
}

TEST(PushTable, OwnRobotHolds40NAtShoulderHeight) {
  expectHeld(own(), true, 0.0);     // forward: the ZMP needs most of the sole
  expectHeld(own(), true, 90.0);    // to the left: the right foot carries the robot
  expectHeld(own(), false, 180.0);  // backward, zero posture (straight legs)
  expectHeld(own(), false, 225.0);
}

TEST(PushTable, Jvrc1Holds40NAtShoulderHeight) {
  expectHeld(jvrc(), true, 0.0);
  expectHeld(jvrc(), true, 135.0);
}

// 60 N at 0.99 m moves the ZMP of the project's robot by 0.152 m with the CoM still: more than
// the half-width of the feet, and the ramp needs most of the sole forward and backward.
TEST(PushTable, OwnRobotHoldsTwo30NPushesOnTheElbows) {
  expectHeld(own(), true, 90.0, PushSite::kElbows);   // sideways: the far foot must stay loaded
  expectHeld(own(), true, 225.0, PushSite::kElbows);  // diagonal: the largest sole motion
  expectHeld(own(), false, 0.0, PushSite::kElbows);   // forward: the toe line
}

TEST(PushTable, Jvrc1HoldsTwo30NPushesOnTheElbows) {
  expectHeld(jvrc(), true, 45.0, PushSite::kElbows);  // the case the 1 cm margin missed
}

TEST(PushTable, WithoutTheStabilizerTheForwardPushTopplesTheRobot) {
  const PushResult off = push(own(), true, 0.0, false);
  EXPECT_TRUE(off.fell) << "tilt " << off.max_tilt_rad;
}

TEST(PushTable, ForcesSitAtShoulderHeightAndOnBothElbows) {
  PushCase c;
  c.direction_deg = 90.0;
  const std::vector<ExternalForce> shoulder = pushForces(own(), c);
  ASSERT_EQ(shoulder.size(), 1u);
  EXPECT_NEAR(shoulder[0].f.y(), 40.0, 1e-9);
  EXPECT_NEAR(shoulder[0].f.x(), 0.0, 1e-9);
  c.site = PushSite::kElbows;
  const std::vector<ExternalForce> elbows = pushForces(own(), c);
  ASSERT_EQ(elbows.size(), 2u);
  EXPECT_NE(elbows[0].link, elbows[1].link);
}

}  // namespace
}  // namespace proprio
