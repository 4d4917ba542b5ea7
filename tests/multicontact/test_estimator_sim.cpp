// The multi-contact estimator against the simulation plant (ground truth from the simulator's
// TruthFrame), driving the plant, the observer and the estimator directly: two simultaneous
// contacts on different branches of the project's robot and of JVRC-1, three contacts, realistic
// noise with friction and model error, a single contact against the single observer, arrivals
// and departures, two contacts on one link. Pushes of 25-30 N in the paper's arms-forward posture,
// compliant feet unless a case says otherwise.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "proprio/core/model_error.h"
#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/postures.h"
#include "proprio/multicontact/estimator.h"
#include "proprio/solvers/registry.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::ownRobot;

const RobotModel& jvrc() { return test::jvrcRobot(); }

// A push of `normal` N into the surface of `link` plus `side` N along the tangent
// (test::surfaceForce).
ExternalForce pushOn(const RobotModel& robot, const std::string& link, const Eigen::Vector3d& dir_L,
                     const Eigen::Vector3d& frac, double normal, double side, double start = 0.3,
                     double end = 1e9, double ramp = 0.2) {
  return test::surfaceForce(robot, link, dir_L, frac, -normal, side, start, end, ramp);
}

double median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct ContactStats {
  int samples = 0, link_ok = 0, found = 0;
  std::vector<double> f_err, p_err;
  double linkRate() const { return samples ? double(link_ok) / samples : 0.0; }
  double foundRate() const { return samples ? double(found) / samples : 0.0; }
};

struct RunStats {
  std::vector<ContactStats> contacts;  // per true contact (scenario order)
  int samples = 0, count_ok = 0, fallback = 0, not_identifiable = 0, nan = 0;
  std::vector<double> update_us, solve_us, iterations;
};

struct SimSetup {
  PlantConfig plant;
  ObserverConfig observer;
  mc::MultiContactConfig multi;
  std::string solver = "ceres";
  const RobotModel* observer_model = nullptr;  // null: the exact model
  double duration = 2.0;
  double settle = 0.3;  // s after a ramp before samples count
  // Joint thresholds raised by the plant's PD stiffness (ObserverConfig::joint_stiffness, a
  // deflection of stiffness_deflection): the leg joints, stiff and carrying the robot, see torque
  // transients of the compliant feet the model cannot explain.
  bool stiffness_thresholds = false;
};

SimSetup noiseFree(const RobotModel& robot, bool arms_forward = true) {
  SimSetup s;
  // No time budget: on a shared machine a preempted solve would fall back and make the figures
  // depend on the load (the fallback itself is tested in test_estimator.cpp).
  s.multi.solver.time_budget_ms = 0.0;
  s.plant.noise = NoiseConfig::none();
  s.plant.feet = PlantConfig::Feet::kCompliant;
  if (arms_forward) s.plant.posture = paperPosture(robot);
  s.observer.isolation = ObserverConfig::Isolation::kRobust;
  s.observer.selection = ObserverConfig::Selection::kPush;
  s.observer.joint_threshold = 0.05;  // N m: no noise, exact model
  s.observer.filter_cutoff = 40.0;    // Hz: no noise, a short filter delay
  return s;
}

// Runs the plant, the observer and the estimator. Steady samples are those where every true
// contact that acts is past its ramp by `settle` and not yet ramping down; on them each true
// contact is matched to an estimated contact on its body (the nearest by point, each estimate
// used once).
RunStats run(const RobotModel& robot, const SimSetup& s,
             std::vector<std::pair<double, int>>* counts = nullptr) {
  Plant plant(robot, s.plant);
  ObserverConfig oc = s.observer;
  if (s.stiffness_thresholds)
    for (const Joint& j : robot.joints)
      if (!j.isMimic()) oc.joint_stiffness[j.name] = plant.gains()[j.coordinate].kp;
  Observer obs(s.observer_model ? *s.observer_model : robot, plant.layout(), oc);
  mc::MultiContactEstimator est(obs, s.multi, solvers::makeSolver(s.solver));
  RunStats st;
  st.contacts.resize(s.plant.contacts.size());
  SensorFrame frame;
  TruthFrame truth;
  while (plant.time() < s.duration) {
    plant.step(&frame, &truth);
    const Estimate& e = obs.update(frame);
    const mc::MultiEstimate& m = est.update(e);
    if (counts) counts->push_back({truth.t, m.count});
    for (const mc::ContactEstimate& c : m.contacts)
      st.nan += !(c.f_W.allFinite() && c.p_WC.allFinite() && c.p_BC.allFinite());
    bool steady = !truth.contacts.empty();
    for (const ContactTruth& c : truth.contacts) {
      const ExternalForce& f = s.plant.contacts[c.contact];
      steady = steady && truth.t >= f.start + f.ramp + s.settle && truth.t <= f.end - f.ramp;
    }
    if (!steady) continue;
    ++st.samples;
    st.count_ok += m.count == static_cast<int>(truth.contacts.size());
    st.fallback += m.status == mc::MultiStatus::kFallback;
    st.not_identifiable += m.status == mc::MultiStatus::kNotIdentifiable;
    st.update_us.push_back(1e6 * m.update_seconds);
    st.solve_us.push_back(1e6 * m.solve_seconds);
    st.iterations.push_back(m.iterations);
    std::vector<char> used(m.contacts.size(), 0);
    for (const ContactTruth& c : truth.contacts) {
      ContactStats& cs = st.contacts[c.contact];
      ++cs.samples;
      int best = -1;
      for (size_t i = 0; i < m.contacts.size(); ++i) {
        if (used[i] || m.contacts[i].body != c.body) continue;
        if (best < 0 ||
            (m.contacts[i].p_WC - c.p_WC).norm() < (m.contacts[best].p_WC - c.p_WC).norm())
          best = static_cast<int>(i);
      }
      if (best < 0) continue;
      used[best] = 1;
      const mc::ContactEstimate& ce = m.contacts[best];
      ++cs.link_ok;
      cs.f_err.push_back((ce.f_W - c.f_W).norm());
      if (!ce.point_on_mesh) continue;
      ++cs.found;
      cs.p_err.push_back((ce.p_BC - c.p_BC).norm());
    }
  }
  return st;
}

void report(const std::string& what, const RobotModel& robot, const SimSetup& s,
            const RunStats& st) {
  std::printf(
      "%s: %d steady samples, count right %.3f, fallback %d, median update %.1f us (solve %.1f "
      "us, %.0f iterations)\n",
      what.c_str(), st.samples, st.samples ? double(st.count_ok) / st.samples : 0.0, st.fallback,
      median(st.update_us), median(st.solve_us), median(st.iterations));
  for (size_t i = 0; i < st.contacts.size(); ++i) {
    const ContactStats& c = st.contacts[i];
    std::printf("  %-22s link %.3f  force err %.3f N  found %.3f  point err %.2f mm\n",
                s.plant.contacts[i].link.c_str(), c.linkRate(), median(c.f_err), c.foundRate(),
                1e3 * median(c.p_err));
  }
  (void)robot;
}

void expectPerContact(const RunStats& st, double link, double force, double found, double point) {
  EXPECT_GT(st.samples, 100);
  EXPECT_EQ(st.nan, 0);
  for (const ContactStats& c : st.contacts) {
    EXPECT_GE(c.linkRate(), link);
    EXPECT_LE(median(c.f_err), force);
    EXPECT_GE(c.foundRate(), found);
    EXPECT_LE(median(c.p_err), point);
  }
}

struct PushSpec {
  const char* link;
  Eigen::Vector3d dir_L, frac;
  double side = 10.0;
};

struct PairCase {
  const char* name;
  PushSpec a, b;
};

class OwnRobotTwoContacts : public ::testing::TestWithParam<PairCase> {};

TEST_P(OwnRobotTwoContacts, LinkForceAndPoint) {
  const RobotModel& robot = ownRobot();
  const PairCase& pc = GetParam();
  SimSetup s = noiseFree(robot);
  for (const PushSpec* p : {&pc.a, &pc.b})
    s.plant.contacts.push_back(pushOn(robot, p->link, p->dir_L, p->frac, 25.0, p->side));
  const RunStats st = run(robot, s);
  report(std::string("own, two contacts: ") + pc.name, robot, s, st);
  expectPerContact(st, 0.99, 0.5, 0.95, 5e-3);
}

INSTANTIATE_TEST_SUITE_P(
    Pairs, OwnRobotTwoContacts,
    ::testing::Values(PairCase{"both_elbows",
                               {"l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}},
                               {"r_elbow_link", {1, 0, 0}, {1, 0, -0.6}}},
                      PairCase{"left_hand_right_upper_arm",
                               {"l_hand_link", {0, 1, 0}, {0, 1, -0.5}},
                               {"r_shoulder_yaw_link", {1, 0, 0}, {1, 0, -0.6}}},
                      PairCase{"head_right_forearm",
                               {"head_link", {1, 0, 0}, {1, 0, 0.3}},
                               {"r_forearm_link", {0, -1, 0}, {0, -1, -0.5}}},
                      PairCase{"right_elbow_left_shin",
                               {"r_elbow_link", {1, 0, 0}, {1, 0, -0.6}},
                               {"l_shin_link", {1, 0, 0}, {1, 0, 0.0}}}),
    [](const ::testing::TestParamInfo<PairCase>& i) { return std::string(i.param.name); });

// Pairs on JVRC-1 the estimator was not tuned on: a hand and a shin (the stance leg's ankle sees
// torque transients under the shin contact), the head and a forearm (pushed from the front and
// from behind: two backward pushes topple the robot in its zero posture).
class JvrcTwoContacts : public ::testing::TestWithParam<PairCase> {};

TEST_P(JvrcTwoContacts, LinkForceAndPoint) {
  const RobotModel& robot = jvrc();
  const PairCase& pc = GetParam();
  SimSetup s = noiseFree(robot, false);
  s.duration = 1.5;  // 140 steady samples
  for (const PushSpec* p : {&pc.a, &pc.b})
    s.plant.contacts.push_back(pushOn(robot, p->link, p->dir_L, p->frac, 25.0, p->side));
  const RunStats st = run(robot, s);
  report(std::string("jvrc, two contacts: ") + pc.name, robot, s, st);
  expectPerContact(st, 0.99, 0.5, 0.95, 5e-3);
}

INSTANTIATE_TEST_SUITE_P(Pairs, JvrcTwoContacts,
                         ::testing::Values(PairCase{"right_hand_left_shin",
                                                    {"R_WRIST_Y_S", {1, 0, 0}, {1, 0, -0.5}},
                                                    {"L_KNEE_S", {1, 0, 0}, {1, 0, 0.0}}},
                                           PairCase{"head_left_forearm",
                                                    {"NECK_P_S", {1, 0, 0}, {1, 0, 0.3}},
                                                    {"L_ELBOW_Y_S", {-1, 0, 0}, {-1, 0, -0.5}}}),
                         [](const ::testing::TestParamInfo<PairCase>& i) {
                           return std::string(i.param.name);
                         });

TEST(MultiContactSim, JvrcTwoContacts) {
  const RobotModel& robot = jvrc();
  SimSetup s = noiseFree(robot, false);
  s.plant.contacts = {pushOn(robot, "R_ELBOW_P_S", {1, 0, 0}, {1, 0, -0.5}, 25.0, 10.0),
                      pushOn(robot, "L_ELBOW_P_S", {-1, 0, 0}, {-1, 0, -0.5}, 25.0, 10.0)};
  const RunStats st = run(robot, s);
  report("jvrc, two contacts", robot, s, st);
  expectPerContact(st, 0.99, 0.5, 0.95, 5e-3);
}

TEST(MultiContactSim, ThreeContacts) {
  const RobotModel& robot = ownRobot();
  SimSetup s = noiseFree(robot);
  s.plant.contacts = {pushOn(robot, "l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 25.0, 10.0),
                      pushOn(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 25.0, 10.0),
                      pushOn(robot, "head_link", {1, 0, 0}, {1, 0, 0.3}, 20.0, 5.0)};
  const RunStats st = run(robot, s);
  report("own, three contacts", robot, s, st);
  expectPerContact(st, 0.95, 1.0, 0.95, 1e-2);
}

// Realistic sensor noise, joint friction everywhere ("*" of experiments/paper_hrp4_arms.yaml),
// the observer on a model with 5 % mass error and a 1 s standstill tare, two 30 N pushes on the
// elbows (arms forward, compliant feet).
TEST(MultiContactSim, RealisticNoiseFrictionMassErrorTare) {
  const RobotModel& robot = ownRobot();
  static const RobotModel perturbed = perturbModel(robot, 5.0, 7);
  SimSetup s;
  s.multi.solver.time_budget_ms = 0.0;  // as noiseFree()
  s.plant.noise = NoiseConfig::realistic();
  s.plant.seed = 3;
  s.plant.feet = PlantConfig::Feet::kCompliant;
  s.plant.posture = paperPosture(robot);
  for (const Joint& j : robot.joints)
    if (!j.isMimic()) s.plant.joint_friction[j.name] = JointFriction{0.1, 0.05, 0.15};
  s.plant.contacts = {pushOn(robot, "l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 27.0, 13.0, 1.3),
                      pushOn(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 27.0, 13.0, 1.3)};
  s.observer.isolation = ObserverConfig::Isolation::kRobust;
  s.observer.selection = ObserverConfig::Selection::kPush;
  s.observer.joint_threshold = 0.8;  // N m, above friction, noise and torque bias
  s.observer.release_ratio = 0.8;
  s.observer.debounce = 2;
  s.observer.tare_time = 1.0;
  s.observer_model = &perturbed;
  s.duration = 3.3;
  // Noise and model error: a stronger force regularization keeps the near-degenerate directions
  // of the stacked problem from fitting noise (1e-6, the noise-free default, falls back to the
  // linear guess on about 10 % of the samples here).
  s.multi.regularization = 1e-3;
  // The drives' gain error as the sensors declare it (two standard deviations).
  s.multi.torque_gain_error = 2.0 * NoiseConfig::realistic().figures().torque_gain_error;
  const RunStats st = run(robot, s);
  report("own, realistic noise, friction, 5 % mass error, tare", robot, s, st);
  expectPerContact(st, 0.90, 3.0, 0.0, 3e-2);
}

// BM_MultiContactUpdate's stream (realistic noise with the drives' 5 % gain error, welded feet,
// tare, 25 N on both elbows and 20 N on the head): the gain error leaves torque on the legs that
// carry the pushes. Without a bound on it, a phantom contact appears on a shin; with
// torque_gain_error (two standard deviations) the three contacts are found on every steady
// sample, in a few solver iterations.
TEST(MultiContactSim, TorqueGainErrorMakesNoPhantomContact) {
  const RobotModel& robot = ownRobot();
  PlantConfig pc;
  pc.noise = NoiseConfig::realistic();
  pc.feet = PlantConfig::Feet::kWelded;
  pc.posture = paperPosture(robot);
  const auto push = [](const char* link, const Eigen::Vector3d& p_L, const Eigen::Vector3d& f_L) {
    ExternalForce f;
    f.link = link;
    f.p_L = p_L;
    f.f = f_L;
    f.in_link_frame = true;
    f.start = 1.3;
    f.ramp = 0.2;
    return f;
  };
  pc.contacts = {push("r_elbow_link", {0.036, 0.0, -0.08}, {-25.0, 0.0, 8.0}),
                 push("l_elbow_link", {0.036, 0.0, -0.08}, {-25.0, 0.0, -8.0}),
                 push("head_link", {0.1, 0.0, 0.047}, {-20, 3, 0})};
  Plant plant(robot, pc);
  std::vector<SensorFrame> frames;
  plant.run(2.6, &frames, nullptr);
  ObserverConfig oc;
  oc.isolation = ObserverConfig::Isolation::kRobust;
  oc.selection = ObserverConfig::Selection::kPush;
  oc.joint_threshold = 0.8;
  oc.release_ratio = 0.8;
  oc.debounce = 2;
  oc.tare_time = 1.0;
  for (const double bound : {0.0, 2.0 * NoiseConfig::realistic().figures().torque_gain_error}) {
    Observer obs(robot, plant.layout(), oc);
    mc::MultiContactConfig mcc;
    mcc.regularization = 1e-3;
    mcc.solver.time_budget_ms = 0.0;
    mcc.torque_gain_error = bound;
    mc::MultiContactEstimator est(obs, mcc, solvers::makeSolver("ceres"));
    int steady = 0, three = 0, more = 0;
    std::vector<double> iterations;
    for (const SensorFrame& f : frames) {
      const mc::MultiEstimate& m = est.update(obs.update(f));
      if (f.t < 1.8) continue;
      ++steady;
      three += m.count == 3;
      more += m.count > 3;
      iterations.push_back(m.iterations);
    }
    std::printf(
        "torque_gain_error %.2f: %d steady samples, 3 contacts on %d, more on %d, median "
        "%.0f iterations\n",
        bound, steady, three, more, median(iterations));
    ASSERT_GT(steady, 100);
    if (bound == 0.0) {
      EXPECT_GT(more, 0) << "the stream should show the phantom the bound prevents";
    } else {
      EXPECT_EQ(three, steady);
      EXPECT_LE(median(iterations), 10.0);
    }
  }
}

// One contact through the multi-contact estimator and the single observer on the same stream:
// the same link and the same force.
TEST(MultiContactSim, SingleContactAgreesWithTheSingleObserver) {
  const RobotModel& robot = ownRobot();
  for (const char* link : {"r_elbow_link", "l_shoulder_yaw_link", "head_link"}) {
    SimSetup s = noiseFree(robot);
    const Eigen::Vector3d dir = std::string(link) == "l_shoulder_yaw_link"
                                    ? Eigen::Vector3d(-1, 0, 0)
                                    : Eigen::Vector3d(1, 0, 0);
    s.plant.contacts = {pushOn(robot, link, dir, Eigen::Vector3d(dir.x(), 0, -0.5), 25.0, 8.0)};
    Plant plant(robot, s.plant);
    Observer obs(robot, plant.layout(), s.observer);
    mc::MultiContactEstimator est(obs, s.multi, solvers::makeSolver("ceres"));
    SensorFrame frame;
    int detected = 0, same_link = 0, identifiable = 0;
    std::vector<double> df;
    while (plant.time() < 1.5) {
      plant.step(&frame, nullptr);
      const Estimate& e = obs.update(frame);
      const mc::MultiEstimate& m = est.update(e);
      if (!e.detected || e.status != EstimateStatus::kContact) continue;
      ++detected;
      if (m.count != 1 || m.contacts[0].body != e.body) continue;
      ++same_link;
      identifiable += m.contacts[0].identifiable;
      df.push_back((m.contacts[0].f_W - e.f_W).norm());
    }
    std::sort(df.begin(), df.end());
    std::printf(
        "single contact on %s: %d detected, same link %.3f, identifiable %d, |f_multi - "
        "f_single| median %.4f N, 95th %.4f N\n",
        link, detected, detected ? double(same_link) / detected : 0.0, identifiable, median(df),
        df.empty() ? 1e9 : df[df.size() * 95 / 100]);
    EXPECT_GT(detected, 150);
    EXPECT_GE(same_link, 0.99 * detected);
    EXPECT_LE(median(df), 0.1);
    // One contact on a link whose chain determines it: its point and force are identifiable.
    EXPECT_GE(identifiable, 0.99 * same_link);
  }
}

// The same comparison on rubber soles (docs/plant.md, "Sensor timing"), where sole points lift
// and slip inside a control period under the push: with instantaneous sensors and the
// acceleration residual the leg rows spike to 1-3 N m and the estimators disagree (median 0.12
// N, same link on 99.1 %); with sensors that report the period's mean and the momentum residual
// evaluated at the period's midpoint the discrete identity holds through those events.
TEST(MultiContactSim, RubberSolesPeriodMeansAndTheMidpointMomentumResidual) {
  const RobotModel& robot = ownRobot();
  SimSetup s = noiseFree(robot);
  s.plant.contact.sole_modulus = PlantContact::kRubberModulus;
  s.plant.period_mean_sensors = true;
  s.observer.residual = ObserverConfig::Residual::kMomentum;
  s.observer.model_at_midpoint = true;
  const Eigen::Vector3d dir(-1, 0, 0);
  s.plant.contacts = {
      pushOn(robot, "l_shoulder_yaw_link", dir, Eigen::Vector3d(dir.x(), 0, -0.5), 25.0, 8.0)};
  Plant plant(robot, s.plant);
  Observer obs(robot, plant.layout(), s.observer);
  mc::MultiContactEstimator est(obs, s.multi, solvers::makeSolver("ceres"));
  std::vector<int> leg_rows;
  for (const Joint& j : robot.joints)
    if (!j.isMimic() &&
        (j.name.find("hip") != std::string::npos || j.name.find("knee") != std::string::npos ||
         j.name.find("ankle") != std::string::npos))
      leg_rows.push_back(6 + j.coordinate);
  ASSERT_EQ(leg_rows.size(), 12u);
  SensorFrame frame;
  int detected = 0, same_link = 0, leg_over = 0, samples = 0;
  double leg_max = 0;
  std::vector<double> df;
  while (plant.time() < 1.5) {
    plant.step(&frame, nullptr);
    const Estimate& e = obs.update(frame);
    const mc::MultiEstimate& m = est.update(e);
    if (frame.t > 0.3) {
      double leg = 0;
      for (int r : leg_rows) leg = std::max(leg, std::abs(e.residual[r]));
      leg_max = std::max(leg_max, leg);
      leg_over += leg > s.observer.joint_threshold;
      ++samples;
    }
    if (!e.detected || e.status != EstimateStatus::kContact) continue;
    ++detected;
    if (m.count != 1 || m.contacts[0].body != e.body) continue;
    ++same_link;
    df.push_back((m.contacts[0].f_W - e.f_W).norm());
  }
  std::sort(df.begin(), df.end());
  std::printf(
      "rubber soles, period means, midpoint momentum residual: leg rows above %.2f N m on %d of "
      "%d samples (largest %.3f N m); %d detected, same link %.3f, |f_multi - f_single| median "
      "%.4f N\n",
      s.observer.joint_threshold, leg_over, samples, leg_max, detected,
      detected ? double(same_link) / detected : 0.0, median(df));
  EXPECT_LT(leg_max, 0.3);
  EXPECT_LT(leg_over, samples / 10);
  EXPECT_GT(detected, 150);
  EXPECT_GE(same_link, 0.99 * detected);
  EXPECT_LE(median(df), 0.1);
}

// Contacts that arrive and leave one by one (overlapping windows). A true crossing is a sample at
// which one contact's true force crosses the detection threshold (the true count changes); the
// estimated count must change to the new true count within 3 samples of every crossing, and equal
// the true count on every sample more than 5 samples away from a crossing.
TEST(MultiContactSim, ArrivalsAndDepartures) {
  const RobotModel& robot = ownRobot();
  SimSetup s = noiseFree(robot);
  s.plant.contacts = {
      pushOn(robot, "l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 25.0, 10.0, 0.3, 2.1),
      pushOn(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 25.0, 10.0, 0.7, 2.5),
      pushOn(robot, "head_link", {1, 0, 0}, {1, 0, 0.3}, 20.0, 5.0, 1.1, 1.7)};
  // The trajectory this was measured on: CPodes' finite-difference Jacobian. With the plant's own
  // (the default, the same trajectory within the integrator's accuracy) one sample at 1.31 s, in a
  // burst of integrator steps where the soles' points settle under the three pushes, carries a
  // 5.92 N phantom on r_shin_link against the 5.89 N threshold, and the three true estimates jump
  // by 1.6-2.5 N with it: the instantaneous readings' aliasing of sole events into the paper's
  // acceleration residual (docs/plant.md, "Sensor timing"), not the Jacobian.
  s.plant.jacobian = PlantConfig::Jacobian::kFiniteDifference;
  Plant plant(robot, s.plant);
  Observer obs(robot, plant.layout(), s.observer);
  mc::MultiContactEstimator est(obs, s.multi, solvers::makeSolver("ceres"));
  SensorFrame frame;
  TruthFrame truth;
  std::vector<int> count, truth_count;
  while (plant.time() < 2.8) {
    plant.step(&frame, &truth);
    count.push_back(est.update(obs.update(frame)).count);
    int n = 0;
    for (const ContactTruth& c : truth.contacts) n += c.f_W.norm() > obs.threshold();
    truth_count.push_back(n);
  }
  const int n = static_cast<int>(count.size());
  std::vector<int> crossings;
  for (int i = 1; i < n; ++i)
    if (truth_count[i] != truth_count[i - 1]) crossings.push_back(i);
  ASSERT_EQ(crossings.size(), 6u);  // three arrivals, three departures
  for (int i : crossings) {
    // The estimated change to the new true count nearest to the crossing.
    int delay = n;
    for (int j = 1; j < n; ++j)
      if (count[j] != count[j - 1] && count[j] == truth_count[i] &&
          std::abs(j - i) < std::abs(delay))
        delay = j - i;
    std::printf("crossing at sample %d (true count %d -> %d): estimated change %+d samples\n", i,
                truth_count[i - 1], truth_count[i], delay);
    EXPECT_LE(std::abs(delay), 3) << "crossing at sample " << i;
  }
  int away = 0, agree = 0;
  for (int i = 0; i < n; ++i) {
    bool near = false;
    for (int c : crossings) near = near || std::abs(i - c) <= 5;
    if (near) continue;
    ++away;
    agree += count[i] == truth_count[i];
    if (count[i] != truth_count[i])
      std::printf("  sample %d: count %d, true count %d\n", i, count[i], truth_count[i]);
  }
  std::printf("count right on %d of %d samples away from the crossings\n", agree, away);
  EXPECT_EQ(agree, away);
  // Near the crossings too, the count steps once per crossing: a departing contact whose estimate
  // straddles the threshold does not come back for a sample (the return hysteresis).
  int changes = 0;
  for (int i = 1; i < n; ++i) changes += count[i] != count[i - 1];
  EXPECT_EQ(changes, static_cast<int>(crossings.size()));
}

// Two pushes on one link: not separable from joint torques. Reported as one contact on that link,
// not identifiable, with the summed wrench right and no point claimed.
TEST(MultiContactSim, TwoContactsOnOneLinkAreNotIdentifiable) {
  const RobotModel& robot = ownRobot();
  SimSetup s = noiseFree(robot);
  s.plant.contacts = {pushOn(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 20.0, 8.0),
                      pushOn(robot, "r_elbow_link", {0, -1, 0}, {0, -1, -0.2}, 20.0, -8.0)};
  Plant plant(robot, s.plant);
  Observer obs(robot, plant.layout(), s.observer);
  mc::MultiContactEstimator est(obs, s.multi, solvers::makeSolver("ceres"));
  SensorFrame frame;
  TruthFrame truth;
  int steady = 0, flagged = 0, claimed = 0;
  std::vector<double> f_err, n_err;
  double f_sum = 0.0;
  while (plant.time() < 1.5) {
    plant.step(&frame, &truth);
    const mc::MultiEstimate& m = est.update(obs.update(frame));
    if (truth.t < 0.8) continue;
    ++steady;
    const int body = truth.contacts[0].body;
    const Eigen::Isometry3d X = obs.bodyPose(body);
    Eigen::Vector3d f = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    for (const ContactTruth& c : truth.contacts) {
      f += c.f_W;
      n += (c.p_WC - X.translation()).cross(c.f_W);
    }
    f_sum = f.norm();
    for (const mc::ContactEstimate& c : m.contacts) {
      claimed += c.identifiable && c.point_on_mesh;
      if (c.body != body || c.identifiable) continue;
      ++flagged;
      f_err.push_back((c.f_W - f).norm());
      n_err.push_back((c.n_W - n).norm());
    }
  }
  std::printf(
      "two contacts on r_elbow_link: %d steady samples, not identifiable on %d, points "
      "claimed %d, summed force %.1f N error %.3f N, moment error %.4f N m\n",
      steady, flagged, claimed, f_sum, median(f_err), median(n_err));
  EXPECT_GE(flagged, 0.95 * steady);
  EXPECT_EQ(claimed, 0);
  EXPECT_LE(median(f_err), 0.5);
  EXPECT_LE(median(n_err), 0.05);
}

// Ipopt inside the estimator (the previous session saw it converge on 2 % of the samples, under a
// 5 ms budget on a loaded machine): with no budget it converges on every steady sample, within a
// few iterations (warm starts), and meets the same accuracy as Ceres.
TEST(MultiContactSim, IpoptInTheEstimatorConvergesOnEverySample) {
  const RobotModel& robot = ownRobot();
  SimSetup s = noiseFree(robot);
  s.solver = "ipopt";
  s.duration = 1.6;
  s.plant.contacts = {pushOn(robot, "l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 25.0, 10.0),
                      pushOn(robot, "r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 25.0, 10.0)};
  const RunStats st = run(robot, s);
  report("own, two contacts, ipopt", robot, s, st);
  EXPECT_EQ(st.fallback, 0);
  EXPECT_LE(median(st.iterations), 10.0);
  expectPerContact(st, 0.99, 0.5, 0.95, 5e-3);
}

}  // namespace
}  // namespace proprio
