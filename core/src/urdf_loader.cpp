#include "proprio/core/urdf_loader.h"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include "proprio/core/convex_hull.h"
#include "proprio/core/mesh_loader.h"

namespace proprio {

namespace fs = std::filesystem;

namespace {

/// Radius of the solid sphere that stands in for a broken inertia of a link without geometry.
constexpr double kFallbackSphereRadius = 0.05;
/// Smallest box edge used when a link's geometry is flat along an axis.
constexpr double kMinBoxEdge = 1e-3;

std::string at(const std::string& file, int line) {
  return line > 0 ? file + ":" + std::to_string(line) : file;
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

/// Where each link and joint element is in the file, and the joints in document order; filled by
/// a tinyxml pre-parse that also catches what urdfdom would reject with a less helpful message.
struct XmlIndex {
  std::map<std::string, int> link_line, joint_line;
  std::map<std::string, int> joint_rank;  ///< document position of each joint

  int linkLine(const std::string& name) const {
    auto it = link_line.find(name);
    return it == link_line.end() ? 0 : it->second;
  }
  int jointLine(const std::string& name) const {
    auto it = joint_line.find(name);
    return it == joint_line.end() ? 0 : it->second;
  }
};

std::string attribute(const TiXmlElement& e, const char* name) {
  const char* v = e.Attribute(name);
  return v ? std::string(v) : std::string();
}

/// The numbers of a link's <inertial> (mass and the six inertia values) must be finite: urdfdom
/// would read "nan" or "1e999" as zero or infinity without a word.
void checkInertialNumbers(const TiXmlElement& link, const std::string& name,
                          const std::string& file) {
  const TiXmlElement* inertial = link.FirstChildElement("inertial");
  if (inertial == nullptr) return;
  const auto check = [&](const TiXmlElement* e, const char* attr, const char* unit) {
    if (e == nullptr || e->Attribute(attr) == nullptr) return;
    const std::string text = e->Attribute(attr);
    std::istringstream in(text);
    in.imbue(std::locale::classic());
    double v = 0.0;
    in >> v;
    if (in.fail() || !(in >> std::ws).eof() || !std::isfinite(v))
      throw LoadError(at(file, e->Row()) + ": link '" + name + "': <" + e->ValueStr() + " " + attr +
                      "=\"" + text + "\"> is not a finite number (expected " + unit + ")");
  };
  check(inertial->FirstChildElement("mass"), "value", "a mass in kg");
  for (const char* a : {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"})
    check(inertial->FirstChildElement("inertia"), a, "a moment of inertia in kg m^2");
}

XmlIndex preParse(const std::string& xml, const std::string& file) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  if (doc.Error())
    throw LoadError(file + ":" + std::to_string(std::max(doc.ErrorRow(), 1)) + ":" +
                    std::to_string(std::max(doc.ErrorCol(), 1)) + ": malformed XML: " +
                    doc.ErrorDesc() + " (expected a well-formed URDF document)");
  const TiXmlElement* robot = doc.RootElement();
  if (robot == nullptr || robot->ValueStr() != "robot")
    throw LoadError(at(file, robot ? robot->Row() : 1) +
                    ": expected the root element <robot>, got " +
                    (robot ? "<" + robot->ValueStr() + ">" : std::string("no element")));

  XmlIndex index;
  std::vector<std::string> links;
  for (const TiXmlElement* e = robot->FirstChildElement("link"); e;
       e = e->NextSiblingElement("link")) {
    const std::string name = attribute(*e, "name");
    if (name.empty()) throw LoadError(at(file, e->Row()) + ": <link> without a name attribute");
    if (!index.link_line.emplace(name, e->Row()).second)
      throw LoadError(at(file, e->Row()) + ": link '" + name +
                      "' is defined twice (first at line " + std::to_string(index.link_line[name]) +
                      ")");
    links.push_back(name);
    checkInertialNumbers(*e, name, file);
  }
  if (links.empty()) throw LoadError(at(file, robot->Row()) + ": robot has no <link>");

  struct MimicRef {
    std::string joint, master;
    int line;
  };
  std::vector<MimicRef> mimics;
  std::set<std::string> children;
  struct ParentRef {
    std::string link, joint;
  };
  std::map<std::string, ParentRef> parent_of;  ///< child link -> its parent link and joint
  for (const TiXmlElement* e = robot->FirstChildElement("joint"); e;
       e = e->NextSiblingElement("joint")) {
    const std::string name = attribute(*e, "name");
    const std::string where = at(file, e->Row());
    if (name.empty()) throw LoadError(where + ": <joint> without a name attribute");
    if (!index.joint_line.emplace(name, e->Row()).second)
      throw LoadError(where + ": joint '" + name + "' is defined twice (first at line " +
                      std::to_string(index.joint_line[name]) + ")");
    index.joint_rank.emplace(name, static_cast<int>(index.joint_rank.size()));
    const std::string type = attribute(*e, "type");
    if (type == "floating" || type == "planar")
      throw LoadError(where + ": joint '" + name + "' has unsupported joint type '" + type +
                      "' (expected revolute, continuous, prismatic or fixed)");
    if (type != "revolute" && type != "continuous" && type != "prismatic" && type != "fixed")
      throw LoadError(where + ": joint '" + name + "' has unknown joint type '" + type +
                      "' (expected revolute, continuous, prismatic or fixed)");
    for (const char* role : {"parent", "child"}) {
      const TiXmlElement* r = e->FirstChildElement(role);
      const std::string link = r ? attribute(*r, "link") : std::string();
      if (link.empty())
        throw LoadError(where + ": joint '" + name + "' has no <" + role + " link=\"...\"/>");
      if (!index.link_line.count(link))
        throw LoadError(at(file, r->Row()) + ": joint '" + name + "' names " + role + " link '" +
                        link + "', which is not defined");
      if (std::string(role) == "child" && !children.insert(link).second)
        throw LoadError(at(file, r->Row()) + ": link '" + link +
                        "' is the child of more than one joint (joint '" + name + "' again)");
    }
    parent_of[attribute(*e->FirstChildElement("child"), "link")] = {
        attribute(*e->FirstChildElement("parent"), "link"), name};
    if (const TiXmlElement* m = e->FirstChildElement("mimic"))
      mimics.push_back({name, attribute(*m, "joint"), m->Row()});
  }
  for (const auto& m : mimics)
    if (!index.joint_line.count(m.master))
      throw LoadError(at(file, m.line) + ": mimic joint '" + m.joint + "' follows joint '" +
                      m.master + "', which does not exist (expected the name of a joint)");

  std::vector<std::string> roots;
  for (const auto& l : links)
    if (!children.count(l)) roots.push_back(l);
  if (roots.size() != 1) {
    std::string list;
    for (const auto& r : roots)
      list +=
          (list.empty() ? "'" : ", '") + r + "' (line " + std::to_string(index.linkLine(r)) + ")";
    throw LoadError(roots.empty()
                        ? at(file, index.linkLine(links.front())) + ": link '" + links.front() +
                              "': no root link: every link is the child of a joint (a loop?)"
                        : at(file, index.linkLine(roots[1])) + ": link '" + roots[1] +
                              "': several root links (links that are no joint's child): " + list +
                              "; expected exactly one");
  }
  // One root and one parent each still lets joints close a loop away from the root (a -> b -> a).
  // urdfdom would link such a loop with owning pointers both ways and leak it when it refuses.
  std::set<std::string> tree{roots.front()};
  for (const auto& l : links) {
    std::vector<std::string> path;
    std::string at_link = l;
    while (!tree.count(at_link)) {
      if (std::find(path.begin(), path.end(), at_link) != path.end()) {
        std::string joints;
        for (auto it = std::find(path.begin(), path.end(), at_link); it != path.end(); ++it)
          joints += (joints.empty() ? "'" : ", '") + parent_of.at(*it).joint + "'";
        throw LoadError(at(file, index.jointLine(parent_of.at(at_link).joint)) + ": link '" +
                        at_link + "' is not connected to the root link '" + roots.front() +
                        "': the joints " + joints +
                        " make a loop (expected a tree: every link reached from the root)");
      }
      path.push_back(at_link);
      at_link = parent_of.at(at_link).link;
    }
    tree.insert(path.begin(), path.end());
  }
  return index;
}

/// Collects urdfdom's console_bridge messages while it parses (console_bridge is global: one
/// capture at a time).
class CaptureLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level == console_bridge::CONSOLE_BRIDGE_LOG_ERROR)
      errors += (errors.empty() ? "" : "; ") + text;
    else if (level == console_bridge::CONSOLE_BRIDGE_LOG_WARN)
      warnings.push_back(text);
  }
  std::string errors;
  std::vector<std::string> warnings;
};

/// Where urdfdom's message points: the line of the joint or link it names ("joint [NAME]",
/// "Link [NAME]"), else that of the first link.
std::string urdfdomWhere(const std::string& why, const XmlIndex& index, const std::string& file) {
  static const std::regex named(R"((joint|link)s? \[([^\]]*)\])", std::regex::icase);
  for (auto it = std::sregex_iterator(why.begin(), why.end(), named); it != std::sregex_iterator();
       ++it) {
    const std::string kind = (*it)[1].str(), name = (*it)[2].str();
    const bool joint = kind[0] == 'j' || kind[0] == 'J';
    const int line = joint ? index.jointLine(name) : index.linkLine(name);
    if (line > 0) return at(file, line) + ": " + (joint ? "joint '" : "link '") + name + "'";
  }
  int first = 0;
  for (const auto& [name, line] : index.link_line)
    if (first == 0 || line < first) first = line;
  return at(file, std::max(first, 1)) + ": <robot>";
}

urdf::ModelInterfaceSharedPtr parseWithUrdfdom(const std::string& xml, const std::string& file,
                                               const XmlIndex& index,
                                               std::vector<std::string>* warnings) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CaptureLog capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  std::string thrown;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    thrown = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  for (const auto& w : capture.warnings) warnings->push_back("urdfdom: " + w);
  if (!model) {
    std::string why = capture.errors;
    if (!thrown.empty()) why += (why.empty() ? "" : "; ") + thrown;
    throw LoadError(urdfdomWhere(why, index, file) + ": urdfdom cannot parse the URDF: " +
                    (why.empty() ? std::string("no reason given") : why));
  }
  return model;
}

Eigen::Isometry3d toIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() =
      Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
          .normalized()
          .toRotationMatrix();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return X;
}

std::optional<std::string> packageXmlName(const fs::path& dir) {
  std::ifstream in(dir / "package.xml");
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  static const std::regex name_re("<name>\\s*([^<\\s]+)\\s*</name>");
  std::smatch m;
  const std::string s = text.str();
  if (std::regex_search(s, m, name_re)) return m[1].str();
  return std::nullopt;
}

/// A folder NAME in one of the ROS_PACKAGE_PATH folders, or a folder (up to 3 levels down) whose
/// package.xml is named NAME.
std::optional<fs::path> findInRosPackagePath(const std::string& name) {
  const char* env = std::getenv("ROS_PACKAGE_PATH");
  if (env == nullptr) return std::nullopt;
  std::vector<fs::path> roots;
  std::stringstream ss(env);
  for (std::string item; std::getline(ss, item, ':');)
    if (!item.empty()) roots.emplace_back(item);
  std::error_code ec;
  for (const auto& root : roots)
    if (fs::is_directory(root / name, ec)) return root / name;
  for (const auto& root : roots) {
    if (!fs::is_directory(root, ec)) continue;
    if (packageXmlName(root) == name) return root;
    fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec);
    for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (it.depth() >= 3) it.disable_recursion_pending();
      if (it->is_directory(ec) && packageXmlName(it->path()) == name) return it->path();
    }
  }
  return std::nullopt;
}

enum class InertiaProblem { kNone, kZero, kNotFinite, kNotPositiveDefinite, kTriangleInequality };

/// Principal moments below this fraction of the largest count as zero.
constexpr double kPositiveEps = 1e-12;
/// The minimal repair raises the principal moments, and the triangle inequality's slack, to this
/// fraction of the largest moment.
constexpr double kRepairFloor = 1e-9;

InertiaProblem checkInertia(const Eigen::Matrix3d& I) {
  if (!I.allFinite()) return InertiaProblem::kNotFinite;
  if (I.isZero(0.0)) return InertiaProblem::kZero;
  const Eigen::Vector3d l = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I).eigenvalues();
  const double scale = l.cwiseAbs().maxCoeff();
  if (l[0] <= kPositiveEps * scale) return InertiaProblem::kNotPositiveDefinite;
  if (l[0] + l[1] < l[2] - kPositiveEps * scale) return InertiaProblem::kTriangleInequality;
  return InertiaProblem::kNone;
}

const char* describe(InertiaProblem p) {
  switch (p) {
    case InertiaProblem::kZero:
      return "is zero";
    case InertiaProblem::kNotFinite:
      return "is not finite";
    case InertiaProblem::kNotPositiveDefinite:
      return "is not positive definite";
    case InertiaProblem::kTriangleInequality:
      return "violates the triangle inequality";
    case InertiaProblem::kNone:
      break;
  }
  return "is valid";
}

/// The principal moments of the valid tensor nearest to one with principal moments `l` (ascending):
/// the Euclidean projection of `l` onto {x : x_0 >= f, x_0 + x_1 - x_2 >= f}, f = kRepairFloor *
/// l_2. The projection of a sorted vector onto this permutation-invariant convex set stays sorted,
/// so these two constraints are the only ones that can be active; each active set's candidate is
/// tried and the nearest feasible one kept.
Eigen::Vector3d nearestValidMoments(const Eigen::Vector3d& l) {
  const double f = kRepairFloor * l[2];
  const Eigen::Vector3d n(1.0, 1.0, -1.0);
  std::vector<Eigen::Vector3d> candidates;
  candidates.push_back(l);
  candidates.emplace_back(f, l[1], l[2]);
  candidates.push_back(l + (f - n.dot(l)) / 3.0 * n);
  candidates.emplace_back(f, 0.5 * (l[1] + l[2]), 0.5 * (l[1] + l[2]));
  const double slop = 1e-12 * l[2];
  const auto feasible = [&](const Eigen::Vector3d& x) {
    return x.minCoeff() >= f - slop && x[0] + x[1] - x[2] >= f - slop &&
           x[0] + x[2] - x[1] >= f - slop && x[1] + x[2] - x[0] >= f - slop;
  };
  Eigen::Vector3d best = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double best_d = std::numeric_limits<double>::infinity();
  for (const auto& x : candidates) {
    if (!feasible(x)) continue;
    const double d = (x - l).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = x;
    }
  }
  return best;
}

/// The minimal repair of an invalid inertia `I` (in its own frame) when it is valid up to
/// `tolerance` relative to its largest principal moment; nullopt when it is grossly invalid.
/// `moments_before` / `moments_after` receive the principal moments (ascending).
std::optional<Eigen::Matrix3d> repairMinimally(const Eigen::Matrix3d& I, double tolerance,
                                               Eigen::Vector3d* moments_before,
                                               Eigen::Vector3d* moments_after) {
  if (!I.allFinite() || I.isZero(0.0)) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(I);
  const Eigen::Vector3d l = eig.eigenvalues();
  if (!(l[2] > 0.0)) return std::nullopt;
  if (l[0] < -tolerance * l[2] || l[0] + l[1] - l[2] < -tolerance * l[2]) return std::nullopt;
  const Eigen::Vector3d x = nearestValidMoments(l);
  if (!x.allFinite()) return std::nullopt;
  const Eigen::Matrix3d V = eig.eigenvectors();
  Eigen::Matrix3d out = V * x.asDiagonal() * V.transpose();
  out = 0.5 * (out + out.transpose());
  if (checkInertia(out) != InertiaProblem::kNone) return std::nullopt;
  *moments_before = l;
  *moments_after = x;
  return out;
}

std::string vec(const Eigen::Vector3d& v) {
  return "(" + num(v.x()) + " " + num(v.y()) + " " + num(v.z()) + ")";
}

struct MassPart {
  double mass;
  Eigen::Vector3d p_BPcm;
  Eigen::Matrix3d I_PPcm_B;
};

SpatialInertia combine(const std::vector<MassPart>& parts) {
  SpatialInertia out;
  for (const auto& p : parts) {
    out.mass += p.mass;
    out.p_BBcm += p.mass * p.p_BPcm;
  }
  if (out.mass <= 0.0) return SpatialInertia{};
  out.p_BBcm /= out.mass;
  for (const auto& p : parts) {
    const Eigen::Vector3d d = p.p_BPcm - out.p_BBcm;
    out.I_BBcm_B +=
        p.I_PPcm_B + p.mass * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  }
  out.I_BBcm_B = 0.5 * (out.I_BBcm_B + out.I_BBcm_B.transpose());
  return out;
}

class Builder {
 public:
  Builder(const urdf::ModelInterface& urdf, const XmlIndex& index, std::string file,
          std::string base_dir, const LoadOptions& options)
      : urdf_(urdf),
        index_(index),
        file_(std::move(file)),
        base_dir_(std::move(base_dir)),
        options_(options) {}

  RobotModel build(std::vector<std::string> warnings) {
    model_.name = urdf_.getName();
    model_.floating_base = options_.floating_base;
    model_.warnings = std::move(warnings);
    const urdf::LinkConstSharedPtr root = urdf_.getRoot();
    if (!root) throw LoadError(file_ + ": urdfdom found no root link");
    model_.bodies.emplace_back();
    model_.bodies[0].name = root->name;
    parts_.emplace_back();
    visit(*root, 0, Eigen::Isometry3d::Identity());
    resolveMimics();
    int coordinate = 0;
    for (auto& j : model_.joints) j.coordinate = j.isMimic() ? -1 : coordinate++;
    for (size_t b = 0; b < model_.bodies.size(); ++b) finishBody(static_cast<int>(b));
    return std::move(model_);
  }

 private:
  std::string linkWhere(const std::string& link) const {
    return at(file_, index_.linkLine(link)) + ": link '" + link + "'";
  }
  std::string jointWhere(const std::string& joint) const {
    return at(file_, index_.jointLine(joint)) + ": joint '" + joint + "'";
  }

  void visit(const urdf::Link& link, int body, const Eigen::Isometry3d& X_BL) {
    model_.frames.push_back(Frame{link.name, body, X_BL});
    if (model_.bodies[body].name != link.name)
      model_.bodies[body].merged_links.push_back(link.name);
    const TriangleMesh cover_L = options_.load_meshes ? linkCover(link) : TriangleMesh{};
    model_.bodies[body].mesh_B.append(cover_L, X_BL);
    addInertia(link, cover_L, body, X_BL);

    std::vector<urdf::JointSharedPtr> joints = link.child_joints;
    std::sort(joints.begin(), joints.end(), [this](const auto& a, const auto& b) {
      return index_.joint_rank.at(a->name) < index_.joint_rank.at(b->name);
    });
    for (const auto& j : joints) {
      const urdf::LinkConstSharedPtr child = urdf_.getLink(j->child_link_name);
      if (!child) throw LoadError(jointWhere(j->name) + ": child link not found");
      const Eigen::Isometry3d X_BJ = X_BL * toIsometry(j->parent_to_joint_origin_transform);
      if (j->type == urdf::Joint::FIXED) {
        model_.fixed_joints.push_back(FixedJoint{j->name, link.name, child->name});
        visit(*child, body, X_BJ);
        continue;
      }
      const int child_body = static_cast<int>(model_.bodies.size());
      const int joint_index = static_cast<int>(model_.joints.size());
      model_.joints.push_back(makeJoint(*j, body, child_body, X_BJ));
      model_.bodies.emplace_back();
      model_.bodies.back().name = child->name;
      model_.bodies.back().parent_joint = joint_index;
      model_.bodies[body].child_joints.push_back(joint_index);
      parts_.emplace_back();
      visit(*child, child_body, Eigen::Isometry3d::Identity());
    }
  }

  Joint makeJoint(const urdf::Joint& uj, int parent_body, int child_body,
                  const Eigen::Isometry3d& X_PJ) const {
    Joint j;
    j.name = uj.name;
    j.parent_body = parent_body;
    j.child_body = child_body;
    j.X_PJ = X_PJ;
    switch (uj.type) {
      case urdf::Joint::REVOLUTE:
        j.type = JointType::kRevolute;
        break;
      case urdf::Joint::CONTINUOUS:
        j.type = JointType::kContinuous;
        break;
      case urdf::Joint::PRISMATIC:
        j.type = JointType::kPrismatic;
        break;
      default:
        throw LoadError(jointWhere(uj.name) +
                        ": unsupported joint type (expected revolute, continuous, prismatic or "
                        "fixed)");
    }
    const Eigen::Vector3d axis(uj.axis.x, uj.axis.y, uj.axis.z);
    if (!axis.allFinite() || axis.norm() < 1e-12)
      throw LoadError(jointWhere(uj.name) + ": axis (" + num(axis.x()) + " " + num(axis.y()) + " " +
                      num(axis.z()) + ") has zero length (expected a non-zero direction)");
    j.axis_J = (axis / axis.cwiseAbs().maxCoeff()).normalized();  // no overflow for huge entries
    if (uj.limits) {
      if (j.type != JointType::kContinuous) {
        j.lower = uj.limits->lower;
        j.upper = uj.limits->upper;
        if (j.lower > j.upper)
          throw LoadError(jointWhere(uj.name) + ": lower limit " + num(j.lower) +
                          " is above upper limit " + num(j.upper) + " (expected lower <= upper)");
      }
      j.effort = uj.limits->effort;
      j.velocity = uj.limits->velocity;
    }
    if (uj.dynamics) {
      j.damping = uj.dynamics->damping;
      j.friction = uj.dynamics->friction;
    }
    return j;
  }

  void resolveMimics() {
    std::map<std::string, int> by_name;
    for (size_t k = 0; k < model_.joints.size(); ++k)
      by_name[model_.joints[k].name] = static_cast<int>(k);
    // Direct masters first, then follow chains (a mimic of a mimic) to the final master.
    std::vector<int> master(model_.joints.size(), -1);
    for (size_t k = 0; k < model_.joints.size(); ++k) {
      const urdf::JointConstSharedPtr uj = urdf_.getJoint(model_.joints[k].name);
      if (!uj || !uj->mimic) continue;
      const std::string& m = uj->mimic->joint_name;
      auto it = by_name.find(m);
      if (it == by_name.end())
        throw LoadError(
            jointWhere(model_.joints[k].name) + ": mimic joint '" + model_.joints[k].name +
            "' follows joint '" + m + "', which " +
            (index_.joint_line.count(m) ? "is fixed (expected a moving joint)" : "does not exist"));
      if (it->second == static_cast<int>(k))
        throw LoadError(jointWhere(m) + ": mimic joint '" + m + "' follows itself");
      master[k] = it->second;
      model_.joints[k].mimic = Mimic{it->second, uj->mimic->multiplier, uj->mimic->offset};
    }
    for (size_t k = 0; k < model_.joints.size(); ++k) {
      Mimic& mk = model_.joints[k].mimic;
      if (mk.master < 0) continue;
      size_t steps = 0;
      while (master[mk.master] >= 0) {
        if (++steps > model_.joints.size())
          throw LoadError(jointWhere(model_.joints[k].name) + ": mimic joint '" +
                          model_.joints[k].name + "' is part of a cycle of mimic joints");
        const Mimic& next = model_.joints[mk.master].mimic;
        mk.offset += mk.multiplier * next.offset;
        mk.multiplier *= next.multiplier;
        mk.master = master[mk.master];
      }
    }
  }

  TriangleMesh linkCover(const urdf::Link& link) {
    struct Item {
      urdf::GeometrySharedPtr geometry;
      urdf::Pose origin;
    };
    std::vector<Item> items;
    for (const auto& c : link.collision_array)
      if (c) items.push_back({c->geometry, c->origin});
    if (items.empty() && link.collision)
      items.push_back({link.collision->geometry, link.collision->origin});
    if (items.empty())
      for (const auto& v : link.visual_array)
        if (v) items.push_back({v->geometry, v->origin});
    if (items.empty() && link.visual) items.push_back({link.visual->geometry, link.visual->origin});
    TriangleMesh cover;
    for (const auto& item : items)
      if (item.geometry)
        cover.append(geometryMesh(*item.geometry, link.name), toIsometry(item.origin));
    return cover;
  }

  TriangleMesh geometryMesh(const urdf::Geometry& g, const std::string& link) {
    try {
      switch (g.type) {
        case urdf::Geometry::SPHERE:
          return sphereMesh(static_cast<const urdf::Sphere&>(g).radius);
        case urdf::Geometry::BOX: {
          const auto& d = static_cast<const urdf::Box&>(g).dim;
          return boxMesh(Eigen::Vector3d(d.x, d.y, d.z));
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(g);
          return cylinderMesh(c.radius, c.length);
        }
        case urdf::Geometry::MESH:
          break;
      }
    } catch (const std::invalid_argument& e) {
      throw LoadError(linkWhere(link) + ": bad geometry: " + e.what());
    }
    const auto& m = static_cast<const urdf::Mesh&>(g);
    std::string path;
    try {
      path = resolveMeshUri(m.filename, base_dir_, options_.packages);
    } catch (const LoadError& e) {
      throw LoadError(linkWhere(link) + ": " + e.what());
    }
    const Eigen::Vector3d scale(m.scale.x, m.scale.y, m.scale.z);
    const std::string key =
        path + "|" + num(scale.x()) + "|" + num(scale.y()) + "|" + num(scale.z());
    auto it = mesh_cache_.find(key);
    if (it != mesh_cache_.end()) return it->second;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec))
      throw LoadError(linkWhere(link) + ": mesh file '" + path + "' (from '" + m.filename +
                      "') does not exist");
    try {
      return mesh_cache_.emplace(key, loadMesh(path, scale)).first->second;
    } catch (const std::exception& e) {
      throw LoadError(linkWhere(link) + ": cannot load mesh '" + m.filename + "': " + e.what());
    }
  }

  void addInertia(const urdf::Link& link, const TriangleMesh& cover_L, int body,
                  const Eigen::Isometry3d& X_BL) {
    if (!link.inertial) return;
    const urdf::Inertial& in = *link.inertial;
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    if (!std::isfinite(in.mass) || in.mass < 0.0)
      throw LoadError(linkWhere(link.name) + ": mass " + num(in.mass) +
                      " kg (expected a finite mass >= 0)");
    if (in.mass == 0.0) {
      if (!I.isZero(0.0))
        model_.warnings.push_back("link '" + link.name +
                                  "' has zero mass but a non-zero inertia; inertia ignored");
      return;
    }
    const Eigen::Isometry3d X_BI = X_BL * toIsometry(in.origin);  // I: the inertial frame
    MassPart part{in.mass, X_BI.translation(), Eigen::Matrix3d::Zero()};
    const InertiaProblem problem = checkInertia(I);
    if (problem == InertiaProblem::kNone) {
      part.I_PPcm_B = X_BI.linear() * I * X_BI.linear().transpose();
      parts_[body].push_back(part);
      return;
    }
    InertiaRepair repair;
    repair.link = link.name;
    repair.body = body;
    repair.I_written = I;
    const std::string what = "link '" + link.name + "' (" + at(file_, index_.linkLine(link.name)) +
                             "): inertia (ixx=" + num(in.ixx) + " ixy=" + num(in.ixy) +
                             " ixz=" + num(in.ixz) + " iyy=" + num(in.iyy) + " iyz=" + num(in.iyz) +
                             " izz=" + num(in.izz) + ") of mass " + num(in.mass) + " kg " +
                             describe(problem);
    std::string action;
    Eigen::Vector3d before, after;
    if (const auto fixed = repairMinimally(I, options_.inertia_repair_tolerance, &before, &after)) {
      repair.kind = InertiaRepair::Kind::kMinimal;
      repair.I_used = *fixed;
      action = " up to rounding (tolerance " + num(options_.inertia_repair_tolerance) +
               " of the largest principal moment); repaired minimally: principal moments " +
               vec(before) + " -> " + vec(after) + " kg m^2, principal axes kept";
    } else {
      repair.kind = InertiaRepair::Kind::kReplaced;
      std::string replacement;
      Eigen::Matrix3d I_L;
      if (!cover_L.vertices.empty()) {
        Eigen::Vector3d lo = cover_L.vertices[0], hi = lo;
        for (const auto& v : cover_L.vertices) {
          lo = lo.cwiseMin(v);
          hi = hi.cwiseMax(v);
        }
        const Eigen::Vector3d e = (hi - lo).cwiseMax(kMinBoxEdge);
        const Eigen::Vector3d e2 = e.cwiseProduct(e);
        I_L = (in.mass / 12.0) *
              Eigen::Vector3d(e2.y() + e2.z(), e2.x() + e2.z(), e2.x() + e2.y()).asDiagonal();
        replacement = "a solid box " + num(e.x()) + " x " + num(e.y()) + " x " + num(e.z()) +
                      " m (its geometry's bounding box)";
      } else {
        I_L = 0.4 * in.mass * kFallbackSphereRadius * kFallbackSphereRadius *
              Eigen::Matrix3d::Identity();
        replacement =
            "a solid sphere of radius " + num(kFallbackSphereRadius) + " m (it has no geometry)";
      }
      const Eigen::Matrix3d R_LI = toIsometry(in.origin).linear();
      repair.I_used = R_LI.transpose() * I_L * R_LI;
      action = "; replaced by that of " + replacement;
    }
    part.I_PPcm_B = X_BI.linear() * repair.I_used * X_BI.linear().transpose();
    repair.change_frobenius = (repair.I_used - I).norm();
    repair.relative_change = repair.change_frobenius / I.norm();
    model_.warnings.push_back(what + action + "; the tensor changed by " +
                              num(repair.change_frobenius) + " kg m^2 (Frobenius norm, " +
                              num(repair.relative_change) + " of its own)");
    model_.inertia_repairs.push_back(repair);
    parts_[body].push_back(part);
  }

  void finishBody(int b) {
    Body& body = model_.bodies[b];
    body.inertia = combine(parts_[b]);
    if (!body.inertia.p_BBcm.allFinite() || !body.inertia.I_BBcm_B.allFinite() ||
        !std::isfinite(body.inertia.mass))
      throw LoadError(linkWhere(body.name) + ": its mass properties (mass " +
                      num(body.inertia.mass) + " kg, combined over " +
                      std::to_string(1 + body.merged_links.size()) +
                      " links) are not finite (expected the sizes, masses and offsets of a robot)");
    if (b > 0 && body.inertia.mass <= 0.0)
      model_.warnings.push_back("body '" + body.name + "' (moved by joint '" +
                                model_.joints[body.parent_joint].name +
                                "') has zero mass: a dynamics engine may reject it");
    if (body.mesh_B.empty()) return;
    try {
      body.hull_B = convexHull(body.mesh_B);
    } catch (const std::invalid_argument& e) {
      model_.warnings.push_back("body '" + body.name + "': no convex hull: " + e.what());
    }
  }

  const urdf::ModelInterface& urdf_;
  const XmlIndex& index_;
  std::string file_, base_dir_;
  const LoadOptions& options_;
  RobotModel model_;
  std::vector<std::vector<MassPart>> parts_;  ///< per body
  std::map<std::string, TriangleMesh> mesh_cache_;
};

}  // namespace

std::string resolveMeshUri(const std::string& uri, const std::string& base_dir,
                           const std::map<std::string, std::string>& packages) {
  static const std::string kPackage = "package://", kFile = "file://";
  if (uri.rfind(kPackage, 0) == 0) {
    const std::string rest = uri.substr(kPackage.size());
    const size_t slash = rest.find('/');
    const std::string name = rest.substr(0, slash);
    const std::string inside = slash == std::string::npos ? std::string() : rest.substr(slash + 1);
    if (name.empty())
      throw LoadError("mesh URI '" + uri + "' names no package (expected package://NAME/path)");
    auto it = packages.find(name);
    if (it != packages.end()) return (fs::path(it->second) / inside).lexically_normal().string();
    if (auto dir = findInRosPackagePath(name)) return (*dir / inside).lexically_normal().string();
    std::string known;
    for (const auto& [k, v] : packages) known += (known.empty() ? "" : ", ") + k + "=" + v;
    const char* env = std::getenv("ROS_PACKAGE_PATH");
    throw LoadError("cannot resolve mesh URI '" + uri + "': package '" + name +
                    "' is neither in the given packages (" + (known.empty() ? "none" : known) +
                    ") nor found in ROS_PACKAGE_PATH (" +
                    (env ? "'" + std::string(env) + "'" : "unset") + "); hint: pass --package " +
                    name + "=DIR");
  }
  std::string path = uri;
  if (uri.rfind(kFile, 0) == 0) {
    path = uri.substr(kFile.size());
  } else if (const size_t scheme = uri.find("://"); scheme != std::string::npos) {
    throw LoadError("mesh URI '" + uri + "' has an unsupported scheme '" + uri.substr(0, scheme) +
                    "' (expected package://, file:// or a path)");
  }
  const fs::path p(path);
  return (p.is_absolute() ? p : fs::path(base_dir) / p).lexically_normal().string();
}

RobotModel loadUrdfString(const std::string& xml, const std::string& base_dir,
                          const LoadOptions& options, const std::string& source_name) {
  const XmlIndex index = preParse(xml, source_name);
  std::vector<std::string> warnings;
  const urdf::ModelInterfaceSharedPtr urdf = parseWithUrdfdom(xml, source_name, index, &warnings);
  return Builder(*urdf, index, source_name, base_dir, options).build(std::move(warnings));
}

RobotModel loadUrdf(const std::string& path, const LoadOptions& options) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw LoadError("loadUrdf: URDF file '" + path + "' does not exist (expected a readable file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LoadError("loadUrdf: cannot read URDF file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  const fs::path dir = fs::absolute(fs::path(path), ec).parent_path();
  RobotModel model = loadUrdfString(text.str(), dir.string(), options, path);
  model.source = path;
  return model;
}

}  // namespace proprio
