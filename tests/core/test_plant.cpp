// The simulation plant: standing, pushed, welded, reproducible, any robot the loader accepts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "proprio/core/mesh_query.h"
#include "proprio/core/multibody.h"
#include "proprio/core/plant.h"
#include "proprio/core/sensor_log.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const RobotModel& ownModel() {
  static const RobotModel model = loadUrdf(test::ownModelUrdf());
  return model;
}

const RobotModel& jvrc() { return test::jvrcRobot(); }

// Sum of the foot force/torque sensors' forces, in W, using the true state for the sensor frames.
struct FootSum {
  const Plant& plant;
  Multibody mb{plant.robot()};
  MultibodyWorkspace ws{mb};

  Eigen::Vector3d operator()(const SensorFrame& s) {
    setState(mb, ws, plant.trueState());
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < s.wrenches.size(); ++k) {
      const Frame& f = plant.robot().frame(plant.layout().force_sensors[k].frame);
      const Eigen::Matrix3d R_WS = (calcBodyPose(mb, ws, f.body) * f.X_BF).linear();
      sum += R_WS * s.wrenches[k].f_S;
    }
    return sum;
  }
};

double weight(const RobotModel& r) { return r.totalMass() * 9.81; }

std::string sci(double v) {
  std::ostringstream out;
  out << std::scientific << v;
  return out.str();
}

TEST(Plant, LayoutOfTheOwnModel) {
  Plant plant(ownModel(), PlantConfig{});
  ASSERT_EQ(plant.layout().joints.size(), 37u);
  ASSERT_EQ(plant.layout().force_sensors.size(), 2u);
  EXPECT_EQ(plant.layout().force_sensors[0].name, "r_foot_ft_sensor");
  EXPECT_EQ(plant.layout().force_sensors[1].name, "l_foot_ft_sensor");
  EXPECT_EQ(plant.layout().imu_frame, "imu_link");
  EXPECT_EQ(plant.robot().bodies[plant.footBodies()[0]].name, "r_foot_link");
  EXPECT_DOUBLE_EQ(plant.time(), 0.0);
}

// The plant's own feet (the 1 mm sink, instantaneous readings) and a scenario's default (rubber
// soles, period-mean sensors).
std::vector<std::pair<std::string, PlantConfig>> soles() {
  PlantConfig rubber;
  rubber.contact.sole_modulus = PlantContact::kRubberModulus;
  rubber.period_mean_sensors = true;
  return {{"sink", PlantConfig{}}, {"rubber, period means", rubber}};
}

TEST(Plant, StandsTenSecondsWithoutDriftAndCarriesItsWeight) {
  for (const auto& [name, config] : soles()) {
    SCOPED_TRACE(name);
    Plant plant(ownModel(), config);
    FootSum sum{plant};
    const Eigen::Vector3d p0 = plant.trueState().X_WB.translation();
    EXPECT_NEAR(p0.z(), 0.0, 2.0);  // placed, not flung
    const double W = weight(ownModel());
    SensorFrame s;
    double max_drift = 0, max_force_error = 0;
    while (plant.time() < 10.0) {
      plant.step(&s, nullptr);
      max_drift = std::max(max_drift, (plant.trueState().X_WB.translation() - p0).norm());
      if (std::lround(s.t * 200) % 20 == 0)
        max_force_error = std::max(max_force_error, std::abs(sum(s).z() - W) / W);
    }
    std::printf("%s: drift %.3g m, largest |sum Fz - m g| / m g %.3g\n", name.c_str(), max_drift,
                max_force_error);
    EXPECT_LT(max_drift, 1e-3);
    EXPECT_LT(max_force_error, 5e-3);
    // The IMU reads gravity as specific force, upward, at rest.
    EXPECT_NEAR(s.imu.a_I.norm(), 9.81, 0.01);
  }
}

// 25 N on the right hand, applied where a pusher moving along f meets the hand's cover: the
// first point at which the line through the middle of the hand's mesh, along f, enters it (at the
// zero posture the plant starts in, its root level).
ExternalForce pushOnHand() {
  static const ExternalForce push = [] {
    ExternalForce e;
    e.link = "r_hand_link";
    e.f = Eigen::Vector3d(12.0, -8.0, -20.0);
    e.start = 0.5;
    e.ramp = 0.5;
    const RobotModel& robot = ownModel();
    const Frame& frame = robot.frame(e.link);
    const TriangleMesh& mesh = robot.bodies[frame.body].mesh_B;
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
    const Eigen::Matrix3d R_RB =
        robot.bodyPosesInRoot(Eigen::VectorXd::Zero(robot.dof()))[frame.body].linear();
    std::vector<LineCrossing> hits;
    MeshQuery(mesh).crossLine(box.center(), R_RB.transpose() * e.f.normalized(), &hits);
    const auto in =
        std::find_if(hits.begin(), hits.end(), [](const LineCrossing& c) { return c.entering; });
    if (in == hits.end()) throw std::runtime_error("the push line misses r_hand_link's cover");
    e.p_L = frame.X_BF.inverse() * in->p;
    return e;
  }();
  return push;
}

TEST(Plant, ExternalForceShowsInTheFeet) {
  for (auto [name, config] : soles()) {
    SCOPED_TRACE(name);
    config.contacts = {pushOnHand()};
    Plant plant(ownModel(), config);
    FootSum sum{plant};
    SensorFrame s;
    TruthFrame truth;
    plant.step(&s, &truth);
    EXPECT_TRUE(truth.contacts.empty());
    const Eigen::Vector3d before = sum(s);
    while (plant.time() < 4.0) plant.step(&s, &truth);
    ASSERT_EQ(truth.contacts.size(), 1u);
    const Eigen::Vector3d f = pushOnHand().f;
    EXPECT_TRUE(truth.contacts[0].f_W.isApprox(f, 1e-12));
    EXPECT_EQ(plant.robot().bodies[truth.contacts[0].body].name, "r_hand_link");
    const Eigen::Vector3d change = sum(s) - before;
    std::printf("%s: |foot-load change + f| / |f| %.3g\n", name.c_str(),
                (change + f).norm() / f.norm());
    EXPECT_LT((change + f).norm(), 0.01 * f.norm()) << "change " << change.transpose();
  }
}

// The floor is a contact model, not a weld: under a moderate push the feet stay where they are;
// a hard one makes the robot slip or tip, and the base travels.
struct Pushed {
  double foot_travel = 0;  // largest horizontal travel of a foot, m
  double base_travel = 0;  // horizontal travel of the base, m
  double tilt = 0;         // rotation of the base, rad
};

Pushed pushBase(double force_N) {
  PlantConfig config;
  ExternalForce e;
  e.link = "base_link";
  e.f = Eigen::Vector3d(force_N, 0.0, 0.0);
  e.start = 0.2;
  e.end = 1.2;
  e.ramp = 0.2;
  config.contacts = {e};
  Plant plant(ownModel(), config);
  Multibody mb(plant.robot());
  MultibodyWorkspace ws(mb);
  const auto feet = [&] {
    setState(mb, ws, plant.trueState());
    std::vector<Eigen::Vector3d> p;
    for (int b : plant.footBodies()) p.push_back(calcBodyPose(mb, ws, b).translation());
    return p;
  };
  const Eigen::Isometry3d X0 = plant.trueState().X_WB;
  const std::vector<Eigen::Vector3d> feet0 = feet();
  SensorFrame s;
  while (plant.time() < 1.2) plant.step(&s, nullptr);
  const Eigen::Isometry3d X1 = plant.trueState().X_WB;
  const std::vector<Eigen::Vector3d> feet1 = feet();
  Pushed r;
  for (size_t k = 0; k < feet0.size(); ++k)
    r.foot_travel = std::max(r.foot_travel, (feet1[k] - feet0[k]).head<2>().norm());
  r.base_travel = (X1.translation() - X0.translation()).head<2>().norm();
  r.tilt = Eigen::AngleAxisd(X0.linear().transpose() * X1.linear()).angle();
  return r;
}

TEST(Plant, CompliantFeetHoldAModeratePushAndGiveWayToAHardOne) {
  const Pushed held = pushBase(20.0);
  RecordProperty("foot_travel_20N_m", sci(held.foot_travel));
  EXPECT_LT(held.foot_travel, 1e-3) << "the feet stick under a 20 N push";
  EXPECT_LT(held.tilt, 0.02);
  const Pushed hard = pushBase(600.0);
  RecordProperty("base_travel_600N_m", sci(hard.base_travel));
  EXPECT_GT(hard.foot_travel, 0.05) << "a 600 N push (1.5 x the weight) makes the feet slip";
  EXPECT_GT(hard.base_travel, 0.1);
}

TEST(Plant, WeldedFeetBalanceGravityAndTheForce) {
  PlantConfig config;
  config.feet = PlantConfig::Feet::kWelded;
  config.contacts = {pushOnHand()};
  Plant plant(ownModel(), config);
  FootSum sum{plant};
  SensorFrame s;
  // The welded robot keeps a small integrator vibration (single samples scatter from 1e-7 to
  // 1e-4 of the weight), so the balance is checked on the mean over the last 0.5 s, to 1e-5.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  while (plant.time() < 4.0) {
    plant.step(&s, nullptr);
    if (s.t >= 3.5) {
      mean += sum(s);
      ++n;
    }
  }
  const Eigen::Vector3d residual =
      mean / n + pushOnHand().f + Eigen::Vector3d(0, 0, -weight(ownModel()));
  RecordProperty("relative_error", sci(residual.norm() / weight(ownModel())));
  EXPECT_LT(residual.norm(), 1e-5 * weight(ownModel())) << residual.transpose();
}

TEST(Plant, SameSeedGivesTheSameLogByteForByte) {
  PlantConfig config;
  config.noise = NoiseConfig::realistic();
  config.contacts = {pushOnHand()};
  config.settle_time = 0.5;
  const auto record = [&](std::uint64_t seed) {
    config.seed = seed;
    Plant plant(ownModel(), config);
    std::vector<SensorFrame> frames;
    plant.run(1.0, &frames, nullptr);
    std::ostringstream out;
    writeSensorLog(out, plant.layout(), frames);
    return out.str();
  };
  const std::string a = record(7), b = record(7), c = record(8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(Plant, RestartGivesTheSameSamplesAsANewPlant) {
  // A sweep keeps one plant per posture and restarts it for each trial: the restarted run (another
  // seed, other forces, joint friction and realistic noise) must be the bits of a new plant's.
  PlantConfig config;
  config.noise = NoiseConfig::realistic();
  config.settle_time = 0.4;
  for (const char* j : {"r_elbow", "r_shoulder_pitch", "l_knee"})
    config.joint_friction[j] = JointFriction{0.1, 0.05, 0.15};
  ExternalForce hand = pushOnHand();
  hand.start = 0.1;
  hand.ramp = 0.2;
  config.seed = 3;
  config.contacts = {hand};
  ExternalForce other;
  other.link = "l_elbow_link";
  other.f = Eigen::Vector3d(0, -15, -5);
  other.start = 0.05;
  other.ramp = 0.1;
  const auto record = [&](Plant* plant) {
    std::vector<SensorFrame> frames;
    std::vector<TruthFrame> truth;
    plant->run(0.4, &frames, &truth);
    std::ostringstream out;
    writeSensorLog(out, plant->layout(), frames);
    for (const TruthFrame& t : truth) {
      out << t.X_WB.translation().transpose() << " " << t.contacts.size();
      for (const ContactTruth& c : t.contacts) out << " " << c.f_W.transpose();
      out << "\n";
    }
    return out.str();
  };
  Plant reused(ownModel(), config);
  const std::string first = record(&reused);
  reused.restart(11, {other});
  EXPECT_EQ(reused.time(), 0.0);
  EXPECT_EQ(reused.config().seed, 11u);
  EXPECT_EQ(reused.integratorStats().steps, 0);
  EXPECT_EQ(reused.integratorStats().realizations, 0);
  const std::string restarted = record(&reused);
  config.seed = 11;
  config.contacts = {other};
  Plant fresh(ownModel(), config);
  EXPECT_EQ(restarted, record(&fresh));
  // The same work too, counted from the run's start: at least a step per control period (80 in
  // 0.4 s), a Newton iteration per step, and the restart's finite-difference Jacobian (one
  // evaluation per state variable, more than the robot's 43 mobilities).
  const PlantIntegratorStats w = reused.integratorStats(), w_fresh = fresh.integratorStats();
  EXPECT_EQ(w.steps, w_fresh.steps);
  EXPECT_EQ(w.realizations, w_fresh.realizations);
  EXPECT_EQ(w.iterations, w_fresh.iterations);
  EXPECT_GE(w.steps, 80);
  EXPECT_GE(w.attempts, w.steps);
  EXPECT_GE(w.iterations, w.steps);
  EXPECT_GT(w.realizations, w.iterations + 43);
  EXPECT_NE(restarted, first);
  // Back to the first trial: the same bits again.
  reused.restart(3, {hand});
  EXPECT_EQ(record(&reused), first);
  // A bad force is refused by name and leaves the plant as it was.
  ExternalForce bad = other;
  bad.link = "no_such_link";
  try {
    reused.restart(5, {bad});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_link"), std::string::npos) << e.what();
  }
  EXPECT_EQ(reused.config().seed, 3u);
  EXPECT_EQ(reused.config().contacts.size(), 1u);
}

// The joints' friction waits for the base's release: the joints come to rest under the PD and
// gravity first, so the frictions start sticking and unloaded, instead of the posture's sag
// breaking every joint loose to creep, stick and slip, through the damped half.
TEST(Plant, JointFrictionWaitsForTheReleaseAndTheSettlingCostsLittleMore) {
  PlantConfig config;
  config.settle_time = 0.5;
  config.posture = {
      {"r_shoulder_pitch", -0.5}, {"l_shoulder_pitch", -0.5}, {"r_elbow", -0.5}, {"l_elbow", -0.5}};
  const Plant plain(ownModel(), config);
  for (const Joint& j : ownModel().joints)
    if (j.type != JointType::kFixed) config.joint_friction[j.name] = JointFriction{0.1, 0.05, 0.15};
  Plant rough(ownModel(), config);
  const PlantIntegratorStats sa = plain.settlingStats(), sb = rough.settlingStats();
  RecordProperty("evaluations_plain", static_cast<int>(sa.realizations));
  RecordProperty("evaluations_friction", static_cast<int>(sb.realizations));
  RecordProperty("jacobians_plain", static_cast<int>(sa.jacobians));
  RecordProperty("jacobians_friction", static_cast<int>(sb.jacobians));
  // At least a step and an evaluation per control period (100 in 0.5 s).
  EXPECT_GE(sb.steps, 100);
  EXPECT_GT(sb.realizations, sb.steps);
  EXPECT_LT(sb.realizations, 1.6 * sa.realizations);
  EXPECT_EQ(rough.integratorStats().steps, 0);
  // Settled: the joints and the base nearly at rest.
  const RobotState x = rough.trueState();
  RecordProperty("max_joint_rate", sci(x.dq.cwiseAbs().maxCoeff()));
  RecordProperty("base_speed", sci(x.v_WB.norm()));
  EXPECT_LT(x.dq.cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT(x.v_WB.norm(), 1e-2);
  // A restart keeps the settling's work: it does not repeat it.
  rough.run(0.1, nullptr, nullptr);
  rough.restart(2, {});
  EXPECT_EQ(rough.settlingStats().steps, sb.steps);
  EXPECT_EQ(rough.settlingStats().realizations, sb.realizations);
}

// The integrator's work sums and subtracts field by field (several runs of a benchmark; a run's
// stretch from its start, Plant::integratorStats).
TEST(PlantIntegratorStats, SumsAndSubtractsFieldByField) {
  PlantIntegratorStats a{1, 2, 3, 4, 5, 6, 7, 8};
  const PlantIntegratorStats b{10, 20, 30, 40, 50, 60, 70, 80};
  a += b;
  EXPECT_EQ(a.steps, 11);
  EXPECT_EQ(a.attempts, 22);
  EXPECT_EQ(a.error_failures, 33);
  EXPECT_EQ(a.convergence_failures, 44);
  EXPECT_EQ(a.realizations, 55);
  EXPECT_EQ(a.iterations, 66);
  EXPECT_EQ(a.jacobians, 77);
  EXPECT_EQ(a.setups, 88);
  (a -= b) -= b;
  EXPECT_EQ(a.steps, -9);
  EXPECT_EQ(a.attempts, -18);
  EXPECT_EQ(a.error_failures, -27);
  EXPECT_EQ(a.convergence_failures, -36);
  EXPECT_EQ(a.realizations, -45);
  EXPECT_EQ(a.iterations, -54);
  EXPECT_EQ(a.jacobians, -63);
  EXPECT_EQ(a.setups, -72);
}

TEST(Plant, LogWrittenAndReadBackGivesTheSameSamples) {
  PlantConfig config;
  config.noise = NoiseConfig::realistic();
  config.settle_time = 0.2;
  Plant plant(ownModel(), config);
  std::vector<SensorFrame> frames;
  plant.run(0.25, &frames, nullptr);
  const std::string path = test::makeTempDir("plant_log") + "/log.csv";
  writeSensorLog(path, plant.layout(), frames);
  const SensorLog log = readSensorLog(path);
  EXPECT_EQ(log.layout.joints, plant.layout().joints);
  ASSERT_EQ(log.frames.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(log.frames[i].t, frames[i].t);
    EXPECT_EQ(log.frames[i].q, frames[i].q);
    EXPECT_EQ(log.frames[i].tau, frames[i].tau);
    EXPECT_EQ(log.frames[i].wrenches[1].tau_S, frames[i].wrenches[1].tau_S);
    EXPECT_EQ(log.frames[i].imu.a_I, frames[i].imu.a_I);
  }
}

TEST(Plant, RealisticNoiseIsSmallAndSeeded) {
  PlantConfig config;
  config.noise = NoiseConfig::realistic();
  config.settle_time = 0.5;
  Plant plant(ownModel(), config);
  SensorFrame s;
  plant.step(&s, nullptr);
  const RobotState x = plant.trueState();
  EXPECT_LT((s.q - x.q).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_NE(s.q, x.q);
}

TEST(Plant, StictionHidesATorqueFromTheMotor) {
  // A static push on the forearm below the elbow's static friction: the elbow holds it by
  // friction, so the elbow's motor torque barely changes.
  const auto elbowTorqueChange = [](bool friction) {
    PlantConfig config;
    config.settle_time = 1.0;
    if (friction) config.joint_friction["r_elbow"] = JointFriction{1.0, 0.1, 3.0};
    ExternalForce e;
    e.link = "r_hand_link";
    e.f = Eigen::Vector3d(5.0, 0, 0);
    e.start = 0.2;
    e.ramp = 0.2;
    config.contacts = {e};
    Plant plant(ownModel(), config);
    const int i = plant.robot().joints[plant.robot().jointIndex("r_elbow")].coordinate;
    SensorFrame s;
    plant.step(&s, nullptr);
    const double before = s.tau[i];
    while (plant.time() < 1.5) plant.step(&s, nullptr);
    return std::abs(s.tau[i] - before);
  };
  const double free = elbowTorqueChange(false), stuck = elbowTorqueChange(true);
  RecordProperty("free", sci(free));
  RecordProperty("stuck", sci(stuck));
  EXPECT_GT(free, 0.3);
  EXPECT_LT(stuck, 0.1 * free);
}

TEST(Plant, Jvrc1StandsThreeSeconds) {
  Plant plant(jvrc(), PlantConfig{});
  FootSum sum{plant};
  const Eigen::Vector3d p0 = plant.trueState().X_WB.translation();
  SensorFrame s;
  while (plant.time() < 3.0) plant.step(&s, nullptr);
  const double drift = (plant.trueState().X_WB.translation() - p0).norm();
  RecordProperty("drift_m", sci(drift));
  RecordProperty("force_error", sci(std::abs(sum(s).z() / weight(jvrc()) - 1.0)));
  EXPECT_LT(drift, 1e-3);
  EXPECT_NEAR(sum(s).z(), weight(jvrc()), 5e-3 * weight(jvrc()));
}

// A foot point's stick/slip transition restarts the implicit integrator only for a tangential
// force jump above PlantContact::jump_tolerance (auto: accuracy x tangential stiffness, hundreds
// of N); smaller jumps are left to its error control. Under a push that makes the feet slip, the
// auto tolerance restarts on none of them and the robot moves as with a restart on every one.
TEST(Plant, FootStickSlipJumpsAreLeftToTheErrorControl) {
  // Returns a Vector3d, not the translation() expression: that would refer into the plant's state.
  const auto run = [](double tolerance, PlantRestarts* restarts) -> Eigen::Vector3d {
    PlantConfig config;
    config.contact.jump_tolerance = tolerance;
    // 600 N forward on the middle of the pelvis cover's back, pushing along its inward normal.
    config.contacts = {test::surfaceForce(ownModel(), "base_link", -Eigen::Vector3d::UnitX(),
                                          Eigen::Vector3d::Zero(), -600.0, 0.0, 0.1, 1e9, 0.1)};
    Plant plant(ownModel(), config);
    SensorFrame s;
    while (plant.time() < 0.5) plant.step(&s, nullptr);
    *restarts = plant.restarts();
    return plant.trueState().X_WB.translation();
  };
  PlantRestarts every, absorbed;
  const Eigen::Vector3d p_every = run(1e-9, &every);
  const Eigen::Vector3d p_absorbed = run(0.0, &absorbed);
  RecordProperty("foot_restarts_every", std::to_string(every.foot));
  RecordProperty("foot_absorbed_auto", std::to_string(absorbed.foot_absorbed));
  RecordProperty("base_difference_m", sci((p_every - p_absorbed).norm()));
  EXPECT_EQ(every.run, 1);
  EXPECT_GT(every.foot, 0) << "the feet slip under 600 N";  // 6 transitions measured
  EXPECT_EQ(every.foot_absorbed, 0);
  EXPECT_EQ(absorbed.foot, 0);
  // Not necessarily as many: the two runs differ within the accuracy, and so may their transitions.
  EXPECT_GT(absorbed.foot_absorbed, 0);
  // Measured 2.1e-5 m apart after 0.4 s of slipping: within the integrator's accuracy (1e-3).
  EXPECT_LT((p_every - p_absorbed).norm(), 1e-3);
  std::printf("foot restarts %ld (every jump) / %ld absorbed (auto); base %.6f m apart\n",
              every.foot, absorbed.foot_absorbed, (p_every - p_absorbed).norm());
}

TEST(Plant, BadConfigurationsAreRejectedByName) {
  PlantConfig config;
  config.joint_friction["no_such_joint"] = JointFriction{};
  EXPECT_THROW(Plant(ownModel(), config), std::invalid_argument);
  config = PlantConfig{};
  config.joint_friction["r_elbow"] = JointFriction{2.0, 0.0, 1.0};
  try {
    Plant plant(ownModel(), config);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("r_elbow"), std::string::npos) << e.what();
  }
  config = PlantConfig{};
  ExternalForce e = pushOnHand();
  e.end = 0.2;
  config.contacts = {e};
  EXPECT_THROW(Plant(ownModel(), config), std::invalid_argument);
  config = PlantConfig{};
  config.contact.jump_tolerance = -1.0;
  EXPECT_THROW(Plant(ownModel(), config), std::invalid_argument);
}

TEST(ExternalForce, ProfileRampsAndTurns) {
  ExternalForce e;
  e.f = Eigen::Vector3d(10, 0, 0);
  e.turns = true;
  e.turn_to = Eigen::Vector3d(0, 0, -10);
  e.start = 1.0;
  e.end = 3.0;
  e.ramp = 0.5;
  EXPECT_EQ(e.at(0.9), Eigen::Vector3d::Zero());
  EXPECT_FALSE(e.active(3.1));
  EXPECT_TRUE(e.at(1.25).isApprox(0.5 * (e.f + 0.125 * (e.turn_to - e.f))));
  EXPECT_TRUE(e.at(2.0).isApprox(Eigen::Vector3d(5, 0, -5)));
}

}  // namespace
}  // namespace proprio
