// The observer against the simulation plant (ground truth from the simulator): static contacts on
// many links of the project's robot and of JVRC-1, pushing and pulling; no false detection in
// 10 s of realistic noise; the paper's HRP-4 elbow-friction failure and the robust remedy.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "proprio/core/multibody.h"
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

// Rubber soles, the new user's observer (momentum residual, model at the period's midpoint),
// at rest under realistic noise. The stiff soles leave the standing robot creeping by a few
// microradians per second (the hip pitch joints 10-16 urad in 3 s), so joints cross encoder counts
// (4.8e-5 rad), which the sink-soled robot never does at rest. A count crossing is a step of res
// in the reading, a pulse lp res / T in the reported rate (lp the 50 Hz low-pass's gain per
// sample), a momentum error M_f,j lp res / T in the base force rows (M_f,j = m dc/dq_j, the
// joint's column of the linear momentum) and, through the momentum observer's gain, a force
// K lp res / T |M_f,j| in the sample of the crossing (1.0 N per hip pitch joint; the mirrored
// hips cross together). The run with counts resolved (encoder_resolution 0, every other draw the
// same, the same trajectory) meets the test above's margin; the difference between the runs is
// the crossings' derived response, and the budget of both stays below the threshold.
TEST(ObserverSim, RubberSolesAtRestEncoderCountsAreTheOnlyExcess) {
  const RobotModel& robot = ownRobot();
  ObserverConfig oc;
  oc.residual = ObserverConfig::Residual::kMomentum;
  oc.model_at_midpoint = true;
  PlantConfig pc;
  pc.contact.sole_modulus = PlantContact::kRubberModulus;
  pc.noise = NoiseConfig::realistic();
  pc.seed = 11;
  // Session 7's auto DCM gain on rubber, 1 / (omega L) = 3.3, at which the standing robot creeps
  // across counts; at today's 0.75 / (omega L) it stands still (this run: no crossing, largest
  // |f| 2.426 N, the resolved run's figure).
  pc.stabilizer.dcm_gain = 3.3;
  PlantConfig resolved = pc;
  resolved.noise.encoder_resolution = 0.0;
  const NoiseFigures nf = pc.noise.figures();
  const double T = 1.0 / pc.rate, res = nf.encoder_resolution;
  const double lp = 1.0 - std::exp(-2.0 * M_PI * nf.velocity_cutoff * T);
  Plant plant(robot, pc), plant_r(robot, resolved);
  Observer obs(robot, plant.layout(), oc), obs_r(robot, plant_r.layout(), oc);
  // The base force rows of M at the standing posture: M_f,j = m dc/dq_j (3 x n).
  Multibody mb(robot, oc.gravity);
  MultibodyWorkspace ws(mb);
  setState(mb, ws, plant.trueState());
  const int n = robot.dof();
  Eigen::MatrixXd M_f(3, n);
  Eigen::VectorXd unit = Eigen::VectorXd::Zero(mb.nv()), Mv(mb.nv());
  for (int j = 0; j < n; ++j) {
    unit[6 + j] = 1.0;
    multiplyByM(mb, ws, unit, &Mv);
    unit[6 + j] = 0.0;
    M_f.col(j) = Mv.segment<3>(3);
  }
  // The excess the quantization error eps = q_read - q predicts (the layout's joint order is the
  // coordinates'): the plant's rate filter e += lp (d eps / T - e), the momentum error M_f e, the
  // momentum observer r += K T (M_f (e - e_prev) / T - r). One count crossing of joint j peaks at
  // K lp res / T |M_f,j| in its sample.
  Eigen::VectorXd eps = Eigen::VectorXd::Zero(n), eps_prev = eps, e = eps, e_prev = eps;
  Eigen::Vector3d predicted = Eigen::Vector3d::Zero();
  const double KT = std::min(1.0, oc.momentum_gain * T);
  SensorFrame frame, frame_r;
  int detected = 0, crossings = 0;
  double worst = 0, worst_r = 0, excess_max = 0, predicted_max = 0, miss = 0;
  bool first = true;
  while (plant.time() < 10.0) {
    plant.step(&frame, nullptr);
    plant_r.step(&frame_r, nullptr);
    const Estimate& est = obs.update(frame);
    const Estimate& est_r = obs_r.update(frame_r);
    ASSERT_EQ(frame.t, frame_r.t);
    eps = frame.q - frame_r.q;
    if (!first) {
      crossings += static_cast<int>(std::lround((eps - eps_prev).cwiseAbs().sum() / res));
      e_prev = e;
      e += lp * ((eps - eps_prev) / T - e);
      predicted += KT * (M_f * (e - e_prev) / T - predicted);
    }
    first = false;
    eps_prev = eps;
    const Eigen::Vector3d excess = est.f_W - est_r.f_W;
    miss = std::max(miss, (excess - predicted).norm());
    excess_max = std::max(excess_max, excess.norm());
    predicted_max = std::max(predicted_max, predicted.norm());
    detected += est.detected;
    worst = std::max(worst, est.f_W.norm());
    worst_r = std::max(worst_r, est_r.f_W.norm());
  }
  const int hip = robot.joints[robot.jointIndex("r_hip_pitch")].coordinate;
  std::printf(
      "rubber soles at rest, momentum residual at the midpoint: largest |f| %.3f N, counts "
      "resolved %.3f N (threshold %.3f N); %d count crossings, excess over the resolved run "
      "%.3f N, predicted from the counts %.3f N, largest difference %.3f N; a hip pitch count "
      "%.3f N\n",
      worst, worst_r, obs.threshold(), crossings, excess_max, predicted_max, miss,
      oc.momentum_gain * lp * res / T * M_f.col(hip).norm());
  EXPECT_EQ(detected, 0);
  EXPECT_LT(worst_r, 0.5 * obs.threshold());
  EXPECT_GT(crossings, 0);
  EXPECT_GT(predicted_max, 0.5);
  EXPECT_LT(miss, 0.05 * predicted_max);
  EXPECT_LT(worst_r + predicted_max, obs.threshold());
}

// The same settings over several noise draws, with the standstill calibration a robot gets before
// an experiment (ObserverConfig::tare_time). Without it the largest |f| at rest is mostly the
// run's sensor bias (the F/T offsets, 0.5 N per sensor and axis, and the accelerometer bias,
// 0.02 m/s^2 times the robot's mass: 1.07 N per axis), and on rubber soles one count crossing of
// the hips adds 2 N: over 40 draws, 5 s each, 22 exceed half the threshold on rubber (10 on the
// sink soles), none is detected, the largest is 5.05 N. The calibration removes the bias and
// leaves the noise and the crossings after the window (40 draws, a 0.5 s window: largest 2.81 N).
TEST(ObserverSim, RubberSolesAtRestCalibratedStaysUnderHalfTheThreshold) {
  const RobotModel& robot = ownRobot();
  ObserverConfig oc;
  oc.residual = ObserverConfig::Residual::kMomentum;
  oc.model_at_midpoint = true;
  oc.tare_time = 0.5;
  for (int seed : {11, 12, 13}) {
    PlantConfig pc;
    pc.contact.sole_modulus = PlantContact::kRubberModulus;
    pc.noise = NoiseConfig::realistic();
    pc.seed = static_cast<std::uint64_t>(seed);
    Plant plant(robot, pc);
    Observer obs(robot, plant.layout(), oc);
    SensorFrame frame;
    int detected = 0, samples = 0;
    double worst = 0;
    while (plant.time() < 3.0) {
      plant.step(&frame, nullptr);
      const Estimate& e = obs.update(frame);
      detected += e.detected;
      if (obs.calibrating()) continue;
      ++samples;
      worst = std::max(worst, e.f_W.norm());
    }
    std::printf(
        "rubber soles at rest, seed %d, calibrated %.1f s: largest |f| %.3f N on %d samples "
        "(threshold %.3f N), %d detections\n",
        seed, oc.tare_time, worst, samples, obs.threshold(), detected);
    EXPECT_EQ(detected, 0);
    EXPECT_GT(samples, 400);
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
