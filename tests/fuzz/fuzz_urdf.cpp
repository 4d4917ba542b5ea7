// libFuzzer harness: URDF bytes in, link meshes from tests/fuzz/fixtures. Every input either loads
// into a physically sensible model or is refused with a LoadError naming the file and the line;
// anything else (a crash, a sanitizer report, another exception) is a finding.

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_support.h"
#include "proprio/core/urdf_loader.h"

namespace {

using proprio::fuzz::fail;

void checkModel(const proprio::RobotModel& m) {
  if (m.bodies.empty() || m.joints.size() + 1 != m.bodies.size())
    fail("model shape", std::to_string(m.bodies.size()) + " bodies, " +
                            std::to_string(m.joints.size()) + " joints");
  for (const auto& b : m.bodies) {
    const auto& in = b.inertia;
    if (!std::isfinite(in.mass) || in.mass < 0.0 || !in.p_BBcm.allFinite() ||
        !in.I_BBcm_B.allFinite())
      fail("body '" + b.name + "' has non-finite or negative mass properties", "");
    if (in.mass > 0.0) {
      const Eigen::Vector3d l =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(in.I_BBcm_B).eigenvalues();
      const double s = l.cwiseAbs().maxCoeff();
      if (!(l[0] > 0.0) || l[0] + l[1] < l[2] - 1e-9 * s)
        fail("body '" + b.name + "' has a physically invalid inertia", "");
    }
    for (const auto& v : b.mesh_B.vertices)
      if (!v.allFinite()) fail("body '" + b.name + "' has a non-finite mesh vertex", "");
  }
  for (const auto& j : m.joints)
    if (!j.axis_J.allFinite() || std::abs(j.axis_J.norm() - 1.0) > 1e-9 ||
        !j.X_PJ.matrix().allFinite())
      fail("joint '" + j.name + "' has a non-finite or non-unit axis or origin", "");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string fixtures = [] {
    ::unsetenv("ROS_PACKAGE_PATH");  // only the fixture folder, never the machine's packages
    return std::string(PROPRIO_FUZZ_FIXTURES);
  }();
  const std::string xml(reinterpret_cast<const char*>(data), size);
  proprio::LoadOptions options;
  for (const char* package : {"fixture", "proprio_humanoid", "jvrc_description"})
    options.packages[package] = fixtures;
  try {
    checkModel(proprio::loadUrdfString(xml, fixtures + "/urdf", options, "fuzz.urdf"));
  } catch (const proprio::LoadError& e) {
    proprio::fuzz::checkRefusal(e.what(), "fuzz.urdf");
  }
  return 0;
}
