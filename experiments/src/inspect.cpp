#include "proprio/experiments/inspect.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

namespace proprio {

namespace {

nlohmann::ordered_json finiteOrNull(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

/// Fixed joint that welds each merged link, by child link name.
std::map<std::string, std::string> weldingJoints(const RobotModel& model) {
  std::map<std::string, std::string> out;
  for (const auto& f : model.fixed_joints) out[f.child_link] = f.name;
  return out;
}

/// The axis-aligned box of a body's mesh in its own frame (empty without vertices): where on the
/// link a scenario's contact point (given in that frame) can be.
Eigen::AlignedBox3d meshBox(const Body& body) {
  Eigen::AlignedBox3d box;
  for (const auto& v : body.mesh_B.vertices) box.extend(v.cast<double>());
  return box;
}

void printBox(const Eigen::AlignedBox3d& box, std::ostream& os) {
  const auto range = [&](const char* axis, int i) {
    os << " " << axis << " [" << box.min()[i] << ", " << box.max()[i] << "]";
  };
  os << "; mesh box in the link frame (m):";
  range("x", 0);
  range("y", 1);
  range("z", 2);
}

void printBody(const RobotModel& model, int b, int depth,
               const std::map<std::string, std::string>& welds, std::ostream& os) {
  const Body& body = model.bodies[b];
  const std::string indent(2 * depth, ' ');
  os << indent;
  if (body.parent_joint >= 0) {
    const Joint& j = model.joints[body.parent_joint];
    os << "[" << j.name << ": " << toString(j.type);
    if (j.isMimic())
      os << ", mimics " << model.joints[j.mimic.master].name << " x " << j.mimic.multiplier
         << (j.mimic.offset != 0.0 ? " + " + std::to_string(j.mimic.offset) : std::string());
    else
      os << ", q" << j.coordinate;
    os << "] ";
  }
  os << body.name << "  " << body.inertia.mass << " kg, " << body.mesh_B.numTriangles()
     << " triangles, " << body.hull_B.numTriangles() << " hull faces";
  const Eigen::AlignedBox3d box = meshBox(body);
  if (!box.isEmpty()) printBox(box, os);
  os << "\n";
  for (const auto& m : body.merged_links) {
    auto it = welds.find(m);
    os << indent << "    + " << m << " (fixed joint " << (it == welds.end() ? "?" : it->second)
       << ")\n";
  }
  for (int j : body.child_joints)
    printBody(model, model.joints[j].child_body, depth + 1, welds, os);
}

}  // namespace

ModelSummary summarize(const RobotModel& model) {
  ModelSummary s;
  s.dof = model.dof();
  s.total_mass = model.totalMass();
  const std::vector<Eigen::Isometry3d> X_RB = model.bodyPosesInRoot(Eigen::VectorXd::Zero(s.dof));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (size_t b = 0; b < model.bodies.size(); ++b) {
    s.triangles += model.bodies[b].mesh_B.numTriangles();
    for (const auto& v : model.bodies[b].mesh_B.vertices) {
      const double z = (X_RB[b] * v).z();
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  }
  s.height = hi >= lo ? hi - lo : 0.0;
  return s;
}

std::string inspectText(const RobotModel& model) {
  const ModelSummary s = summarize(model);
  int mimics = 0;
  size_t merged = 0;
  for (const auto& j : model.joints) mimics += j.isMimic() ? 1 : 0;
  for (const auto& b : model.bodies) merged += b.merged_links.size();
  std::ostringstream os;
  os << std::setprecision(6);
  os << "robot " << model.name;
  if (!model.source.empty()) os << "  (" << model.source << ")";
  os << "\n  DoF " << s.dof << (model.floating_base ? " + 6 (floating base)" : " (fixed base)")
     << "; " << model.joints.size() << " moving joints (" << mimics << " mimic), "
     << model.fixed_joints.size() << " fixed joints merged\n"
     << "  " << model.bodies.size() << " bodies from " << model.bodies.size() + merged
     << " URDF links\n"
     << "  total mass " << s.total_mass << " kg; height " << s.height << " m (zero posture); "
     << s.triangles << " mesh triangles\n"
     << "  floating base: " << (model.floating_base ? "yes" : "no") << "\n\n"
     << "kinematic tree ([joint: type, coordinate] body  mass, triangles, hull faces; the mesh's "
        "box in the body frame, where contact points are given):\n";
  if (!model.bodies.empty()) printBody(model, 0, 0, weldingJoints(model), os);
  int minimal = 0;
  for (const auto& r : model.inertia_repairs)
    minimal += r.kind == InertiaRepair::Kind::kMinimal ? 1 : 0;
  os << "\ninertia repairs: " << model.inertia_repairs.size() << " (" << minimal
     << " minimal: valid up to rounding, nearest valid tensor; "
     << model.inertia_repairs.size() - minimal << " replaced: grossly invalid, geometry's box)\n";
  for (const auto& r : model.inertia_repairs)
    os << "  - " << (r.kind == InertiaRepair::Kind::kMinimal ? "minimal " : "REPLACED") << " link "
       << r.link << " (body " << model.bodies[r.body].name << "): changed by " << r.change_frobenius
       << " kg m^2 (Frobenius), " << r.relative_change << " relative\n";
  os << "\nwarnings: " << model.warnings.size() << "\n";
  for (const auto& w : model.warnings) os << "  - " << w << "\n";
  return os.str();
}

std::string inspectJsonString(const RobotModel& model) {
  const ModelSummary s = summarize(model);
  nlohmann::ordered_json j;
  j["name"] = model.name;
  j["source"] = model.source;
  j["dof"] = s.dof;
  j["nv"] = model.nv();
  j["total_mass"] = s.total_mass;
  j["height"] = s.height;
  j["floating_base"] = model.floating_base;
  const auto repairJson = [](const InertiaRepair& r) {
    return nlohmann::ordered_json{{"link", r.link},
                                  {"kind", toString(r.kind)},
                                  {"change_frobenius", finiteOrNull(r.change_frobenius)},
                                  {"relative_change", finiteOrNull(r.relative_change)}};
  };
  std::vector<nlohmann::ordered_json> body_repairs(model.bodies.size(),
                                                   nlohmann::ordered_json::array());
  for (const auto& r : model.inertia_repairs) body_repairs[r.body].push_back(repairJson(r));
  j["links"] = nlohmann::ordered_json::array();
  for (size_t b = 0; b < model.bodies.size(); ++b) {
    const Body& body = model.bodies[b];
    const Eigen::AlignedBox3d box = meshBox(body);
    const auto corner = [](const Eigen::Vector3d& v) {
      return nlohmann::ordered_json{v.x(), v.y(), v.z()};
    };
    j["links"].push_back(
        {{"name", body.name},
         {"mass", body.inertia.mass},
         {"triangles", body.mesh_B.numTriangles()},
         {"hull_faces", body.hull_B.numTriangles()},
         {"mesh_box", box.isEmpty() ? nlohmann::ordered_json(nullptr)
                                    : nlohmann::ordered_json{{"min", corner(box.min())},
                                                             {"max", corner(box.max())}}},
         {"merged_links", body.merged_links},
         {"parent_joint", body.parent_joint >= 0
                              ? nlohmann::ordered_json(model.joints[body.parent_joint].name)
                              : nlohmann::ordered_json(nullptr)},
         {"inertia_repairs", body_repairs[b]}});
  }
  j["joints"] = nlohmann::ordered_json::array();
  for (const auto& jt : model.joints)
    j["joints"].push_back(
        {{"name", jt.name},
         {"type", toString(jt.type)},
         {"parent", model.bodies[jt.parent_body].name},
         {"child", model.bodies[jt.child_body].name},
         {"mimic", jt.isMimic() ? nlohmann::ordered_json(model.joints[jt.mimic.master].name)
                                : nlohmann::ordered_json(nullptr)},
         {"multiplier", jt.mimic.multiplier},
         {"offset", jt.mimic.offset},
         {"coordinate", jt.coordinate},
         {"lower", finiteOrNull(jt.lower)},
         {"upper", finiteOrNull(jt.upper)}});
  j["fixed_joints"] = nlohmann::ordered_json::array();
  for (const auto& f : model.fixed_joints)
    j["fixed_joints"].push_back(
        {{"name", f.name}, {"parent", f.parent_link}, {"child", f.child_link}});
  j["inertia_repairs"] = nlohmann::ordered_json::array();
  for (const auto& r : model.inertia_repairs) j["inertia_repairs"].push_back(repairJson(r));
  j["warnings"] = model.warnings;
  return j.dump(2) + "\n";
}

}  // namespace proprio
