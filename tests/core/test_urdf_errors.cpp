#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const char* kLimit = R"(<limit lower="-1" upper="1" effort="1" velocity="1"/>)";

/// Writes `xml` to a fresh folder, loads it, and returns the error message (fails if none).
std::string loadError(const std::string& xml, std::string* path_out = nullptr,
                      const LoadOptions& options = {}) {
  const std::string dir = test::makeTempDir("proprio-bad-urdf");
  const std::string path = dir + "/bad.urdf";
  test::writeFile(path, xml);
  if (path_out) *path_out = path;
  try {
    loadUrdf(path, options);
  } catch (const LoadError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a LoadError for:\n" << xml;
  return "";
}

void expectContains(const std::string& message, const std::vector<std::string>& parts) {
  for (const auto& p : parts)
    EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
}

std::string twoLinks(const std::string& joint) {
  return "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"b\"/>\n" + joint + "\n</robot>\n";
}

TEST(UrdfErrors, MissingFile) {
  try {
    loadUrdf("/nonexistent/robot.urdf");
    FAIL();
  } catch (const LoadError& e) {
    expectContains(e.what(), {"/nonexistent/robot.urdf", "does not exist"});
  }
}

TEST(UrdfErrors, MalformedXmlNamesFileAndLine) {
  std::string path;
  const std::string msg = loadError(
      "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"a\">\n  <link "
      "name=\"b\"/>\n</robot>\n",
      &path);
  expectContains(msg, {path + ":", "malformed XML"});
  // tinyxml reports where the unclosed element is, on a line of the file.
  EXPECT_TRUE(msg.find(path + ":3:") != std::string::npos ||
              msg.find(path + ":5:") != std::string::npos)
      << msg;
}

TEST(UrdfErrors, NotARobot) {
  expectContains(loadError("<model name=\"x\"/>\n"),
                 {"expected the root element <robot>", "<model>"});
}

TEST(UrdfErrors, UnknownJointType) {
  std::string path;
  const std::string msg =
      loadError(twoLinks("<joint name=\"ball\" type=\"spherical\"><parent link=\"a\"/><child "
                         "link=\"b\"/></joint>"),
                &path);
  expectContains(msg, {path + ":4", "joint 'ball'", "unknown joint type 'spherical'"});
}

TEST(UrdfErrors, FloatingAndPlanarUnsupported) {
  for (const std::string type : {"floating", "planar"}) {
    const std::string msg =
        loadError(twoLinks("<joint name=\"free\" type=\"" + type +
                           "\"><parent link=\"a\"/><child link=\"b\"/></joint>"));
    expectContains(msg, {"joint 'free'", "unsupported joint type '" + type + "'"});
  }
}

TEST(UrdfErrors, SeveralRootsAllNamed) {
  std::string path;
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"torso\"/>\n<link name=\"arm\"/>\n<link "
      "name=\"stray\"/>\n<joint name=\"j\" type=\"fixed\"><parent link=\"torso\"/><child "
      "link=\"arm\"/></joint>\n<link name=\"lost\"/>\n</robot>\n",
      &path);
  expectContains(
      msg, {path, "several root links", "'torso' (line 2)", "'stray' (line 4)", "'lost' (line 6)"});
  EXPECT_EQ(msg.find("'arm'"), std::string::npos) << msg;
}

// One root and one parent per link, but two joints close a loop away from the root. urdfdom
// accepted it and leaked the loop (found by the URDF fuzzer under LeakSanitizer); it is refused
// first, naming the joints of the loop.
TEST(UrdfErrors, LoopAwayFromTheRootNamesItsJoints) {
  std::string path;
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"base\"/>\n<link name=\"a\"/>\n<link name=\"b\"/>\n"
      "<link name=\"c\"/>\n"
      "<joint name=\"ja\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint>\n"
      "<joint name=\"jb\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n"
      "<joint name=\"jc\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint>\n"
      "</robot>\n",
      &path);
  expectContains(msg, {path, "not connected to the root link 'base'", "make a loop"});
  EXPECT_TRUE(msg.find("'ja', 'jb'") != std::string::npos ||
              msg.find("'jb', 'ja'") != std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("'jc'"), std::string::npos) << msg;
}

TEST(UrdfErrors, ALinkThatIsItsOwnParentIsALoop) {
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"base\"/>\n<link name=\"a\"/>\n"
      "<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"a\"/></joint>\n"
      "</robot>\n");
  expectContains(msg, {":4: link 'a' is not connected to the root link 'base'", "'j' make a loop"});
}

TEST(UrdfErrors, MimicPointingNowhereNamesBothJoints) {
  std::string path;
  const std::string msg = loadError(
      twoLinks(std::string("<joint name=\"finger\" type=\"revolute\"><parent link=\"a\"/><child "
                           "link=\"b\"/>") +
               kLimit + "\n<mimic joint=\"thumb\" multiplier=\"2\"/></joint>"),
      &path);
  expectContains(msg, {path + ":5", "mimic joint 'finger'", "'thumb'", "does not exist"});
}

TEST(UrdfErrors, MimicOfAFixedJoint) {
  const std::string msg = loadError(
      "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>"
      "<joint name=\"weld\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>"
      "<joint name=\"j\" type=\"revolute\"><parent link=\"b\"/><child link=\"c\"/>" +
      std::string(kLimit) + "<mimic joint=\"weld\"/></joint></robot>");
  expectContains(msg, {"mimic joint 'j'", "'weld'", "fixed"});
}

TEST(UrdfErrors, MissingMeshNamesFileAndLink) {
  std::string path;
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"shin\">\n<collision><geometry><mesh "
      "filename=\"meshes/shin.stl\"/></geometry></collision>\n</link>\n</robot>\n",
      &path);
  expectContains(msg, {path + ":2", "link 'shin'", "meshes/shin.stl", "does not exist"});
}

TEST(UrdfErrors, UnknownPackageNamesUriAndLink) {
  std::string path;
  LoadOptions options;
  options.packages["some_other_pkg"] = "/tmp";
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"foot\">\n<visual><geometry><mesh "
      "filename=\"package://nowhere_pkg/meshes/foot.dae\"/></geometry></visual>\n</link>\n</"
      "robot>\n",
      &path, options);
  expectContains(msg, {path + ":2", "link 'foot'", "package://nowhere_pkg/meshes/foot.dae",
                       "package 'nowhere_pkg'", "ROS_PACKAGE_PATH", "some_other_pkg"});
}

TEST(UrdfErrors, UndefinedLinkInJoint) {
  const std::string msg = loadError(twoLinks(
      "<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"ghost\"/></joint>"));
  expectContains(msg, {"joint 'j'", "child link 'ghost'", "not defined"});
}

TEST(UrdfErrors, DuplicateLink) {
  const std::string msg =
      loadError("<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"a\"/>\n</robot>");
  expectContains(msg, {":3", "link 'a' is defined twice", "line 2"});
}

TEST(UrdfErrors, NegativeMass) {
  const std::string msg = loadError(
      "<robot name=\"r\">\n<link name=\"a\"><inertial><mass value=\"-1\"/><inertia ixx=\"1\" "
      "ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>\n</robot>");
  expectContains(msg, {"link 'a'", "mass -1"});
}

TEST(UrdfErrors, UrdfdomRejectionIsReportedWithTheFile) {
  // A revolute joint without <limit>: urdfdom refuses it; its reason is passed on.
  std::string path;
  const std::string msg =
      loadError(twoLinks("<joint name=\"elbow\" type=\"revolute\"><parent link=\"a\"/><child "
                         "link=\"b\"/></joint>"),
                &path);
  expectContains(msg, {path, "urdfdom", "elbow"});
}

TEST(UrdfErrors, LowerAboveUpper) {
  const std::string msg = loadError(
      twoLinks("<joint name=\"knee\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>"
               "<limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/></joint>"));
  expectContains(msg, {"joint 'knee'", "lower limit 1", "upper limit -1"});
}

TEST(UrdfErrors, ZeroAxis) {
  const std::string msg = loadError(
      twoLinks(std::string("<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child "
                           "link=\"b\"/><axis xyz=\"0 0 0\"/>") +
               kLimit + "</joint>"));
  expectContains(msg, {"joint 'j'", "zero length"});
}

}  // namespace
}  // namespace proprio
