#include <gtest/gtest.h>
#include <stdlib.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "proprio/core/mesh_loader.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::makeTempDir;
using test::writeFile;

// ---------------------------------------------------------------------------------------------
// A test-local URDF reader (plain string scanning, independent of urdfdom and of the loader): the
// counts and masses the URDF states.

struct UrdfFacts {
  int links = 0, moving_joints = 0, fixed_joints = 0, mimic_joints = 0;
  double total_mass = 0.0;
  std::set<std::string> links_with_geometry;
  int dof() const { return moving_joints - mimic_joints; }
};

std::string attr(const std::string& tag, const std::string& name) {
  const size_t p = tag.find(" " + name + "=");
  if (p == std::string::npos) return "";
  const size_t q = p + name.size() + 2;
  const char quote = tag[q];
  return tag.substr(q + 1, tag.find(quote, q + 1) - q - 1);
}

/// Top-level elements `<name ...>...</name>` or `<name .../>` (the opening tag and the body).
std::vector<std::pair<std::string, std::string>> elements(const std::string& xml,
                                                          const std::string& name) {
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t p = xml.find("<" + name); p != std::string::npos; p = xml.find("<" + name, p + 1)) {
    const char next = xml[p + name.size() + 1];
    if (next != ' ' && next != '\t' && next != '\n' && next != '>' && next != '/') continue;
    const size_t end_tag = xml.find('>', p);
    std::string tag = xml.substr(p, end_tag - p + 1);
    for (char& c : tag)
      if (c == '\n' || c == '\t') c = ' ';
    std::string body;
    if (tag[tag.size() - 2] != '/') {
      const size_t close = xml.find("</" + name + ">", end_tag);
      body = xml.substr(end_tag + 1, close - end_tag - 1);
      p = close;
    }
    out.emplace_back(tag, body);
  }
  return out;
}

UrdfFacts readFacts(const std::string& path) {
  const std::string xml = test::readFile(path);
  UrdfFacts f;
  for (const auto& [tag, body] : elements(xml, "link")) {
    ++f.links;
    const size_t m = body.find("<mass");
    if (m != std::string::npos) f.total_mass += std::stod(attr(body.substr(m), "value"));
    if (body.find("<collision") != std::string::npos || body.find("<visual") != std::string::npos)
      f.links_with_geometry.insert(attr(tag, "name"));
  }
  for (const auto& [tag, body] : elements(xml, "joint")) {
    const std::string type = attr(tag, "type");
    if (type.empty()) continue;  // a <joint> reference inside <transmission> or <gazebo>
    if (type == "fixed")
      ++f.fixed_joints;
    else
      ++f.moving_joints;
    if (body.find("<mimic") != std::string::npos) ++f.mimic_joints;
  }
  return f;
}

// ---------------------------------------------------------------------------------------------

RobotModel loadJvrc(bool floating = true) {
  LoadOptions o;
  o.floating_base = floating;
  o.packages["jvrc_description"] = test::jvrcPackageDir();
  return loadUrdf(test::jvrcUrdf(), o);
}

/// The model's bodies and merged links are exactly the URDF's links, frames one per link.
void expectCountsMatch(const RobotModel& model, const UrdfFacts& f) {
  size_t merged = 0;
  for (const auto& b : model.bodies) merged += b.merged_links.size();
  EXPECT_EQ(static_cast<int>(model.bodies.size() + merged), f.links);
  EXPECT_EQ(static_cast<int>(model.frames.size()), f.links);
  EXPECT_EQ(static_cast<int>(model.joints.size()), f.moving_joints);
  EXPECT_EQ(static_cast<int>(model.bodies.size()), f.moving_joints + 1);
  EXPECT_EQ(static_cast<int>(model.fixed_joints.size()), f.fixed_joints);
  EXPECT_EQ(model.dof(), f.dof());
  EXPECT_NEAR(model.totalMass(), f.total_mass, 1e-9);
}

void expectTopologicalOrder(const RobotModel& model) {
  ASSERT_FALSE(model.bodies.empty());
  EXPECT_EQ(model.bodies[0].parent_joint, -1);
  int coordinate = 0;
  for (size_t k = 0; k < model.joints.size(); ++k) {
    const Joint& j = model.joints[k];
    EXPECT_EQ(j.child_body, static_cast<int>(k) + 1) << j.name;
    EXPECT_LT(j.parent_body, j.child_body) << j.name;
    EXPECT_EQ(model.bodies[j.child_body].parent_joint, static_cast<int>(k));
    const auto& siblings = model.bodies[j.parent_body].child_joints;
    EXPECT_EQ(std::count(siblings.begin(), siblings.end(), static_cast<int>(k)), 1) << j.name;
    EXPECT_NEAR(j.axis_J.norm(), 1.0, 1e-12);
    if (j.isMimic()) {
      EXPECT_EQ(j.coordinate, -1);
      EXPECT_FALSE(model.joints[j.mimic.master].isMimic());
    } else {
      EXPECT_EQ(j.coordinate, coordinate++) << j.name;
    }
  }
}

struct Envelope {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -Eigen::Vector3d::Constant(1e300);
  void add(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
};

/// Envelope of each body's mesh at the zero posture, in the root frame.
std::vector<Envelope> zeroPostureEnvelopes(const RobotModel& model) {
  const auto X_RB = model.bodyPosesInRoot(Eigen::VectorXd::Zero(model.dof()));
  std::vector<Envelope> out(model.bodies.size());
  for (size_t b = 0; b < model.bodies.size(); ++b)
    for (const auto& v : model.bodies[b].mesh_B.vertices) out[b].add(X_RB[b] * v);
  return out;
}

/// Every mesh vertex lies inside (or on) the body's hull.
void expectHullContainsMesh(const Body& body) {
  ASSERT_FALSE(body.hull_B.empty()) << body.name;
  for (const auto& t : body.hull_B.triangles) {
    const Eigen::Vector3d a = body.hull_B.vertices[t[0]];
    const Eigen::Vector3d n =
        (body.hull_B.vertices[t[1]] - a).cross(body.hull_B.vertices[t[2]] - a).normalized();
    for (const auto& v : body.mesh_B.vertices) ASSERT_LE(n.dot(v - a), 1e-9) << body.name;
  }
  EXPECT_GT(signedVolume(body.hull_B), 0.0) << body.name;
}

TEST(UrdfLoaderJvrc, CountsAndMassAsTheUrdfStates) {
  const UrdfFacts f = readFacts(test::jvrcUrdf());
  ASSERT_EQ(f.links, 60);  // the test-local reader itself, on a file we know
  const RobotModel model = loadJvrc();
  expectCountsMatch(model, f);
  EXPECT_EQ(model.name, "jvrc1");
  EXPECT_EQ(model.dof(), 34);
  EXPECT_EQ(model.nv(), 40);
  EXPECT_NEAR(model.totalMass(), 62.4, 1e-9);
  EXPECT_TRUE(model.warnings.empty()) << model.warnings.front();
  expectTopologicalOrder(model);
}

TEST(UrdfLoaderJvrc, MasslessRootKeepsItsNameAndMergesPelvis) {
  const RobotModel model = loadJvrc();
  const Body& root = model.bodies[0];
  EXPECT_EQ(root.name, "base_link");
  EXPECT_EQ(root.merged_links, (std::vector<std::string>{"PELVIS_S", "gsensor", "gyrometer"}));
  EXPECT_NEAR(root.inertia.mass, 10.0, 1e-12);
  EXPECT_EQ(model.bodyIndex("PELVIS_S"), 0);
  EXPECT_EQ(model.frame("base_link").body, 0);
  EXPECT_TRUE(model.frame("base_link").X_BF.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(model.frame("rfsensor").body, model.bodyIndex("R_ANKLE_P_S"));
  ASSERT_FALSE(model.fixed_joints.empty());
  EXPECT_EQ(model.fixed_joints[0].name, "waist");
  EXPECT_EQ(model.fixed_joints[0].parent_link, "base_link");
  EXPECT_EQ(model.fixed_joints[0].child_link, "PELVIS_S");
  // Every body-owning link has an identity frame.
  for (size_t b = 0; b < model.bodies.size(); ++b) {
    const Frame& fr = model.frame(model.bodies[b].name);
    EXPECT_EQ(fr.body, static_cast<int>(b));
    EXPECT_TRUE(fr.X_BF.isApprox(Eigen::Isometry3d::Identity()));
  }
}

TEST(UrdfLoaderJvrc, JointLimitsAndMimics) {
  const RobotModel model = loadJvrc();
  const Joint& knee = model.joints[model.jointIndex("R_KNEE")];
  EXPECT_EQ(knee.type, JointType::kRevolute);
  EXPECT_DOUBLE_EQ(knee.lower, 0.0);
  EXPECT_DOUBLE_EQ(knee.upper, 2.61799387799);
  EXPECT_DOUBLE_EQ(knee.effort, 100.0);
  EXPECT_DOUBLE_EQ(knee.velocity, 14.66075);
  EXPECT_EQ(model.bodies[knee.parent_body].name, "R_HIP_Y_S");
  const Joint& thumb = model.joints[model.jointIndex("R_LTHUMB")];
  EXPECT_EQ(thumb.mimic.master, model.jointIndex("R_UTHUMB"));
  EXPECT_DOUBLE_EQ(thumb.mimic.multiplier, 3.0);
  EXPECT_DOUBLE_EQ(thumb.mimic.offset, 0.0);
  EXPECT_EQ(thumb.coordinate, -1);
  EXPECT_EQ(model.joints[model.jointIndex("L_LLITTLE")].mimic.multiplier, -3.0);
  EXPECT_EQ(model.jointOfCoordinate(0), model.jointIndex("R_HIP_P"));
}

TEST(UrdfLoaderJvrc, MeshesNonEmptyAndInsideTheBodyEnvelope) {
  const UrdfFacts f = readFacts(test::jvrcUrdf());
  const RobotModel model = loadJvrc();
  for (const auto& body : model.bodies) {
    bool has_geometry = f.links_with_geometry.count(body.name) > 0;
    for (const auto& m : body.merged_links) has_geometry |= f.links_with_geometry.count(m) > 0;
    if (body.inertia.mass > 0.0 && has_geometry) {
      EXPECT_GT(body.mesh_B.numTriangles(), 20) << body.name;
      expectHullContainsMesh(body);
    }
    if (!has_geometry) {
      EXPECT_TRUE(body.mesh_B.empty()) << body.name;
    }
  }
  const auto env = zeroPostureEnvelopes(model);
  Envelope all;
  for (size_t b = 0; b < env.size(); ++b)
    if (!model.bodies[b].mesh_B.empty()) {
      all.add(env[b].lo);
      all.add(env[b].hi);
    }
  const double foot_bottom = std::min(env[model.bodyIndex("R_ANKLE_P_S")].lo.z(),
                                      env[model.bodyIndex("L_ANKLE_P_S")].lo.z());
  const double head_top = env[model.bodyIndex("NECK_P_S")].hi.z();
  EXPECT_NEAR(all.lo.z(), foot_bottom, 1e-12) << "something is below the feet";
  EXPECT_NEAR(all.hi.z(), head_top, 1e-12) << "something is above the head";
  // JVRC-1 is a 1.7 m robot; its feet are level at the zero posture.
  EXPECT_GT(head_top - foot_bottom, 1.6);
  EXPECT_LT(head_top - foot_bottom, 1.8);
  EXPECT_NEAR(env[model.bodyIndex("R_ANKLE_P_S")].lo.z(),
              env[model.bodyIndex("L_ANKLE_P_S")].lo.z(), 1e-6);
  EXPECT_LT(all.hi.head<2>().cwiseAbs().maxCoeff(), 0.5);
  EXPECT_LT(all.lo.head<2>().cwiseAbs().maxCoeff(), 0.5);
  // Left is +y, right is -y.
  EXPECT_GT(env[model.bodyIndex("L_ANKLE_P_S")].lo.y(), -0.05);
  EXPECT_LT(env[model.bodyIndex("R_ANKLE_P_S")].hi.y(), 0.05);
}

TEST(UrdfLoaderJvrc, FixedBaseAndNoMeshes) {
  LoadOptions o;
  o.floating_base = false;
  o.load_meshes = false;
  o.packages["jvrc_description"] = "/nonexistent";  // meshes are not touched
  const RobotModel model = loadUrdf(test::jvrcUrdf(), o);
  EXPECT_FALSE(model.floating_base);
  EXPECT_EQ(model.nv(), 34);
  for (const auto& b : model.bodies) EXPECT_TRUE(b.mesh_B.empty() && b.hull_B.empty());
}

TEST(UrdfLoaderOwnModel, CountsMassHeightAndEnvelope) {
  const std::string path = test::ownModelUrdf();
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "own model not generated yet: " << path;
  const UrdfFacts f = readFacts(path);
  const RobotModel model = loadUrdf(path);
  expectCountsMatch(model, f);
  expectTopologicalOrder(model);
  EXPECT_EQ(model.dof(), 37);
  EXPECT_NEAR(model.totalMass(), 40.0, 1e-6);
  EXPECT_EQ(model.bodies[0].name, "base_link");
  for (const auto& w : model.warnings) ADD_FAILURE() << "warning: " << w;
  for (const auto& body : model.bodies)
    if (body.inertia.mass > 0.0 && f.links_with_geometry.count(body.name)) {
      EXPECT_FALSE(body.mesh_B.empty()) << body.name;
      expectHullContainsMesh(body);
    }
  const auto env = zeroPostureEnvelopes(model);
  Envelope all;
  for (size_t b = 0; b < env.size(); ++b)
    if (!model.bodies[b].mesh_B.empty()) {
      all.add(env[b].lo);
      all.add(env[b].hi);
    }
  // Soles at z = 0 in the world with base_link (the pelvis) 0.80 m above them; head top 1.55 m.
  const auto X_RB = model.bodyPosesInRoot(Eigen::VectorXd::Zero(model.dof()));
  for (const char* side : {"r", "l"}) {
    const std::string foot = std::string(side) + "_foot_link";
    const Frame& sole = model.frame(std::string(side) + "_sole");
    EXPECT_EQ(sole.body, model.bodyIndex(foot));
    EXPECT_NEAR(env[model.bodyIndex(foot)].lo.z(), all.lo.z(), 1e-6) << foot;
    EXPECT_NEAR((X_RB[sole.body] * sole.X_BF).translation().z(), all.lo.z(), 0.005) << side;
  }
  EXPECT_NEAR(all.lo.z(), -0.80, 0.005);
  EXPECT_NEAR(env[model.bodyIndex("head_link")].hi.z(), all.hi.z(), 1e-12);
  EXPECT_NEAR(all.hi.z() - all.lo.z(), 1.55, 0.01);
  EXPECT_LT(all.hi.head<2>().cwiseAbs().maxCoeff(), 0.5);
  EXPECT_LT(all.lo.head<2>().cwiseAbs().maxCoeff(), 0.5);
}

// ---------------------------------------------------------------------------------------------
// Small synthetic robots.

std::string robot(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n" + body + "</robot>\n";
}

const char* kInertialBoxLink = R"(
  <link name="P">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
  </link>
)";

TEST(UrdfLoader, FixedChildInertiaCombinedWithParallelAxisAndRotation) {
  const std::string xml = robot(std::string(kInertialBoxLink) + R"(
  <link name="C">
    <inertial><origin xyz="0 0.5 0"/><mass value="3"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="weld" type="fixed"><parent link="P"/><child link="C"/>
    <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/></joint>
)");
  const RobotModel model = loadUrdfString(xml, ".");
  ASSERT_EQ(model.bodies.size(), 1u);
  const SpatialInertia& in = model.bodies[0].inertia;
  EXPECT_DOUBLE_EQ(in.mass, 4.0);
  // C's centre of mass: (1, 0, 0) + Rz(90) (0, 0.5, 0) = (0.5, 0, 0); combined at x = 0.375.
  EXPECT_TRUE(in.p_BBcm.isApprox(Eigen::Vector3d(0.375, 0.0, 0.0), 1e-12)) << in.p_BBcm;
  // diag(.01,.02,.03) + 1 * (0.375^2 on yy, zz) + Rz(90) diag(.04,.05,.06) Rz(90)^T
  // + 3 * (0.125^2 on yy, zz).
  const Eigen::Vector3d expected(0.06, 0.2475, 0.2775);
  EXPECT_TRUE(in.I_BBcm_B.isApprox(Eigen::Matrix3d(expected.asDiagonal()), 1e-12)) << in.I_BBcm_B;
  EXPECT_EQ(model.bodies[0].merged_links, std::vector<std::string>{"C"});
  const Frame& c = model.frame("C");
  EXPECT_EQ(c.body, 0);
  EXPECT_TRUE(c.X_BF.translation().isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE((c.X_BF.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  ASSERT_EQ(model.fixed_joints.size(), 1u);
  EXPECT_EQ(model.fixed_joints[0].name, "weld");
  EXPECT_TRUE(model.warnings.empty());
}

TEST(UrdfLoader, BodiesInTopologicalOrderWhateverTheDocumentOrder) {
  // Links and joints listed leaf first; a fixed link between two moving joints.
  const std::string xml = robot(R"(
  <link name="hand"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="wrist" type="prismatic"><parent link="flange"/><child link="hand"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 2"/><limit lower="-0.1" upper="0.2" effort="50" velocity="1"/>
    <dynamics damping="0.5" friction="0.25"/></joint>
  <link name="flange"/>
  <joint name="flange_weld" type="fixed"><parent link="arm"/><child link="flange"/><origin xyz="0 0 0.3"/></joint>
  <link name="arm"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="shoulder" type="continuous"><parent link="torso"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit effort="80" velocity="3"/></joint>
  <joint name="neck" type="revolute"><parent link="torso"/><child link="head"/>
    <limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <link name="head"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="torso"><inertial><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
)");
  const RobotModel model = loadUrdfString(xml, ".");
  expectTopologicalOrder(model);
  ASSERT_EQ(model.bodies.size(), 4u);
  EXPECT_EQ(model.bodies[0].name, "torso");
  // Depth first, children in document order: wrist's chain (shoulder) is listed before neck.
  EXPECT_EQ(model.joints[0].name, "shoulder");
  EXPECT_EQ(model.joints[1].name, "wrist");
  EXPECT_EQ(model.joints[2].name, "neck");
  const Joint& wrist = model.joints[1];
  EXPECT_EQ(wrist.type, JointType::kPrismatic);
  EXPECT_EQ(model.bodies[wrist.parent_body].name, "arm");
  EXPECT_TRUE(wrist.X_PJ.translation().isApprox(Eigen::Vector3d(0, 0, 0.4)));
  EXPECT_TRUE(wrist.axis_J.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_DOUBLE_EQ(wrist.lower, -0.1);
  EXPECT_DOUBLE_EQ(wrist.upper, 0.2);
  EXPECT_DOUBLE_EQ(wrist.damping, 0.5);
  EXPECT_DOUBLE_EQ(wrist.friction, 0.25);
  const Joint& shoulder = model.joints[0];
  EXPECT_EQ(shoulder.type, JointType::kContinuous);
  EXPECT_TRUE(std::isinf(shoulder.lower) && shoulder.lower < 0);
  EXPECT_TRUE(std::isinf(shoulder.upper) && shoulder.upper > 0);
  EXPECT_DOUBLE_EQ(shoulder.effort, 80.0);
  EXPECT_EQ(model.bodies[0].child_joints, (std::vector<int>{0, 2}));
  EXPECT_EQ(model.frame("flange").body, model.bodyIndex("arm"));
  EXPECT_NEAR(model.totalMass(), 8.5, 1e-12);
}

TEST(UrdfLoader, MimicOfMimicResolvedToTheFinalMaster) {
  const std::string lim = R"(<limit lower="-1" upper="1" effort="1" velocity="1"/>)";
  const std::string xml =
      robot(R"(<link name="a"/><link name="b"/><link name="c"/><link name="d"/>)"
            R"(<joint name="ja" type="revolute"><parent link="a"/><child link="b"/>)" +
            lim + R"(</joint>
  <joint name="jb" type="revolute"><parent link="b"/><child link="c"/>)" +
            lim + R"(<mimic joint="ja" multiplier="2" offset="0.1"/></joint>
  <joint name="jc" type="revolute"><parent link="c"/><child link="d"/>)" +
            lim + R"(<mimic joint="jb" multiplier="3" offset="0.5"/></joint>)");
  const RobotModel model = loadUrdfString(xml, ".");
  EXPECT_EQ(model.dof(), 1);
  const Mimic& m = model.joints[2].mimic;
  EXPECT_EQ(m.master, 0);
  EXPECT_DOUBLE_EQ(m.multiplier, 6.0);
  EXPECT_DOUBLE_EQ(m.offset, 0.8);  // 3 * (2 q + 0.1) + 0.5
}

TEST(UrdfLoader, CollisionPreferredAllUsedWithOrigins) {
  const std::string xml = robot(R"(
  <link name="L">
    <visual><geometry><box size="10 10 10"/></geometry></visual>
    <collision><origin xyz="1 0 0"/><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
    <collision><origin xyz="0 0 -1" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.4"/></geometry></collision>
    <collision><origin xyz="0 2 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="V"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <joint name="j" type="fixed"><parent link="L"/><child link="V"/><origin xyz="0 0 5"/></joint>
)");
  const RobotModel model = loadUrdfString(xml, ".");
  const TriangleMesh& m = model.bodies[0].mesh_B;
  EXPECT_EQ(m.numTriangles(),
            12 + cylinderMesh(0.1, 0.4).numTriangles() + sphereMesh(0.05).numTriangles() + 12);
  Envelope e;
  for (const auto& v : m.vertices) e.add(v);
  // Box at x in [0.9, 1.1]; cylinder turned to lie along y at z = -1 (|y| <= 0.2); sphere at
  // y = 2; the fixed child's visual box (no collision there) at z in [4.5, 5.5].
  EXPECT_NEAR(e.hi.x(), 1.1, 1e-12);
  EXPECT_NEAR(e.lo.z(), -1.1, 1e-12);
  EXPECT_NEAR(e.hi.y(), 2.05, 1e-12);
  EXPECT_NEAR(e.hi.z(), 5.5, 1e-12);
  EXPECT_NEAR(e.lo.x(), -0.5, 1e-12);
  EXPECT_NEAR(signedVolume(m),
              0.008 + signedVolume(cylinderMesh(0.1, 0.4)) + signedVolume(sphereMesh(0.05)) + 1.0,
              1e-12);
  expectHullContainsMesh(model.bodies[0]);
}

TEST(UrdfLoader, BrokenInertiaRegularizedWithWarningNamingTheLink) {
  const std::string xml = robot(R"(
  <link name="zero_inertia">
    <inertial><mass value="2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <collision><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
  </link>
  <link name="triangle">
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="3"/></inertial>
  </link>
  <link name="negative">
    <inertial><mass value="1"/><inertia ixx="-1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="sensor"/>
  <link name="massless"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="zero_inertia"/><child link="triangle"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="triangle"/><child link="negative"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="negative"/><child link="sensor"/></joint>
  <joint name="j4" type="fixed"><parent link="negative"/><child link="massless"/></joint>
)");
  const RobotModel model = loadUrdfString(xml, ".");
  ASSERT_EQ(model.warnings.size(), 3u);
  EXPECT_NE(model.warnings[0].find("'zero_inertia'"), std::string::npos) << model.warnings[0];
  EXPECT_NE(model.warnings[0].find("is zero"), std::string::npos) << model.warnings[0];
  EXPECT_NE(model.warnings[1].find("'triangle'"), std::string::npos) << model.warnings[1];
  EXPECT_NE(model.warnings[1].find("triangle inequality"), std::string::npos);
  EXPECT_NE(model.warnings[2].find("'negative'"), std::string::npos) << model.warnings[2];
  EXPECT_NE(model.warnings[2].find("not positive definite"), std::string::npos);
  // Solid box 0.1 x 0.2 x 0.3 of 2 kg.
  const Eigen::Matrix3d box =
      Eigen::Vector3d(2.0 / 12 * (0.04 + 0.09), 2.0 / 12 * (0.01 + 0.09), 2.0 / 12 * (0.01 + 0.04))
          .asDiagonal();
  EXPECT_TRUE(model.bodies[0].inertia.I_BBcm_B.isApprox(box, 1e-12));
  for (const auto& b : model.bodies) {
    const Eigen::Vector3d l =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(b.inertia.I_BBcm_B).eigenvalues();
    EXPECT_GT(l[0], 0.0) << b.name;
    EXPECT_GE(l[0] + l[1], l[2]) << b.name;
  }
}

TEST(UrdfLoader, PackageResolvedThroughRosPackagePath) {
  const std::string dir = makeTempDir("proprio-pkg");
  // One package found by its folder name, one by the name in its package.xml.
  std::filesystem::create_directories(dir + "/ws/my_robot/meshes");
  std::filesystem::create_directories(dir + "/ws/src/checkout_dir/meshes");
  writeFile(dir + "/ws/my_robot/meshes/unit.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  writeFile(
      dir + "/ws/src/checkout_dir/package.xml",
      "<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name>other_pkg</name>\n</package>\n");
  writeFile(dir + "/ws/src/checkout_dir/meshes/unit.obj",
            "v 0 0 0\nv 2 0 0\nv 0 2 0\nv 0 0 2\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  const std::string xml = robot(R"(
  <link name="a"><collision><geometry><mesh filename="package://my_robot/meshes/unit.obj" scale="1 1 2"/></geometry></collision></link>
  <link name="b"><collision><geometry><mesh filename="package://other_pkg/meshes/unit.obj"/></geometry></collision></link>
  <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
)");
  const char* old = std::getenv("ROS_PACKAGE_PATH");
  const std::string saved = old ? old : "";
  ::setenv("ROS_PACKAGE_PATH", ("/nonexistent:" + dir + "/ws").c_str(), 1);
  RobotModel model;
  EXPECT_NO_THROW(model = loadUrdfString(xml, dir));
  if (old)
    ::setenv("ROS_PACKAGE_PATH", saved.c_str(), 1);
  else
    ::unsetenv("ROS_PACKAGE_PATH");
  ASSERT_EQ(model.bodies.size(), 1u);
  EXPECT_NEAR(signedVolume(model.bodies[0].mesh_B), 2.0 / 6.0 + 8.0 / 6.0, 1e-12);
  // LoadOptions::packages wins over the environment.
  EXPECT_EQ(resolveMeshUri("package://my_robot/x.stl", "/base", {{"my_robot", "/given"}}),
            "/given/x.stl");
}

TEST(UrdfLoader, FileUrisAndRelativePaths) {
  EXPECT_EQ(resolveMeshUri("file:///abs/m.stl", "/base", {}), "/abs/m.stl");
  EXPECT_EQ(resolveMeshUri("meshes/../m.stl", "/base/urdf", {}), "/base/urdf/m.stl");
  EXPECT_EQ(resolveMeshUri("/abs/m.stl", "/base", {}), "/abs/m.stl");
  const std::string dir = makeTempDir("proprio-rel");
  std::filesystem::create_directories(dir + "/urdf");
  std::filesystem::create_directories(dir + "/meshes");
  writeFile(dir + "/meshes/t.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  writeFile(
      dir + "/urdf/r.urdf",
      robot(
          R"(<link name="a"><visual><geometry><mesh filename="../meshes/t.obj"/></geometry></visual></link>
  <link name="b"><visual><geometry><mesh filename="file://)" +
          dir + R"(/meshes/t.obj"/></geometry></visual></link>
  <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>)"));
  const RobotModel model = loadUrdf(dir + "/urdf/r.urdf");
  EXPECT_EQ(model.bodies[0].mesh_B.numTriangles(), 8);
  EXPECT_EQ(model.source, dir + "/urdf/r.urdf");
}

}  // namespace
}  // namespace proprio
