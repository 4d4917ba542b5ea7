// Scenario files: parsing, validation against the robot, and every refusal's message.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <string>

#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/scenario.h"
#include "proprio/solvers/registry.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const RobotModel& robot() {
  static const RobotModel model = [] {
    LoadOptions o;
    o.load_meshes = false;
    return loadUrdf(test::ownModelUrdf(), o);
  }();
  return model;
}

const char* kGood = R"(robot:
  urdf: robot.urdf
  packages: {meshes: ../meshes}
  posture: {r_elbow: -0.5, l_knee: 0.6}
simulation:
  duration: 4.0
  rate: 200
  seed: 7
  feet: welded
  joint_friction:
    "*": {coulomb: 0.1, static: 0.2}
    r_elbow: {coulomb: 1.0, viscous: 0.2, static: 2.0}
  model_error: 5
sensors:
  noise: {preset: realistic, torque_noise: 0.05}
contacts:
  - link: r_elbow_link
    point: [0, -0.03, -0.08]
    force: [0, -20, 0]
    start: 1.0
    end: 3.0
    ramp: 0.5
    turn_to: [0, -10, -15]
  - name: push
    link: l_elbow_link
    point: [0.03, 0, -0.08]
    force: [-30, 0, 0]
    frame: link
    start: 1.5
    end: 2.5
observer:
  threshold: 1.5%
  isolation: paper
  filter_cutoff: 30
  joint_thresholds: {r_elbow: 0.3}
observer_variants:
  - {name: paper}
  - {name: robust, isolation: robust, threshold: 8}
)";

// The same robot with its link covers: the contact-point checks need them.
const RobotModel& meshedRobot() {
  static const RobotModel model = loadUrdf(test::ownModelUrdf());
  return model;
}

Scenario parse(const std::string& yaml) { return parseScenarioString(yaml, "s.yaml", "/base"); }

/// The message of the ScenarioError that parsing (and validating) `yaml` throws.
std::string refusal(const std::string& yaml) {
  try {
    Scenario sc = parse(yaml);
    validateScenario(&sc, robot());
  } catch (const ScenarioError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted:\n" << yaml;
  return "";
}

/// kGood with the first occurrence of `from` replaced by `to`.
std::string edit(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

// JVRC-1 names its foot sensors rfsensor and lfsensor: a scenario that lists none gets what the
// simulation plant detects on its own (one function for both), not a refusal.
TEST(Scenario, FootSensorsOfJvrc1AreTheOnesThePlantDetects) {
  LoadOptions o;
  o.packages["jvrc_description"] = test::jvrcPackageDir();
  const RobotModel jvrc = loadUrdf(test::jvrcUrdf(), o);
  Scenario sc = parse("robot:\n  urdf: " + test::jvrcUrdf() +
                      "\n  packages: {jvrc_description: " + test::jvrcPackageDir() +
                      "}\n  posture: {R_KNEE: 0.6, L_KNEE: 0.6}\nsimulation: {duration: 1.0}\n");
  validateScenario(&sc, jvrc);
  ASSERT_EQ(sc.robot.force_sensors.size(), 2u);
  EXPECT_EQ(sc.robot.force_sensors[0].link, "rfsensor");
  EXPECT_EQ(sc.robot.force_sensors[1].link, "lfsensor");
  PlantConfig pc;
  pc.posture = sc.robot.posture;
  const Plant plant(jvrc, pc);
  ASSERT_EQ(plant.layout().force_sensors.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(sc.robot.force_sensors[i].name, plant.layout().force_sensors[i].name);
    EXPECT_EQ(sc.robot.force_sensors[i].link, plant.layout().force_sensors[i].frame);
  }
  // A fixed-base robot has no feet to detect: still refused, with the hint.
  LoadOptions fixed = o;
  fixed.floating_base = false;
  Scenario bare = parse("robot:\n  urdf: " + test::jvrcUrdf() + "\nsimulation: {duration: 1.0}\n");
  try {
    validateScenario(&bare, loadUrdf(test::jvrcUrdf(), fixed));
    ADD_FAILURE() << "a fixed-base robot without force sensors accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("no robot.force_sensors given"), std::string::npos)
        << e.what();
  }
}

TEST(Scenario, ParsesEveryKey) {
  Scenario sc = parse(kGood);
  validateScenario(&sc, robot());
  EXPECT_EQ(sc.robot.urdf, "/base/robot.urdf");
  EXPECT_EQ(sc.robot.packages.at("meshes"), "/meshes");
  EXPECT_DOUBLE_EQ(sc.robot.posture.at("r_elbow"), -0.5);
  ASSERT_EQ(sc.robot.force_sensors.size(), 2u);  // the project model's defaults
  EXPECT_EQ(sc.robot.force_sensors[0].link, "r_foot_ft_sensor");
  EXPECT_EQ(sc.robot.imu_link, "imu_link");
  EXPECT_DOUBLE_EQ(sc.simulation.duration, 4.0);
  EXPECT_EQ(sc.simulation.seed, 7u);
  EXPECT_EQ(sc.simulation.feet, ScenarioSimulation::Feet::kWelded);
  EXPECT_DOUBLE_EQ(sc.simulation.joint_friction.at("r_elbow").static_friction, 2.0);
  EXPECT_DOUBLE_EQ(sc.simulation.model_error, 5.0);
  EXPECT_EQ(sc.sensors.noise, ScenarioSensors::Noise::kRealistic);
  EXPECT_DOUBLE_EQ(sc.sensors.noise_overrides.at("torque_noise"), 0.05);
  ASSERT_EQ(sc.contacts.size(), 2u);
  EXPECT_EQ(sc.contacts[0].name, "r_elbow_link");
  EXPECT_TRUE(sc.contacts[0].turn_to.has_value());
  EXPECT_FALSE(sc.contacts[0].in_link_frame);
  EXPECT_TRUE(sc.contacts[1].in_link_frame);
  EXPECT_EQ(sc.contacts[1].name, "push");
  ASSERT_EQ(sc.variants.size(), 2u);
  EXPECT_EQ(sc.variants[1].name, "robust");
  EXPECT_EQ(*sc.variants[1].observer.isolation, "robust");
  EXPECT_DOUBLE_EQ(*sc.variants[1].observer.threshold_abs, 8.0);
  EXPECT_FALSE(sc.variants[1].observer.threshold_ratio.has_value());
  EXPECT_DOUBLE_EQ(*sc.variants[0].observer.threshold_ratio, 0.015);
  EXPECT_DOUBLE_EQ(*sc.variants[1].observer.filter_cutoff, 30.0);  // inherited
  EXPECT_EQ(sc.lines.at("contacts[1].link"), 25);

  const PlantConfig pc = toPlantConfig(sc, robot());
  EXPECT_EQ(pc.contacts.size(), 2u);
  EXPECT_TRUE(pc.contacts[0].turns);
  EXPECT_EQ(pc.noise.preset, NoiseConfig::Preset::kRealistic);
  EXPECT_DOUBLE_EQ(*pc.noise.torque_noise, 0.05);
  EXPECT_DOUBLE_EQ(pc.joint_friction.at("r_elbow").coulomb, 1.0);
  EXPECT_DOUBLE_EQ(pc.joint_friction.at("l_knee").coulomb, 0.1);  // from "*"
  EXPECT_EQ(pc.feet, PlantConfig::Feet::kWelded);
  EXPECT_EQ(sc.simulation.soles, ScenarioSimulation::Soles::kRubber);
  EXPECT_DOUBLE_EQ(pc.contact.sole_modulus, PlantContact::kRubberModulus);  // rubber by default
  EXPECT_TRUE(pc.period_mean_sensors);
  const Scenario sink = parse(edit("feet: welded", "feet: welded\n  soles: sink"));
  EXPECT_DOUBLE_EQ(toPlantConfig(sink, robot()).contact.sole_modulus, 0.0);
  const ObserverConfig oc = toObserverConfig(sc.variants[1].observer, 200.0);
  EXPECT_EQ(oc.isolation, ObserverConfig::Isolation::kRobust);
  EXPECT_DOUBLE_EQ(oc.threshold_abs, 8.0);
  EXPECT_DOUBLE_EQ(oc.joint_thresholds.at("r_elbow"), 0.3);
  EXPECT_DOUBLE_EQ(oc.rate, 200.0);
}

TEST(Scenario, DefaultsFitANewUserAndTheStabilizerSwitches) {
  const std::string minimal =
      "robot: {urdf: " + test::ownModelUrdf() + "}\nsimulation: {duration: 1.0}\n";
  Scenario sc = parse(minimal);
  validateScenario(&sc, robot());
  const ObserverConfig oc = toObserverConfig(sc.variants[0].observer, 200.0);
  EXPECT_EQ(oc.isolation, ObserverConfig::Isolation::kRobust);
  EXPECT_EQ(oc.selection, ObserverConfig::Selection::kPush);
  // The paper's acceleration residual on the default rubber soles with period-mean sensors; the
  // momentum residual's midpoint model follows the sensors.
  EXPECT_EQ(oc.residual, ObserverConfig::Residual::kAcceleration);
  EXPECT_TRUE(oc.model_at_midpoint);
  EXPECT_TRUE(toPlantConfig(sc, robot()).period_mean_sensors);
  EXPECT_DOUBLE_EQ(toPlantConfig(sc, robot()).contact.sole_modulus, PlantContact::kRubberModulus);
  Scenario instant = parse(minimal + "sensors: {period_means: false}\n");
  validateScenario(&instant, robot());
  EXPECT_FALSE(toPlantConfig(instant, robot()).period_mean_sensors);
  EXPECT_FALSE(toObserverConfig(instant.variants[0].observer, 200.0).model_at_midpoint);
  Scenario named = parse(minimal + "observer: {residual: acceleration, midpoint: false}\n" +
                         "observer_variants: [{name: m, residual: momentum, midpoint: true}]\n");
  EXPECT_EQ(toObserverConfig(named.observer, 200.0).residual,
            ObserverConfig::Residual::kAcceleration);
  EXPECT_FALSE(toObserverConfig(named.observer, 200.0).model_at_midpoint);
  ASSERT_EQ(named.variants.size(), 1u);
  EXPECT_EQ(toObserverConfig(named.variants[0].observer, 200.0).residual,
            ObserverConfig::Residual::kMomentum);
  EXPECT_TRUE(toObserverConfig(named.variants[0].observer, 200.0).model_at_midpoint);
  EXPECT_TRUE(toPlantConfig(sc, robot()).stabilizer.enabled);
  Scenario off = parse("robot: {urdf: " + test::ownModelUrdf() +
                       "}\nsimulation: {duration: 1.0, stabilizer: false}\n");
  validateScenario(&off, robot());
  EXPECT_FALSE(toPlantConfig(off, robot()).stabilizer.enabled);
  // The paper's file names the paper's settings.
  Scenario paper =
      parseScenarioFile(std::string(PROPRIO_SOURCE_DIR) + "/experiments/paper_sim_elbows.yaml");
  const ObserverConfig po = toObserverConfig(paper.variants[0].observer, 200.0);
  EXPECT_EQ(po.isolation, ObserverConfig::Isolation::kPaper);
  EXPECT_EQ(po.selection, ObserverConfig::Selection::kPull);
  EXPECT_EQ(po.residual, ObserverConfig::Residual::kAcceleration);
  EXPECT_EQ(paper.simulation.soles, ScenarioSimulation::Soles::kSink);
  EXPECT_FALSE(paper.sensors.period_means);
}

TEST(Scenario, PaperScenariosAreValid) {
  for (const char* name : {"paper_sim_elbows.yaml", "paper_hrp4_arms.yaml", "two_elbows.yaml",
                           "three_contacts.yaml", "two_contacts_hrp4.yaml"}) {
    Scenario sc = parseScenarioFile(std::string(PROPRIO_SOURCE_DIR) + "/experiments/" + name);
    EXPECT_NO_THROW(validateScenario(&sc, robot())) << name;
    // With the covers, so every shipped contact point is on its link's surface and exposed.
    Scenario meshed = parseScenarioFile(std::string(PROPRIO_SOURCE_DIR) + "/experiments/" + name);
    EXPECT_NO_THROW(validateScenario(&meshed, meshedRobot())) << name;
  }
}

/// The message of the ScenarioError that validating `yaml` against `model` throws ("" if none).
std::string refusalOn(const std::string& yaml, const RobotModel& model) {
  try {
    Scenario sc = parse(yaml);
    validateScenario(&sc, model);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

/// The first "[x, y, z]" after `marker` in `text`, as numbers.
Eigen::Vector3d vectorAfter(const std::string& text, const std::string& marker) {
  const size_t at = text.find(marker);
  EXPECT_NE(at, std::string::npos) << text;
  Eigen::Vector3d v = Eigen::Vector3d::Constant(std::nan(""));
  if (at != std::string::npos)
    std::sscanf(text.c_str() + at + marker.size(), " [%lf, %lf, %lf]", &v.x(), &v.y(), &v.z());
  return v;
}

std::string pointText(const Eigen::Vector3d& p) {
  std::ostringstream os;
  os << std::setprecision(17) << "[" << p.x() << ", " << p.y() << ", " << p.z() << "]";
  return os.str();
}

// A point off its link's surface is refused, naming the distance and the nearest surface point,
// and that point is then accepted: the hint is one a user can paste.
TEST(Scenario, RefusesAContactPointOffItsLinksSurfaceWithTheNearestOne) {
  const std::string off = edit("point: [0, -0.03, -0.08]", "point: [0, -0.09, -0.08]");
  const std::string msg = refusalOn(off, meshedRobot());
  EXPECT_NE(msg.find("s.yaml:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("contacts[0].point: [0, -0.09, -0.08] is "), std::string::npos) << msg;
  EXPECT_NE(msg.find("mm from the surface of link 'r_elbow_link'"), std::string::npos) << msg;
  const Eigen::Vector3d hint = vectorAfter(msg, "nearest surface point is");
  ASSERT_TRUE(hint.allFinite()) << msg;
  // The nearest surface point is closer to the given point than the tolerance-free bound: the
  // given point is 9 cm off the axis, the link is a few centimetres thick.
  EXPECT_LT((hint - Eigen::Vector3d(0, -0.09, -0.08)).norm(), 0.09) << msg;
  EXPECT_EQ(refusalOn(edit("point: [0, -0.03, -0.08]", "point: " + pointText(hint)), meshedRobot()),
            "");
  // So far off that the distance overflows: still refused, not accepted.
  const std::string far =
      refusalOn(edit("point: [0, -0.03, -0.08]", "point: [1e300, 0, 0]"), meshedRobot());
  EXPECT_NE(far.find("is far from the surface of link 'r_elbow_link'"), std::string::npos) << far;
  // The points the file had are on the surface.
  EXPECT_EQ(refusalOn(kGood, meshedRobot()), "");
}

// JVRC-1 puts its elbow-yaw link's frame at the wrist: a point 10 cm below it, meant for the
// forearm, is in the hand, and is refused (a new user's first try, which isolated the thumb).
TEST(Scenario, RefusesAJvrc1PointInTheHandMeantForTheForearm) {
  LoadOptions o;
  o.packages["jvrc_description"] = test::jvrcPackageDir();
  const RobotModel jvrc = loadUrdf(test::jvrcUrdf(), o);
  const std::string head = "robot:\n  urdf: " + test::jvrcUrdf() +
                           "\n  packages: {jvrc_description: " + test::jvrcPackageDir() +
                           "}\nsimulation: {duration: 1.0}\ncontacts:\n";
  const std::string msg = refusalOn(
      head +
          "  - {link: R_ELBOW_Y_S, point: [0, -0.04, -0.1], force: [0, 25, 0], start: 0.2, "
          "end: 0.8}\n",
      jvrc);
  EXPECT_NE(msg.find("mm from the surface of link 'R_ELBOW_Y_S'"), std::string::npos) << msg;
  // A meshless link: nothing to touch.
  const std::string bare = refusalOn(
      head + "  - {link: R_WRIST_R_S, point: [0, 0, 0], force: [0, 25, 0], start: 0.2, end: 0.8}\n",
      jvrc);
  EXPECT_NE(bare.find("link 'R_WRIST_R_S' has no mesh: nothing can touch it"), std::string::npos)
      << bare;
}

// A point on its link's surface that lies inside another link's cover at the scenario's posture
// is refused, naming that link. Ground truth: the other link's convex hull holds the point by
// more than 3 mm (the project's covers are convex, so the hull is the cover).
TEST(Scenario, RefusesAContactPointHiddenInsideAnotherLinksCover) {
  const RobotModel& m = meshedRobot();
  const std::vector<Eigen::Isometry3d> X_RB = m.bodyPosesInRoot(Eigen::VectorXd::Zero(m.dof()));
  auto depthInHull = [&](int b, const Eigen::Vector3d& p_R) {
    const TriangleMesh& h = m.bodies[b].hull_B;
    const Eigen::Vector3d p = X_RB[b].inverse() * p_R;
    double depth = std::numeric_limits<double>::infinity();
    for (const auto& t : h.triangles) {
      const Eigen::Vector3d &a = h.vertices[t[0]], &b1 = h.vertices[t[1]], &c = h.vertices[t[2]];
      const Eigen::Vector3d n = (b1 - a).cross(c - a);
      if (n.norm() <= 0) continue;
      depth = std::min(depth, -n.normalized().dot(p - a));
    }
    return depth;
  };
  int body = -1, other = -1;
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();
  for (size_t b = 1; b < m.bodies.size() && body < 0; ++b)
    for (const auto& v : m.bodies[b].mesh_B.vertices) {
      for (size_t c = 0; c < m.bodies.size() && other < 0; ++c)
        if (c != b && !m.bodies[c].hull_B.empty() && depthInHull(c, X_RB[b] * v) > 0.003)
          other = static_cast<int>(c);
      if (other >= 0) {
        body = static_cast<int>(b);
        p_B = v;
        break;
      }
    }
  ASSERT_GE(body, 0) << "no link surface point inside another link's cover";
  const std::string yaml =
      "robot: {urdf: robot.urdf}\nsimulation: {duration: 1.0}\n"
      "contacts:\n  - {link: " +
      m.bodies[body].name + ", point: " + pointText(p_B) +
      ", force: [0, 0, -10], start: 0.2, end: 0.8}\n";
  const std::string msg = refusalOn(yaml, m);
  EXPECT_NE(msg.find("lies inside link '" + m.bodies[other].name + "' at the scenario's posture"),
            std::string::npos)
      << msg;
}

TEST(Scenario, RefusesUnknownKeyWithLineAndHint) {
  const std::string msg = refusal(edit("  duration: 4.0", "  durration: 4.0"));
  EXPECT_NE(msg.find("s.yaml:6: simulation.durration: unknown key"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'duration'?"), std::string::npos) << msg;
  const std::string top = refusal(std::string(kGood) + "plots: yes\n");
  EXPECT_NE(top.find("s.yaml:39: plots: unknown key"), std::string::npos) << top;
  const std::string contact = refusal(edit("    ramp: 0.5", "    rampe: 0.5"));
  EXPECT_NE(contact.find("s.yaml:22: contacts[0].rampe: unknown key"), std::string::npos)
      << contact;
  const std::string noise = refusal(edit("torque_noise: 0.05", "torque_nois: 0.05"));
  EXPECT_NE(noise.find("sensors.noise.torque_nois: unknown key"), std::string::npos) << noise;
  EXPECT_NE(noise.find("did you mean 'torque_noise'?"), std::string::npos) << noise;
}

TEST(Scenario, RefusesUnknownLink) {
  const std::string msg = refusal(edit("link: r_elbow_link", "link: r_elbo_link"));
  EXPECT_NE(msg.find("s.yaml:17: contacts[0].link: robot 'proprio_humanoid' has no link "
                     "'r_elbo_link' (hint: did you mean 'r_elbow_link'?)"),
            std::string::npos)
      << msg;
}

TEST(Scenario, RefusesUnknownJoint) {
  const std::string posture = refusal(edit("r_elbow: -0.5", "r_elbw: -0.5"));
  EXPECT_NE(posture.find("s.yaml:4: robot.posture.r_elbw: robot 'proprio_humanoid' has no joint "
                         "'r_elbw' (hint: did you mean 'r_elbow'?)"),
            std::string::npos)
      << posture;
  const std::string friction = refusal(edit("    r_elbow: {coulomb", "    r_elbo: {coulomb"));
  EXPECT_NE(friction.find("s.yaml:12: simulation.joint_friction.r_elbo: robot "
                          "'proprio_humanoid' has no joint 'r_elbo'"),
            std::string::npos)
      << friction;
  const std::string fixed = refusal(edit("r_elbow: -0.5", "r_sole_joint: 0.1"));
  EXPECT_NE(fixed.find("robot.posture.r_sole_joint: joint 'r_sole_joint' of robot "
                       "'proprio_humanoid' is fixed"),
            std::string::npos)
      << fixed;
  const std::string observer =
      refusal(edit("joint_thresholds: {r_elbow: 0.3}", "joint_thresholds: {relbow: 0.3}"));
  EXPECT_NE(observer.find("s.yaml:35: observer.joint_thresholds.relbow: robot "
                          "'proprio_humanoid' has no joint 'relbow'"),
            std::string::npos)
      << observer;
  const std::string stiffness =
      refusal(edit("joint_thresholds: {r_elbow: 0.3}", "joint_stiffness: {r_elbw: 300}"));
  EXPECT_NE(stiffness.find("s.yaml:35: observer.joint_stiffness.r_elbw: robot "
                           "'proprio_humanoid' has no joint 'r_elbw'"),
            std::string::npos)
      << stiffness;
}

TEST(Scenario, RefusesPostureOutsideLimits) {
  const std::string msg = refusal(edit("r_elbow: -0.5", "r_elbow: 0.5"));
  EXPECT_NE(msg.find("s.yaml:4: robot.posture.r_elbow: 0.5 rad is outside the limits of joint "
                     "'r_elbow' [-2.4, 0]"),
            std::string::npos)
      << msg;
}

TEST(Scenario, RefusesUnknownSensorAndImuLinks) {
  const std::string sensors =
      refusal(edit("  posture:",
                   "  force_sensors: [{name: rf, link: r_foot_ft}, {name: lf, link: "
                   "l_foot_ft_sensor}]\n  imu_link: imu_link\n  posture:"));
  EXPECT_NE(sensors.find("s.yaml:4: robot.force_sensors[0].link: robot 'proprio_humanoid' has no "
                         "link 'r_foot_ft' (hint: did you mean 'r_foot_ft_sensor'?)"),
            std::string::npos)
      << sensors;
  const std::string imu = refusal(edit("  posture:", "  imu_link: imu\n  posture:"));
  EXPECT_NE(imu.find("s.yaml:4: robot.imu_link: robot 'proprio_humanoid' has no link 'imu'"),
            std::string::npos)
      << imu;
}

TEST(Scenario, RefusesWrongTypes) {
  const std::string rate = refusal(edit("rate: 200", "rate: fast"));
  EXPECT_NE(rate.find("s.yaml:7: simulation.rate: expected a number (Hz), got 'fast'"),
            std::string::npos)
      << rate;
  const std::string point = refusal(edit("point: [0, -0.03, -0.08]", "point: [0, -0.03]"));
  EXPECT_NE(point.find("s.yaml:18: contacts[0].point: expected a list of 3 numbers [x, y, z] (m, "
                       "in the link frame), got a list of 2 items"),
            std::string::npos)
      << point;
  const std::string seed = refusal(edit("seed: 7", "seed: -3"));
  EXPECT_NE(seed.find("s.yaml:8: simulation.seed: expected a non-negative integer, got '-3'"),
            std::string::npos)
      << seed;
  const std::string soles = refusal(edit("feet: welded", "feet: welded\n  soles: cork"));
  EXPECT_NE(soles.find("s.yaml:10: simulation.soles: expected one of sink, rubber, got 'cork'"),
            std::string::npos)
      << soles;
  const std::string means = refusal(edit("sensors:\n", "sensors:\n  period_means: often\n"));
  EXPECT_NE(means.find("s.yaml:15: sensors.period_means: expected true or false, got 'often'"),
            std::string::npos)
      << means;
  const std::string feet = refusal(edit("feet: welded", "feet: glued"));
  EXPECT_NE(feet.find("s.yaml:9: simulation.feet: expected one of compliant, welded, got 'glued'"),
            std::string::npos)
      << feet;
  const std::string isolation = refusal(edit("isolation: paper", "isolation: [paper]"));
  EXPECT_NE(isolation.find("s.yaml:33: observer.isolation: expected one of paper, robust, got a "
                           "list of 1 items"),
            std::string::npos)
      << isolation;
  const std::string threshold = refusal(edit("threshold: 1.5%", "threshold: lots%"));
  EXPECT_NE(threshold.find("s.yaml:32: observer.threshold: expected a force (N) or a percentage"),
            std::string::npos)
      << threshold;
  const std::string frame = refusal(edit("frame: link", "frame: body"));
  EXPECT_NE(frame.find("contacts[1].frame: expected one of world, link, got 'body'"),
            std::string::npos)
      << frame;
  const std::string section =
      refusal(edit("sensors:\n  noise: {preset: realistic, torque_noise: "
                   "0.05}",
                   "sensors: realistic"));
  EXPECT_NE(section.find("s.yaml:14: sensors: expected a mapping, got 'realistic'"),
            std::string::npos)
      << section;
}

TEST(Scenario, RefusesBadValuesAndMissingKeys) {
  const std::string end = refusal(edit("    end: 3.0", "    end: 0.5"));
  EXPECT_NE(end.find("s.yaml:21: contacts[0].end: expected an end after start (1 s), got '0.5'"),
            std::string::npos)
      << end;
  const std::string late = refusal(edit("    end: 3.0", "    end: 9.0"));
  EXPECT_NE(late.find("contacts[0].end: the contact ends at 9 s, after simulation.duration (4 s)"),
            std::string::npos)
      << late;
  const std::string ramp = refusal(edit("ramp: 0.5", "ramp: 1.5"));
  EXPECT_NE(ramp.find("contacts[0].ramp: a ramp of 1.5 s up and down does not fit in [1, 3] s"),
            std::string::npos)
      << ramp;
  const std::string missing = refusal(edit("    force: [0, -20, 0]\n", ""));
  EXPECT_NE(missing.find("s.yaml:17: contacts[0]: missing required key 'force'"), std::string::npos)
      << missing;
  const std::string twice = refusal(edit("  - {name: paper}", "  - {name: robust}"));
  EXPECT_NE(twice.find("observer_variants[1].name: variant 'robust' given twice"),
            std::string::npos)
      << twice;
  const std::string stiction =
      refusal(edit("{coulomb: 1.0, viscous: 0.2, static: 2.0}", "{coulomb: 1.0, static: 0.5}"));
  EXPECT_NE(stiction.find("simulation.joint_friction.r_elbow.static: static friction (0.5 N m) "
                          "must be at least the coulomb friction (1 N m)"),
            std::string::npos)
      << stiction;
  const std::string yaml = refusal(edit("  rate: 200", "  rate: [200"));
  EXPECT_NE(yaml.find("s.yaml:"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("malformed YAML"), std::string::npos) << yaml;
}

/// kGood followed by `tail`, and the line number (1-based) of the tail's first line.
std::string withTail(const std::string& tail, int* first_line) {
  const std::string good = kGood;
  *first_line = static_cast<int>(std::count(good.begin(), good.end(), '\n')) + 1;
  return good + tail;
}

TEST(Scenario, EstimatorsAndMultiContactDefaults) {
  Scenario sc = parse(kGood);
  EXPECT_TRUE(sc.estimators.single);
  EXPECT_TRUE(sc.estimators.multi);
  EXPECT_EQ(sc.multicontact.solver, "ceres");
  const mc::MultiContactConfig c = toMultiContactConfig(sc);
  const mc::MultiContactConfig defaults;
  EXPECT_EQ(c.max_contacts, defaults.max_contacts);
  EXPECT_EQ(c.friction_cone, defaults.friction_cone);
  EXPECT_DOUBLE_EQ(c.solver.time_budget_ms, defaults.solver.time_budget_ms);
  // No direction given: the first variant's observer selection decides; kGood sets none, and a
  // scenario's default selection is push (the new-user defaults, docs/scenario.md).
  EXPECT_EQ(c.direction, mc::MultiContactConfig::Direction::kPush);
  int line = 0;
  Scenario push = parse(withTail("multicontact: {solver: ipopt}\n", &line));
  push.variants[0].observer.selection = "push";
  EXPECT_EQ(toMultiContactConfig(push).direction, mc::MultiContactConfig::Direction::kPush);
  push.variants[0].observer.selection = "nearest";
  EXPECT_EQ(toMultiContactConfig(push).direction, mc::MultiContactConfig::Direction::kEither);
}

TEST(Scenario, ParsesEveryMultiContactKey) {
  int line = 0;
  Scenario sc = parse(withTail(R"(estimators: [multi]
multicontact:
  solver: ceres
  max_contacts: 3
  friction_cone: true
  mu: 0.5
  direction: either
  regularization: 1e-3
  max_iterations: 80
  tolerance: 1e-9
  time_budget_ms: 2.5
  torque_gain_error: 0.1
  ceres: {linear_solver: dense_qr, threads: 1}
  ipopt: {print_level: 0}
)",
                               &line));
  validateScenario(&sc, robot());
  EXPECT_FALSE(sc.estimators.single);
  EXPECT_TRUE(sc.estimators.multi);
  EXPECT_EQ(sc.lines.at("multicontact.mu"), line + 5);
  const mc::MultiContactConfig c = toMultiContactConfig(sc);
  EXPECT_EQ(c.max_contacts, 3);
  EXPECT_TRUE(c.friction_cone);
  EXPECT_DOUBLE_EQ(c.mu, 0.5);
  EXPECT_EQ(c.direction, mc::MultiContactConfig::Direction::kEither);
  EXPECT_DOUBLE_EQ(c.regularization, 1e-3);
  EXPECT_EQ(c.solver.max_iterations, 80);
  EXPECT_DOUBLE_EQ(c.solver.tolerance, 1e-9);
  EXPECT_DOUBLE_EQ(c.solver.time_budget_ms, 2.5);
  EXPECT_DOUBLE_EQ(c.torque_gain_error, 0.1);
  // Only the chosen solver's own options reach it.
  const std::map<std::string, std::string> ceres{{"linear_solver", "dense_qr"}, {"threads", "1"}};
  EXPECT_EQ(c.solver.extra, ceres);
  EXPECT_EQ(sc.multicontact.solver_options.at("ipopt").at("print_level"), "0");
}

// Without multicontact.torque_gain_error the bound is two standard deviations of the gain error
// the sensors simulate: 0.1 for the realistic preset's 5 %, 0 for exact sensors, twice an
// override; an explicit value (0 included) wins.
TEST(Scenario, TorqueGainErrorBoundDefaultsToTwiceTheSimulatedGainError) {
  EXPECT_DOUBLE_EQ(toMultiContactConfig(parse(kGood)).torque_gain_error, 0.1);
  const std::string realistic = "noise: {preset: realistic, torque_noise: 0.05}";
  EXPECT_DOUBLE_EQ(toMultiContactConfig(parse(edit(realistic, "noise: none"))).torque_gain_error,
                   0.0);
  EXPECT_DOUBLE_EQ(
      toMultiContactConfig(parse(edit(realistic, "noise: {preset: none, torque_gain_error: 0.02}")))
          .torque_gain_error,
      0.04);
  EXPECT_DOUBLE_EQ(
      toMultiContactConfig(
          parse(edit(realistic, "noise: {preset: realistic, torque_gain_error: 0.03}")))
          .torque_gain_error,
      0.06);
  int line = 0;
  EXPECT_DOUBLE_EQ(
      toMultiContactConfig(parse(withTail("multicontact: {torque_gain_error: 0.03}\n", &line)))
          .torque_gain_error,
      0.03);
  EXPECT_DOUBLE_EQ(
      toMultiContactConfig(parse(withTail("multicontact: {torque_gain_error: 0}\n", &line)))
          .torque_gain_error,
      0.0);
  // A default at or above 1 is refused, naming the noise key; set explicitly it is not needed.
  const std::string huge = edit(realistic, "noise: {preset: realistic, torque_gain_error: 0.6}");
  try {
    toMultiContactConfig(parse(huge));
    ADD_FAILURE() << "a gain error bound of 1.2 accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("sensors.noise.torque_gain_error"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("1.2"), std::string::npos) << e.what();
  }
  std::string set = huge;
  set += "multicontact: {torque_gain_error: 0.5}\n";
  EXPECT_DOUBLE_EQ(toMultiContactConfig(parse(set)).torque_gain_error, 0.5);
}

TEST(Scenario, RefusesUnknownSolverWithTheRegisteredOnes) {
  int line = 0;
  const std::string msg = refusal(withTail("multicontact:\n  solver: ipopot\n", &line));
  std::string list;
  for (const auto& name : solvers::registeredSolvers()) list += (list.empty() ? "" : ", ") + name;
  EXPECT_NE(list.find("ipopt"), std::string::npos) << list;
  EXPECT_NE(list.find("ceres"), std::string::npos) << list;
  EXPECT_NE(
      msg.find("s.yaml:" + std::to_string(line + 1) +
               ": multicontact.solver: unknown solver 'ipopot' (registered solvers: " + list + ")"),
      std::string::npos)
      << msg;
}

TEST(Scenario, RefusesBadEstimatorsAndMultiContactKeys) {
  int line = 0;
  const std::string key = refusal(withTail("multicontact:\n  max_contact: 2\n", &line));
  EXPECT_NE(key.find("s.yaml:" + std::to_string(line + 1) +
                     ": multicontact.max_contact: unknown key (hint: did you mean "
                     "'max_contacts'?"),
            std::string::npos)
      << key;
  const std::string map =
      refusal(withTail("multicontact:\n  snopt: {major_iterations: 5}\n", &line));
  EXPECT_NE(map.find("s.yaml:" + std::to_string(line + 1) + ": multicontact.snopt: unknown key"),
            std::string::npos)
      << map;
  const std::string top = refusal(withTail("estimator: [single]\n", &line));
  EXPECT_NE(top.find("s.yaml:" + std::to_string(line) +
                     ": estimator: unknown key (hint: did you mean 'estimators'?"),
            std::string::npos)
      << top;
  const std::string which = refusal(withTail("estimators: [single, mult]\n", &line));
  EXPECT_NE(which.find("s.yaml:" + std::to_string(line) +
                       ": estimators[1]: expected one of single, multi, got 'mult'"),
            std::string::npos)
      << which;
  const std::string twice = refusal(withTail("estimators: [multi, multi]\n", &line));
  EXPECT_NE(twice.find("estimators[1]: 'multi' listed twice"), std::string::npos) << twice;
  const std::string empty = refusal(withTail("estimators: []\n", &line));
  EXPECT_NE(empty.find("estimators: expected a non-empty list of single, multi, got a list of 0 "
                       "items"),
            std::string::npos)
      << empty;
  const std::string count = refusal(withTail("multicontact: {max_contacts: 0}\n", &line));
  EXPECT_NE(count.find("multicontact.max_contacts: expected an integer in [1, 8], got '0'"),
            std::string::npos)
      << count;
  const std::string mu = refusal(withTail("multicontact: {mu: -0.2}\n", &line));
  EXPECT_NE(mu.find("multicontact.mu: expected a positive number (friction coefficient), got "
                    "'-0.2'"),
            std::string::npos)
      << mu;
  const std::string direction = refusal(withTail("multicontact: {direction: pushh}\n", &line));
  EXPECT_NE(direction.find("multicontact.direction: expected one of push, pull, either, got "
                           "'pushh' (hint: did you mean 'push'?)"),
            std::string::npos)
      << direction;
  const std::string budget = refusal(withTail("multicontact: {time_budget_ms: -1}\n", &line));
  EXPECT_NE(budget.find("multicontact.time_budget_ms: expected a number >= 0"), std::string::npos)
      << budget;
  const std::string gain = refusal(withTail("multicontact: {torque_gain_error: 1.5}\n", &line));
  EXPECT_NE(gain.find("multicontact.torque_gain_error: expected a fraction in [0, 1), got '1.5'"),
            std::string::npos)
      << gain;
  const std::string option =
      refusal(withTail("multicontact:\n  ipopt: {print_level: [0]}\n", &line));
  EXPECT_NE(option.find("s.yaml:" + std::to_string(line + 1) +
                        ": multicontact.ipopt.print_level: expected a value"),
            std::string::npos)
      << option;
}

TEST(Scenario, RefusesBeforeAnythingRuns) {
  // Nothing runs half-way: a bad scenario file is refused by parsing, before any output exists.
  const std::string dir = test::makeTempDir("proprio-scenario");
  test::writeFile(dir + "/bad.yaml", edit("link: r_elbow_link", "link: r_elbo_link"));
  EXPECT_THROW(parseScenarioFile(dir + "/missing.yaml"), ScenarioError);
  Scenario sc = parseScenarioFile(dir + "/bad.yaml");
  try {
    validateScenario(&sc, robot());
    FAIL() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/bad.yaml:17: contacts[0].link"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace proprio
