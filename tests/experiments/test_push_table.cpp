// A representative part of the standing-push table (issue 8; the whole table:
// build/experiments/proprio_push_table): the project's robot in the paper's posture, a 30 N push
// at shoulder height from the side, ramped over 0.5 s and held 2 s. Without the stabilizer it
// topples; with it the robot stays up. Measured on the plant's true state.
#include <gtest/gtest.h>

#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/push_table.h"
#include "support/test_support.h"

namespace proprio {
namespace {

PushResult sidePush(const RobotModel& robot, bool stabilizer) {
  PushCase c;
  c.site = PushSite::kShoulder;
  c.force_N = 30.0;
  c.direction_deg = 90.0;
  c.hold_s = 2.0;
  c.stabilizer = stabilizer;
  c.posture = paperPosture(robot);
  return runPush(robot, c);
}

TEST(PushTable, TheStabilizerHoldsASidePushThatToppleTheRobotWithoutIt) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  const PushResult off = sidePush(robot, false);
  const PushResult on = sidePush(robot, true);
  RecordProperty("tilt_off_deg", std::to_string(off.max_tilt_rad * 180 / M_PI));
  RecordProperty("tilt_on_deg", std::to_string(on.max_tilt_rad * 180 / M_PI));
  RecordProperty("sole_on_mm", std::to_string(on.max_sole_motion_m * 1e3));
  EXPECT_TRUE(off.fell) << "tilt " << off.max_tilt_rad;
  EXPECT_FALSE(on.fell);
  EXPECT_LT(on.max_tilt_rad, 0.06);
  EXPECT_LT(on.max_sole_motion_m, 0.015);
}

TEST(PushTable, ForcesSitAtShoulderHeightAndOnBothElbows) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PushCase c;
  c.direction_deg = 90.0;
  const std::vector<ExternalForce> shoulder = pushForces(robot, c);
  ASSERT_EQ(shoulder.size(), 1u);
  EXPECT_NEAR(shoulder[0].f.y(), 40.0, 1e-9);
  EXPECT_NEAR(shoulder[0].f.x(), 0.0, 1e-9);
  c.site = PushSite::kElbows;
  const std::vector<ExternalForce> elbows = pushForces(robot, c);
  ASSERT_EQ(elbows.size(), 2u);
  EXPECT_NE(elbows[0].link, elbows[1].link);
}

}  // namespace
}  // namespace proprio
