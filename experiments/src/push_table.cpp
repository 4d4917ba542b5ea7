#include "proprio/experiments/push_table.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace proprio {

namespace {

std::string lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

// The first joint of each chain whose name contains `what` (its parent joint's name does not).
std::vector<int> firstJointsNamed(const RobotModel& robot, const std::string& what) {
  std::vector<int> out;
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic() || lower(j.name).find(what) == std::string::npos) continue;
    const int pj = robot.bodies[j.parent_body].parent_joint;
    if (pj >= 0 && lower(robot.joints[pj].name).find(what) != std::string::npos) continue;
    out.push_back(static_cast<int>(k));
  }
  return out;
}

}  // namespace

const char* toString(PushSite site) { return site == PushSite::kShoulder ? "shoulder" : "elbows"; }

std::vector<ExternalForce> pushForces(const RobotModel& robot, const PushCase& c) {
  const double a = c.direction_deg * M_PI / 180.0;
  ExternalForce e;
  e.f = c.force_N * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
  e.start = c.start_s;
  e.ramp = c.ramp_s;
  std::vector<ExternalForce> out;
  if (c.site == PushSite::kShoulder) {
    const std::vector<int> sh = firstJointsNamed(robot, "shoulder");
    if (sh.size() != 2)
      throw std::invalid_argument("pushForces: robot '" + robot.name +
                                  "' needs two joints named '*shoulder*' at the top of the arms, "
                                  "found " +
                                  std::to_string(sh.size()));
    const int torso = robot.joints[sh[0]].parent_body;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    // Both shoulder joints' origins in the torso frame (through the chain when they differ).
    const std::vector<Eigen::Isometry3d> X_RB =
        robot.bodyPosesInRoot(Eigen::VectorXd::Zero(robot.dof()));
    for (int k : sh) {
      const Joint& j = robot.joints[k];
      p += X_RB[torso].inverse() * (X_RB[j.parent_body] * j.X_PJ.translation());
    }
    e.link = robot.bodies[torso].name;
    e.p_L = p / 2.0;
    e.p_L.y() = 0.0;
    out.push_back(e);
  } else {
    const std::vector<int> el = firstJointsNamed(robot, "elbow");
    if (el.size() != 2)
      throw std::invalid_argument("pushForces: robot '" + robot.name +
                                  "' needs two joints named '*elbow*', found " +
                                  std::to_string(el.size()));
    for (int k : el) {
      e.link = robot.bodies[robot.joints[k].child_body].name;
      e.p_L = Eigen::Vector3d::Zero();
      out.push_back(e);
    }
  }
  return out;
}

void PlantMotion::soles(const Plant& plant, const RobotState& x,
                        std::vector<Eigen::Vector3d>* p_W) const {
  const std::vector<Eigen::Isometry3d> X_RB = plant.robot().bodyPosesInRoot(x.q);
  p_W->clear();
  for (size_t k = 0; k < plant.footBodies().size(); ++k)
    for (const Eigen::Vector3d& v : plant.footPoints(static_cast<int>(k)))
      p_W->push_back(x.X_WB * X_RB[plant.footBodies()[k]] * v);
}

void PlantMotion::start(const Plant& plant) {
  const RobotState x = plant.trueState();
  soles(plant, x, &p0_);
  R0_ = x.X_WB.linear();
  max_tilt_rad = max_sole_motion_m = max_sole_lift_m = max_sole_slip_m = 0.0;
}

void PlantMotion::sample(const Plant& plant) {
  const RobotState x = plant.trueState();
  max_tilt_rad =
      std::max(max_tilt_rad, Eigen::AngleAxisd(R0_.transpose() * x.X_WB.linear()).angle());
  soles(plant, x, &p_);
  for (size_t i = 0; i < p_.size() && i < p0_.size(); ++i) {
    const Eigen::Vector3d d = p_[i] - p0_[i];
    max_sole_motion_m = std::max(max_sole_motion_m, d.norm());
    max_sole_lift_m = std::max(max_sole_lift_m, d.z());
    max_sole_slip_m = std::max(max_sole_slip_m, d.head<2>().norm());
  }
}

PushResult runPush(const RobotModel& robot, const PushCase& c) {
  PlantConfig config = c.base;
  config.posture = c.posture;
  config.stabilizer.enabled = c.stabilizer;
  config.contacts = pushForces(robot, c);
  const auto t0 = std::chrono::steady_clock::now();
  Plant plant(robot, config);
  PlantMotion motion;
  motion.start(plant);
  PushResult r;
  const double t_end = c.start_s + c.ramp_s + c.hold_s;
  while (plant.time() < t_end) {
    plant.step(nullptr, nullptr);
    motion.sample(plant);
    if (motion.max_tilt_rad > 0.5) {
      r.fell = true;
      break;
    }
  }
  r.max_tilt_rad = motion.max_tilt_rad;
  r.max_sole_motion_m = motion.max_sole_motion_m;
  r.max_sole_lift_m = motion.max_sole_lift_m;
  r.max_sole_slip_m = motion.max_sole_slip_m;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace proprio
