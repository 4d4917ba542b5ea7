#include "proprio/core/robot_model.h"

#include <stdexcept>

namespace proprio {

void TriangleMesh::append(const TriangleMesh& other, const Eigen::Isometry3d& X_ThisOther) {
  const int offset = static_cast<int>(vertices.size());
  vertices.reserve(vertices.size() + other.vertices.size());
  for (const auto& v : other.vertices) vertices.push_back(X_ThisOther * v);
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back(t.array() + offset);
}

const char* toString(JointType type) {
  switch (type) {
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
    case JointType::kFixed:
      return "fixed";
  }
  return "unknown";
}

const char* toString(InertiaRepair::Kind kind) {
  switch (kind) {
    case InertiaRepair::Kind::kMinimal:
      return "minimal";
    case InertiaRepair::Kind::kReplaced:
      return "replaced";
  }
  return "unknown";
}

int RobotModel::dof() const {
  int n = 0;
  for (const auto& j : joints) n += j.isMimic() ? 0 : 1;
  return n;
}

double RobotModel::totalMass() const {
  double m = 0.0;
  for (const auto& b : bodies) m += b.inertia.mass;
  return m;
}

namespace {
template <typename Container>
int findByName(const Container& items, const std::string& name, const char* what,
               const std::string& robot) {
  for (size_t i = 0; i < items.size(); ++i)
    if (items[i].name == name) return static_cast<int>(i);
  std::string hint;
  for (size_t i = 0; i < items.size() && i < 6; ++i) hint += (i ? ", " : "") + items[i].name;
  if (items.size() > 6) hint += ", ...";
  throw std::invalid_argument("robot '" + robot + "' has no " + what + " named '" + name +
                              "'; hint: it has " + hint);
}
}  // namespace

int RobotModel::bodyIndex(const std::string& n) const {
  // A merged URDF link names its body too.
  for (size_t i = 0; i < bodies.size(); ++i) {
    if (bodies[i].name == n) return static_cast<int>(i);
    for (const auto& m : bodies[i].merged_links)
      if (m == n) return static_cast<int>(i);
  }
  return findByName(bodies, n, "link", name);
}

int RobotModel::jointIndex(const std::string& n) const {
  return findByName(joints, n, "joint", name);
}

const Frame& RobotModel::frame(const std::string& n) const {
  return frames[findByName(frames, n, "frame", name)];
}

bool RobotModel::hasFrame(const std::string& n) const {
  for (const auto& f : frames)
    if (f.name == n) return true;
  return false;
}

int RobotModel::jointOfCoordinate(int i) const {
  for (size_t k = 0; k < joints.size(); ++k)
    if (joints[k].coordinate == i) return static_cast<int>(k);
  throw std::out_of_range("robot '" + name + "' has no joint coordinate " + std::to_string(i) +
                          "; expected 0.." + std::to_string(dof() - 1));
}

std::vector<int> RobotModel::chainTo(int body) const {
  if (body < 0 || body >= static_cast<int>(bodies.size()))
    throw std::out_of_range("body index " + std::to_string(body) + " out of range");
  std::vector<int> chain;
  for (int b = body; bodies[b].parent_joint >= 0; b = joints[bodies[b].parent_joint].parent_body)
    chain.insert(chain.begin(), bodies[b].parent_joint);
  return chain;
}

std::vector<Eigen::Isometry3d> RobotModel::bodyPosesInRoot(const Eigen::VectorXd& q) const {
  if (q.size() != dof())
    throw std::invalid_argument("bodyPosesInRoot: expected " + std::to_string(dof()) +
                                " joint coordinates, got " + std::to_string(q.size()));
  std::vector<Eigen::Isometry3d> X_RB(bodies.size(), Eigen::Isometry3d::Identity());
  for (const auto& j : joints) {
    const double qj =
        j.isMimic() ? j.mimic.multiplier * q[joints[j.mimic.master].coordinate] + j.mimic.offset
                    : q[j.coordinate];
    Eigen::Isometry3d X_JC = Eigen::Isometry3d::Identity();
    if (j.type == JointType::kPrismatic)
      X_JC.translation() = qj * j.axis_J;
    else
      X_JC.linear() = Eigen::AngleAxisd(qj, j.axis_J).toRotationMatrix();
    X_RB[j.child_body] = X_RB[j.parent_body] * j.X_PJ * X_JC;
  }
  return X_RB;
}

}  // namespace proprio
