// The observer against the simulation plant (ground truth from the simulator): static contacts on
// many links of the project's robot and of JVRC-1, pushing and pulling; no false detection in
// 10 s of realistic noise; the paper's HRP-4 elbow-friction failure and the robust remedy.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::ownRobot;

const RobotModel& jvrc() { return test::jvrcRobot(); }

using test::surfaceForce;

struct Stats {
  int samples = 0;   // steady samples with the contact on
  int detected = 0;  // of those, detected
  int link_ok = 0;   // detected with the right link
  int found = 0;     // detected, right link, point found
  std::vector<double> f_err, p_err;
  int false_detections = 0;        // detected while no force acts
  std::vector<std::string> links;  // wrongly reported links (first few)

  double median(std::vector<double> v) const {
    if (v.empty()) return 1e9;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  double linkRate() const { return detected ? double(link_ok) / detected : 0.0; }
  double foundRate() const { return detected ? double(found) / detected : 0.0; }
};

// Runs the plant for `duration` s and the observer on its samples. Samples count from
// start + ramp + settle (the observer's filters settled) while the force is on.
Stats run(const RobotModel& robot, const PlantConfig& plant_config, const ObserverConfig& config,
          double duration, double settle = 0.3) {
  Plant plant(robot, plant_config);
  Observer obs(robot, plant.layout(), config);
  Stats s;
  SensorFrame frame;
  TruthFrame truth;
  while (plant.time() < duration) {
    plant.step(&frame, &truth);
    const Estimate& e = obs.update(frame);
    if (truth.contacts.empty()) {
      s.false_detections += e.detected;
      continue;
    }
    const ExternalForce& f = plant_config.contacts[truth.contacts[0].contact];
    if (truth.t < f.start + f.ramp + settle || truth.t > f.end - f.ramp) continue;
    const ContactTruth& c = truth.contacts[0];
    ++s.samples;
    if (!e.detected) continue;
    ++s.detected;
    s.f_err.push_back((e.f_W - c.f_W).norm());
    if (e.body != c.body) {
      if (s.links.size() < 3 && e.body >= 0) s.links.push_back(robot.bodies[e.body].name);
      continue;
    }
    ++s.link_ok;
    if (!e.point_found) continue;
    ++s.found;
    s.p_err.push_back((e.p_BC - c.p_BC).norm());
  }
  return s;
}

void report(const std::string& what, const Stats& s) {
  std::printf(
      "%-40s samples %4d detected %4d link %.3f found %.3f f_err %.3f N p_err %.4f mm%s%s\n",
      what.c_str(), s.samples, s.detected, s.linkRate(), s.foundRate(), s.median(s.f_err),
      1e3 * s.median(s.p_err),
      s.links.empty() ? "" : " wrong: ", s.links.empty() ? "" : s.links.front().c_str());
}

struct SimCase {
  const char* link;
  Eigen::Vector3d dir_L, frac;
  bool push;
  double side = 10.0;  // N, tangential (joint torque) part of the force
};

/// "r_elbow_link_push_0": the link, push or pull, and the case's index (a link appears twice).
std::string caseName(const ::testing::TestParamInfo<SimCase>& i) {
  return std::string(i.param.link) + (i.param.push ? "_push_" : "_pull_") + std::to_string(i.index);
}

void expectStaticContact(const RobotModel& robot, const SimCase& c, const std::string& name) {
  PlantConfig pc;
  pc.noise = NoiseConfig::none();
  pc.feet = PlantConfig::Feet::kCompliant;
  pc.contacts = {surfaceForce(robot, c.link, c.dir_L, c.frac, c.push ? -25.0 : 25.0, c.side)};
  ObserverConfig oc;
  oc.selection = c.push ? ObserverConfig::Selection::kPush : ObserverConfig::Selection::kPull;
  oc.isolation = ObserverConfig::Isolation::kRobust;
  const Stats s = run(robot, pc, oc, 2.0);
  report(name + " " + c.link + (c.push ? " push" : " pull"), s);
  EXPECT_GT(s.samples, 100);
  EXPECT_EQ(s.detected, s.samples);
  EXPECT_GE(s.linkRate(), 0.99);
  EXPECT_LT(s.median(s.f_err), 0.5);
  EXPECT_GE(s.foundRate(), 0.95);
  EXPECT_LT(s.median(s.p_err), 5e-3);
  EXPECT_EQ(s.false_detections, 0);
}

class OwnRobotContact : public ::testing::TestWithParam<SimCase> {};

TEST_P(OwnRobotContact, LinkForceAndPoint) { expectStaticContact(ownRobot(), GetParam(), "own"); }

INSTANTIATE_TEST_SUITE_P(
    Links, OwnRobotContact,
    ::testing::Values(SimCase{"r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, true},
                      SimCase{"r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, false},
                      SimCase{"l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, true},
                      SimCase{"l_elbow_link", {0, 1, 0}, {0, 1, -0.6}, false},
                      SimCase{"r_shoulder_roll_link", {0, -1, 0}, {0, -1, 0.8}, true, 25.0},
                      SimCase{"r_shoulder_roll_link", {0, -1, 0}, {0, -1, 0.8}, false},
                      SimCase{"r_shoulder_yaw_link", {1, 0, 0}, {1, 0, -0.6}, false},
                      SimCase{"r_shoulder_yaw_link", {1, 0, 0}, {1, 0, -0.6}, true},
                      SimCase{"l_shoulder_roll_link", {0, 1, 0}, {0, 1, 0.8}, false, 25.0},
                      SimCase{"l_shoulder_roll_link", {0, 1, 0}, {0, 1, 0.8}, true},
                      SimCase{"l_shoulder_yaw_link", {-1, 0, 0}, {-1, 0, -0.5}, true},
                      SimCase{"l_shoulder_yaw_link", {-1, 0, 0}, {-1, 0, -0.5}, false},
                      SimCase{"r_forearm_link", {1, 0, 0}, {1, 0, -0.5}, false},
                      SimCase{"r_forearm_link", {0, -1, 0}, {0, -1, -0.5}, true},
                      SimCase{"r_hand_link", {0, -1, 0}, {0, -1, -0.5}, true},
                      SimCase{"r_hand_link", {1, 0, 0}, {1, 0, -0.5}, false},
                      SimCase{"head_link", {1, 0, 0}, {1, 0, 0.3}, true},
                      SimCase{"head_link", {0, 1, 0}, {0, 1, 0.5}, false},
                      SimCase{"r_thigh_link", {1, 0, 0}, {1, 0, -0.5}, true},
                      SimCase{"r_thigh_link", {0, -1, 0}, {0, -1, -0.5}, false}),
    caseName);

class JvrcContact : public ::testing::TestWithParam<SimCase> {};

TEST_P(JvrcContact, LinkForceAndPoint) { expectStaticContact(jvrc(), GetParam(), "jvrc"); }

INSTANTIATE_TEST_SUITE_P(Links, JvrcContact,
                         ::testing::Values(SimCase{"R_ELBOW_P_S", {1, 0, 0}, {1, 0, -0.5}, true},
                                           SimCase{"R_ELBOW_P_S", {1, 0, 0}, {1, 0, -0.5}, false},
                                           SimCase{"NECK_P_S", {1, 0, 0}, {1, 0, 0.3}, false},
                                           SimCase{"L_ELBOW_P_S", {-1, 0, 0}, {-1, 0, -0.5}, false},
                                           SimCase{"NECK_P_S", {1, 0, 0}, {1, 0, 0.3}, true},
                                           SimCase{"R_HIP_Y_S", {1, 0, 0}, {1, 0, 0.0}, false},
                                           SimCase{
                                               "R_SHOULDER_Y_S", {0, -1, 0}, {0, -1, -0.5}, true}),
                         caseName);

// Realistic sensor noise and compliant feet, no contact, default configuration: nothing detected
// in 10 s, with either residual.
TEST(ObserverSim, NoFalseDetectionWithRealisticNoise) {
  PlantConfig pc;
  pc.noise = NoiseConfig::realistic();
  pc.seed = 11;
  for (auto residual :
       {ObserverConfig::Residual::kAcceleration, ObserverConfig::Residual::kMomentum}) {
    ObserverConfig oc;
    oc.residual = residual;
    Plant plant(ownRobot(), pc);
    Observer obs(ownRobot(), plant.layout(), oc);
    SensorFrame frame;
    int detected = 0;
    double worst = 0.0;
    while (plant.time() < 10.0) {
      plant.step(&frame, nullptr);
      const Estimate& e = obs.update(frame);
      detected += e.detected;
      worst = std::max(worst, e.f_W.norm());
    }
    std::printf("noise, %s residual: largest |f| %.3f N (threshold %.3f N), %d detections\n",
                residual == ObserverConfig::Residual::kMomentum ? "momentum" : "acceleration",
                worst, obs.threshold(), detected);
    EXPECT_EQ(detected, 0);
    EXPECT_LT(worst, 0.5 * obs.threshold());
  }
}

// The paper's HRP-4 experiment: static friction in the elbow hides the elbow torque of a push on
// the elbow link. The paper's isolation reports the shoulder; the robust one, told the elbow's
// friction, searches the successors' meshes with a line from the uncorrupted rows and reports the
// elbow.
TEST(ObserverSim, ElbowFrictionPaperFailsRobustRecovers) {
  const RobotModel& robot = ownRobot();
  PlantConfig pc;
  pc.noise = NoiseConfig::none();
  pc.feet = PlantConfig::Feet::kCompliant;
  pc.joint_friction["r_elbow"] = JointFriction{2.0, 0.0, 4.0};
  pc.contacts = {surfaceForce(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, -25.0, 10.0)};
  ObserverConfig oc;
  oc.selection = ObserverConfig::Selection::kPush;
  {
    Plant plant(robot, pc);
    Observer paper(robot, plant.layout(), oc);
    SensorFrame frame;
    TruthFrame truth;
    int samples = 0, shoulder = 0;
    double elbow_residual = 0.0;
    while (plant.time() < 2.0) {
      plant.step(&frame, &truth);
      const Estimate& e = paper.update(frame);
      if (truth.t < 0.8) continue;
      ++samples;
      shoulder +=
          e.detected && e.body >= 0 && robot.bodies[e.body].name.rfind("r_shoulder", 0) == 0;
      elbow_residual =
          std::max(elbow_residual,
                   std::abs(e.residual[6 + robot.joints[robot.jointIndex("r_elbow")].coordinate]));
    }
    std::printf("elbow friction, paper: shoulder on %d of %d samples, |tau_delta elbow| <= %.3f\n",
                shoulder, samples, elbow_residual);
    EXPECT_GE(shoulder, 0.99 * samples);
  }
  oc.isolation = ObserverConfig::Isolation::kRobust;
  oc.joint_friction["r_elbow"] = 4.0;
  const Stats s = run(robot, pc, oc, 2.0);
  report("elbow friction, robust", s);
  EXPECT_GE(s.linkRate(), 0.99);
  EXPECT_GE(s.foundRate(), 0.95);
  EXPECT_LT(s.median(s.p_err), 5e-3);
}

}  // namespace
}  // namespace proprio
