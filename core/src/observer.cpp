#include "proprio/core/observer.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "observer_dynamics.h"
#include "proprio/core/filters.h"
#include "proprio/core/mesh_query.h"

namespace proprio {

namespace {

constexpr int kMaxCrossings = 256;

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument("Observer: " + what);
}

// A force/torque sensor: the body it is on and its frame S in that body.
struct Sensor {
  int body = -1;
  Eigen::Isometry3d X_BS = Eigen::Isometry3d::Identity();
  Eigen::Vector3d p_BSole = Eigen::Vector3d::Zero();  // the foot's sole point, in the body frame
  bool anchored = false;
  Eigen::Vector3d p_WFo_anchor = Eigen::Vector3d::Zero();  // foot body origin while it stands
  // The sole's extent in the body frame (bounding box of the hull's bottom vertices) and height.
  Eigen::Vector2d sole_lo = Eigen::Vector2d::Zero(), sole_hi = Eigen::Vector2d::Zero();
  double sole_z = 0.0;
  bool has_sole = false;
};

// Which bodies' surfaces a line is intersected with.
enum class Scope { kSelf, kSubtree, kSuccessors };

// A candidate crossing of the line with a body's surface.
struct Candidate {
  LineCrossing c;
  int body = -1;
};

}  // namespace

struct Observer::Impl {
  ObserverConfig cfg;
  RobotModel robot;
  detail::TreeDynamics dyn;
  int nv = 0, dof = 0, ns = 0;
  double weight = 0.0, threshold = 0.0;

  std::vector<int> coordinate_of_layout;  // layout joint index -> independent coordinate
  std::vector<Sensor> sensors;
  Eigen::Isometry3d X_BI = Eigen::Isometry3d::Identity();  // IMU frame in the root body
  Eigen::VectorXd joint_thresholds;                        // per coordinate

  std::vector<MeshQuery> mesh, hull;
  std::vector<std::vector<int>> subtree;  // bodies below each body (itself first)

  // Filters and signal buffers. Channels: q | dq | tau | wrenches (6 per sensor) | quaternion (4)
  // | angular velocity in W (3) | IMU origin acceleration in W (3).
  DifferentiatorBank bank;
  Eigen::VectorXd u, q, dq, ddq, tau;
  int ch_q = 0, ch_dq = 0, ch_tau = 0, ch_w = 0, ch_quat = 0, ch_omega = 0, ch_acc = 0, nch = 0;
  Eigen::Vector4d last_quat = Eigen::Vector4d(0, 0, 0, 1);

  Eigen::VectorXd nu_dot, raw_residual, residual, prev_dq;
  // ObserverConfig::model_at_midpoint: the previous sample's q and base orientation, the midpoint.
  Eigen::VectorXd prev_q, mid_q, mid_dq;
  Eigen::Matrix3d prev_R_WB = Eigen::Matrix3d::Identity();
  // Standstill calibration (ObserverConfig::tare_time): samples in the window, those skipped
  // while the filters settle, samples seen so far, their sum, and the offset subtracted.
  int tare_samples = 0, tare_skip = 0, tare_count = 0;
  Eigen::VectorXd tare_sum, offset;
  Eigen::VectorXd tare_tau_sum, tare_tau;  // the motor torques over the same window, their mean
  Eigen::Vector3d prev_omega = Eigen::Vector3d::Zero();
  std::vector<AppliedWrench> wrenches;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;
  Eigen::VectorXd ratio;  // per joint: |tau_delta| / threshold (0 for mimic joints)
  Eigen::VectorXd score;  // per body: largest ratio above 1 in its subtree (0 if none)
  std::vector<int> rows;  // rows used for the line
  std::vector<char> row_used;
  std::vector<LineCrossing> crossings;
  std::vector<Candidate> candidates;

  // Input checks: the last valid value of every channel (held in place of a bad one), the
  // channel vector of the previous sample and the interpolation buffer for a bridged gap, which
  // coordinates' torque readings are saturated, and whether a force/torque reading is.
  SensorFrame clean;
  Eigen::VectorXd u_last, u_bridge;
  std::vector<char> saturated;  // per coordinate
  Eigen::VectorXd effort;       // URDF effort limit per coordinate (infinite: none)
  bool ft_saturated = false;
  double last_t = 0.0, dt = 0.0, settling = 0.0;
  bool fresh = true;  // the filters start at the next sample (first sample or restart)

  // Sample-to-sample state.
  bool first = true;
  bool detected = false;
  int above = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_WB = Eigen::Matrix3d::Identity();
  bool has_previous_point = false;
  Eigen::Vector3d previous_p_WC = Eigen::Vector3d::Zero();
  int stance_lost_samples = 0;  // samples left in the stance-lost hold

  Estimate est;

  Impl(const RobotModel& model, const SensorLayout& layout, const ObserverConfig& config);
  void readSignals(const SensorFrame& frame, int bridge);
  void flag(InputFault fault, int channel);
  bool cleanInput(const SensorFrame& frame);
  void checkSaturation();
  void clearContact() {
    est.body = est.searched_body = -1;
    est.line_determined = false;
    est.line_rank = est.line_rows = 0;
    est.p_WL.setZero();
    est.d_W.setZero();
    est.point_found = false;
    est.point_method = PointMethod::kNone;
    est.p_WC.setZero();
    est.p_BC.setZero();
    est.miss_distance = 0.0;
  }
  /// The signals the residual uses: low-passed (delay matching) or as sampled.
  const Eigen::VectorXd& signals() const {
    return cfg.residual == ObserverConfig::Residual::kAcceleration && cfg.delay_matching
               ? bank.value()
               : u;
  }
  void computeResidual();
  void odometry();
  bool standing() const;
  void isolate();
  void lineOfAction();
  void contactPoint();
  bool select(int first_candidate, Candidate* chosen) const;
  int collect(const std::vector<MeshQuery>& surfaces, int body, const Eigen::Vector3d& p_W0L,
              const Eigen::Vector3d& d_W, Scope scope);
};

namespace {

void checkConfig(const ObserverConfig& c) {
  if (!(c.rate > 0.0)) fail("expected rate > 0 Hz, got " + std::to_string(c.rate));
  if (!(c.threshold_ratio >= 0.0))
    fail("expected threshold_ratio >= 0, got " + std::to_string(c.threshold_ratio));
  if (!(c.threshold_abs >= 0.0))
    fail("expected threshold_abs >= 0 N, got " + std::to_string(c.threshold_abs));
  if (!(c.release_ratio > 0.0 && c.release_ratio <= 1.0))
    fail("expected release_ratio in (0, 1], got " + std::to_string(c.release_ratio));
  if (c.debounce < 0) fail("expected debounce >= 0, got " + std::to_string(c.debounce));
  if (!(c.tare_time >= 0.0 && std::isfinite(c.tare_time)))
    fail("expected tare_time >= 0 s, got " + std::to_string(c.tare_time));
  if (!(c.momentum_gain > 0.0 && c.momentum_gain < c.rate))
    fail("expected 0 < momentum_gain < rate = " + std::to_string(c.rate) + " 1/s, got " +
         std::to_string(c.momentum_gain));
  if (!(c.joint_threshold >= 0.0))
    fail("expected joint_threshold >= 0 N m, got " + std::to_string(c.joint_threshold));
  if (!(c.stiffness_deflection >= 0.0))
    fail("expected stiffness_deflection >= 0 rad, got " + std::to_string(c.stiffness_deflection));
  if (!(c.friction_margin >= 0.0))
    fail("expected friction_margin >= 0, got " + std::to_string(c.friction_margin));
  if (!(c.rank_tolerance > 0.0 && c.rank_tolerance < 1.0))
    fail("expected rank_tolerance in (0, 1), got " + std::to_string(c.rank_tolerance));
  if (!(c.stance_ratio > 0.0 && c.stance_ratio < 1.0))
    fail("expected stance_ratio in (0, 1), got " + std::to_string(c.stance_ratio));
  if (!(c.gap_ratio > 1.0 && std::isfinite(c.gap_ratio)))
    fail("expected gap_ratio > 1 (sample periods), got " + std::to_string(c.gap_ratio));
  if (!(c.max_bridged_gap >= 0.0 && std::isfinite(c.max_bridged_gap)))
    fail("expected max_bridged_gap >= 0 s, got " + std::to_string(c.max_bridged_gap));
  if (!(c.ft_force_range >= 0.0) || !(c.ft_torque_range >= 0.0))
    fail("expected ft_force_range and ft_torque_range >= 0, got " +
         std::to_string(c.ft_force_range) + " and " + std::to_string(c.ft_torque_range));
  if (!(c.stance_edge >= 0.0 && c.stance_edge < 0.5))
    fail("expected stance_edge in [0, 0.5), got " + std::to_string(c.stance_edge));
  if (!(c.stance_tilt_rate > 0.0))
    fail("expected stance_tilt_rate > 0 rad/s, got " + std::to_string(c.stance_tilt_rate));
  if (!(c.stance_load_tolerance > 0.0))
    fail("expected stance_load_tolerance > 0, got " + std::to_string(c.stance_load_tolerance));
  if (!(c.stance_hold >= 0.0 && std::isfinite(c.stance_hold)))
    fail("expected stance_hold >= 0 s, got " + std::to_string(c.stance_hold));
}

// Settling time (2 %) of the step response of a one-channel differentiator bank, s.
double bankSettlingTime(double rate, double cutoff, double damping) {
  DifferentiatorBank b(1, rate, cutoff, damping);
  b.reset(Eigen::VectorXd::Zero(1));
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
  int last_outside = 0;
  const int n = static_cast<int>(std::ceil(100.0 * rate / cutoff));
  for (int k = 1; k <= n; ++k) {
    b.update(one);
    if (std::abs(b.value()[0] - 1.0) > 0.02) last_outside = k;
  }
  return last_outside / rate;
}

int jointByName(const RobotModel& robot, const std::string& name, const char* where) {
  for (size_t k = 0; k < robot.joints.size(); ++k)
    if (robot.joints[k].name == name) return static_cast<int>(k);
  fail(std::string(where) + ": unknown joint '" + name + "' (hint: names of moving URDF joints)");
}

// Sole point of a foot body: a frame on it whose name contains "sole", else the centroid of its
// hull's bottom vertices (within 1 mm of the lowest), else the body origin.
Eigen::Vector3d solePoint(const RobotModel& robot, int body) {
  for (const Frame& f : robot.frames)
    if (f.body == body && f.name.find("sole") != std::string::npos) return f.X_BF.translation();
  const TriangleMesh& h =
      robot.bodies[body].hull_B.empty() ? robot.bodies[body].mesh_B : robot.bodies[body].hull_B;
  if (h.vertices.empty()) return Eigen::Vector3d::Zero();
  double zmin = std::numeric_limits<double>::infinity();
  for (const auto& v : h.vertices) zmin = std::min(zmin, v.z());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& v : h.vertices)
    if (v.z() <= zmin + 1e-3) {
      sum += v;
      ++n;
    }
  return sum / n;
}

}  // namespace

Observer::Impl::Impl(const RobotModel& model, const SensorLayout& layout,
                     const ObserverConfig& config)
    : cfg(config), robot(model), dyn(robot, config.gravity) {
  checkConfig(cfg);
  if (!robot.floating_base)
    fail("expected a floating-base model, got a fixed base (hint: LoadOptions::floating_base)");
  nv = robot.nv();
  dof = robot.dof();
  weight = robot.totalMass() * cfg.gravity;
  threshold = cfg.threshold_abs > 0.0 ? cfg.threshold_abs : cfg.threshold_ratio * weight;

  // Joints of the layout.
  if (static_cast<int>(layout.joints.size()) != dof)
    fail("expected " + std::to_string(dof) + " layout joints (the independent joints), got " +
         std::to_string(layout.joints.size()));
  coordinate_of_layout.assign(dof, -1);
  std::vector<char> seen(dof, 0);
  for (int i = 0; i < dof; ++i) {
    const int k = jointByName(robot, layout.joints[i], "layout.joints");
    const Joint& j = robot.joints[k];
    if (j.isMimic()) fail("layout joint '" + j.name + "' is a mimic joint (no coordinate)");
    if (seen[j.coordinate]) fail("layout joint '" + j.name + "' appears twice");
    seen[j.coordinate] = 1;
    coordinate_of_layout[i] = j.coordinate;
  }

  // Sensors.
  if (layout.force_sensors.empty()) fail("expected at least one force sensor in the layout");
  for (const ForceSensorSpec& s : layout.force_sensors) {
    if (!robot.hasFrame(s.frame))
      fail("unknown force sensor frame '" + s.frame + "' (sensor '" + s.name + "')");
    const Frame& f = robot.frame(s.frame);
    Sensor sensor;
    sensor.body = f.body;
    sensor.X_BS = f.X_BF;
    sensor.p_BSole = solePoint(robot, f.body);
    {
      const Body& b = robot.bodies[f.body];
      const TriangleMesh& h = b.hull_B.empty() ? b.mesh_B : b.hull_B;
      double zmin = std::numeric_limits<double>::infinity();
      for (const auto& v : h.vertices) zmin = std::min(zmin, v.z());
      sensor.sole_lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
      sensor.sole_hi = -sensor.sole_lo;
      for (const auto& v : h.vertices)
        if (v.z() <= zmin + 2e-3) {
          sensor.sole_lo = sensor.sole_lo.cwiseMin(v.head<2>());
          sensor.sole_hi = sensor.sole_hi.cwiseMax(v.head<2>());
          sensor.has_sole = true;
        }
      sensor.sole_z = sensor.has_sole ? zmin : 0.0;
    }
    sensors.push_back(sensor);
  }
  ns = static_cast<int>(sensors.size());
  if (!robot.hasFrame(layout.imu_frame)) fail("unknown IMU frame '" + layout.imu_frame + "'");
  const Frame& imu = robot.frame(layout.imu_frame);
  if (imu.body != 0)
    fail("IMU frame '" + layout.imu_frame + "' is on body '" + robot.bodies[imu.body].name +
         "', expected the root body '" + robot.bodies[0].name + "'");
  X_BI = imu.X_BF;

  // Isolation thresholds.
  joint_thresholds = Eigen::VectorXd::Constant(dof, cfg.joint_threshold);
  for (const auto& [name, value] : cfg.joint_thresholds) {
    const Joint& j = robot.joints[jointByName(robot, name, "joint_thresholds")];
    if (j.isMimic()) fail("joint_thresholds: '" + name + "' is a mimic joint");
    if (!(value >= 0.0))
      fail("joint_thresholds: '" + name + "' expected >= 0, got " + std::to_string(value));
    joint_thresholds[j.coordinate] = value;
  }
  for (const auto* table : {&cfg.joint_friction, &cfg.joint_stiffness}) {
    const char* what = table == &cfg.joint_friction ? "joint_friction" : "joint_stiffness";
    for (const auto& [name, value] : *table) {
      const Joint& j = robot.joints[jointByName(robot, name, what)];
      if (j.isMimic()) fail(std::string(what) + ": '" + name + "' is a mimic joint");
      if (!(value >= 0.0))
        fail(std::string(what) + ": '" + name + "' expected >= 0, got " + std::to_string(value));
    }
  }
  if (cfg.isolation == ObserverConfig::Isolation::kRobust) {
    for (const Joint& j : robot.joints) {
      if (j.isMimic()) continue;
      const auto it = cfg.joint_friction.find(j.name);
      const double friction = it != cfg.joint_friction.end() ? it->second
                              : cfg.use_model_friction       ? j.friction
                                                             : 0.0;
      const auto k = cfg.joint_stiffness.find(j.name);
      const double stiffness = k != cfg.joint_stiffness.end() ? k->second : 0.0;
      joint_thresholds[j.coordinate] =
          std::max(joint_thresholds[j.coordinate],
                   cfg.friction_margin * (friction + stiffness * cfg.stiffness_deflection));
    }
  }

  // Surfaces and subtrees.
  const int nb = static_cast<int>(robot.bodies.size());
  mesh.reserve(nb);
  hull.reserve(nb);
  for (const Body& b : robot.bodies) {
    mesh.emplace_back(b.mesh_B);
    hull.emplace_back(b.hull_B);
  }
  subtree.assign(nb, {});
  for (int b = nb - 1; b >= 0; --b) {
    subtree[b].push_back(b);
    for (int k : robot.bodies[b].child_joints) {
      const int c = robot.joints[k].child_body;
      subtree[b].insert(subtree[b].end(), subtree[c].begin(), subtree[c].end());
    }
  }

  // Signals.
  ch_q = 0;
  ch_dq = dof;
  ch_tau = 2 * dof;
  ch_w = 3 * dof;
  ch_quat = ch_w + 6 * ns;
  ch_omega = ch_quat + 4;
  ch_acc = ch_omega + 3;
  nch = ch_acc + 3;
  bank = DifferentiatorBank(nch, cfg.rate, cfg.filter_cutoff, cfg.filter_damping);
  u = Eigen::VectorXd::Zero(nch);
  q = dq = ddq = tau = prev_dq = prev_q = mid_q = mid_dq = Eigen::VectorXd::Zero(dof);
  nu_dot = raw_residual = residual = Eigen::VectorXd::Zero(nv);
  tare_sum = offset = Eigen::VectorXd::Zero(nv);
  tare_tau_sum = tare_tau = Eigen::VectorXd::Zero(dof);
  tare_samples = static_cast<int>(std::lround(cfg.tare_time * cfg.rate));
  tare_skip = tare_samples / 2;
  wrenches.resize(ns);
  for (int s = 0; s < ns; ++s) {
    wrenches[s].body = sensors[s].body;
    wrenches[s].p_BQ = sensors[s].X_BS.translation();
  }
  J.setZero(6, nv);
  ratio = Eigen::VectorXd::Zero(robot.joints.size());
  score = Eigen::VectorXd::Zero(nb);
  rows.reserve(nv);
  row_used.assign(nv, 0);
  crossings.reserve(kMaxCrossings);
  candidates.reserve(kMaxCrossings);
  est.residual = Eigen::VectorXd::Zero(nv);

  clean.resize(layout);
  u_last = u_bridge = Eigen::VectorXd::Zero(nch);
  saturated.assign(dof, 0);
  effort = Eigen::VectorXd::Constant(dof, std::numeric_limits<double>::infinity());
  for (const Joint& j : robot.joints)
    if (!j.isMimic()) effort[j.coordinate] = j.effort;
  dt = 1.0 / cfg.rate;
  settling = cfg.residual == ObserverConfig::Residual::kMomentum
                 ? std::log(50.0) / cfg.momentum_gain
                 : bankSettlingTime(cfg.rate, cfg.filter_cutoff, cfg.filter_damping);
}

void Observer::Impl::flag(InputFault fault, int channel) {
  const std::uint32_t bit = faultBit(fault);
  if (est.fault == InputFault::kNone || fault < est.fault) {
    est.fault = fault;
    est.fault_channel = channel;
  }
  est.faults |= bit;
}

// Copies the frame into `clean`, holding every non-finite channel (and a quaternion far from unit
// norm) at its last valid value. Returns false when a channel is bad and nothing is held yet.
bool Observer::Impl::cleanInput(const SensorFrame& frame) {
  bool ok = true;
  const auto take = [&](double v, double* held, int channel) {
    if (std::isfinite(v)) {
      *held = v;
    } else {
      flag(InputFault::kInvalidValue, channel);
      ok = false;
    }
  };
  for (int i = 0; i < dof; ++i) {
    take(frame.q[i], &clean.q[i], 1 + 3 * i);
    take(frame.dq[i], &clean.dq[i], 2 + 3 * i);
    take(frame.tau[i], &clean.tau[i], 3 + 3 * i);
  }
  const int ch_wrench = 1 + 3 * dof, ch_imu = ch_wrench + 6 * ns;
  for (int s = 0; s < ns; ++s)
    for (int k = 0; k < 3; ++k) {
      take(frame.wrenches[s].f_S[k], &clean.wrenches[s].f_S[k], ch_wrench + 6 * s + k);
      take(frame.wrenches[s].tau_S[k], &clean.wrenches[s].tau_S[k], ch_wrench + 6 * s + 3 + k);
    }
  const Eigen::Quaterniond& q = frame.imu.q_WI;
  const double norm = q.coeffs().norm();
  if (std::isfinite(norm) && std::abs(norm - 1.0) <= 0.1) {
    clean.imu.q_WI = q;
  } else {
    flag(InputFault::kInvalidValue, ch_imu);
    ok = false;
  }
  for (int k = 0; k < 3; ++k) {
    take(frame.imu.w_WI_I[k], &clean.imu.w_WI_I[k], ch_imu + 4 + k);
    take(frame.imu.a_I[k], &clean.imu.a_I[k], ch_imu + 7 + k);
  }
  return ok || !first;
}

// Saturation flags of the (clean) sample.
void Observer::Impl::checkSaturation() {
  ft_saturated = false;
  for (int i = 0; i < dof; ++i) {
    const int c = coordinate_of_layout[i];
    const double limit = effort[c];
    saturated[c] = cfg.effort_saturation && std::isfinite(limit) && limit > 0.0 &&
                   std::abs(clean.tau[i]) >= limit;
    if (saturated[c]) flag(InputFault::kSaturated, 3 + 3 * i);
  }
  const int ch_wrench = 1 + 3 * dof;
  for (int s = 0; s < ns; ++s)
    for (int k = 0; k < 3; ++k) {
      const bool f =
          cfg.ft_force_range > 0.0 && std::abs(clean.wrenches[s].f_S[k]) >= cfg.ft_force_range;
      const bool t =
          cfg.ft_torque_range > 0.0 && std::abs(clean.wrenches[s].tau_S[k]) >= cfg.ft_torque_range;
      if (f) flag(InputFault::kSaturated, ch_wrench + 6 * s + k);
      if (t) flag(InputFault::kSaturated, ch_wrench + 6 * s + 3 + k);
      ft_saturated = ft_saturated || f || t;
    }
}

// Gathers the sample into the channel vector, runs the filter bank (over `bridge` missing samples
// first, on the straight line from the previous sample) and writes the (possibly filtered)
// signals into q, dq, ddq, tau, the wrenches, the base orientation and motion.
void Observer::Impl::readSignals(const SensorFrame& frame, int bridge) {
  u_last = u;
  for (int i = 0; i < dof; ++i) {
    const int c = coordinate_of_layout[i];
    u[ch_q + c] = frame.q[i];
    u[ch_dq + c] = frame.dq[i];
    u[ch_tau + c] = frame.tau[i];
  }
  for (int s = 0; s < ns; ++s) {
    u.segment<3>(ch_w + 6 * s) = frame.wrenches[s].f_S;
    u.segment<3>(ch_w + 6 * s + 3) = frame.wrenches[s].tau_S;
  }
  Eigen::Vector4d quat = frame.imu.q_WI.coeffs();
  if (quat.dot(last_quat) < 0.0) quat = -quat;  // keep the sign continuous for the filter
  last_quat = quat;
  u.segment<4>(ch_quat) = quat;
  const Eigen::Matrix3d R_WI = frame.imu.q_WI.normalized().toRotationMatrix();
  u.segment<3>(ch_omega) = R_WI * frame.imu.w_WI_I;
  u.segment<3>(ch_acc) = R_WI * frame.imu.a_I + Eigen::Vector3d(0, 0, -cfg.gravity);

  if (fresh) {
    bank.reset(u);
  } else {
    for (int k = 1; k <= bridge; ++k) {
      u_bridge = u_last + (double(k) / double(bridge + 1)) * (u - u_last);
      bank.update(u_bridge);
    }
    bank.update(u);
  }
  const Eigen::VectorXd& y = signals();
  q = y.segment(ch_q, dof);
  dq = y.segment(ch_dq, dof);
  tau = y.segment(ch_tau, dof);
  ddq = bank.derivative().segment(ch_dq, dof);
}

void Observer::Impl::computeResidual() {
  const Eigen::VectorXd& y = signals();
  const Eigen::Quaterniond q_WI(y[ch_quat + 3], y[ch_quat], y[ch_quat + 1], y[ch_quat + 2]);
  R_WB = q_WI.normalized().toRotationMatrix() * X_BI.linear().transpose();
  const Eigen::Vector3d omega = y.segment<3>(ch_omega);
  const Eigen::Vector3d a_WIo = y.segment<3>(ch_acc);

  // The base at the origin of W (the dynamics do not depend on the base position nor on the base
  // linear velocity: translation and Galilean invariance); odometry adds the position afterwards.
  Eigen::Isometry3d X_W0B = Eigen::Isometry3d::Identity();
  X_W0B.linear() = R_WB;
  const bool midpoint =
      cfg.model_at_midpoint && cfg.residual == ObserverConfig::Residual::kMomentum && !fresh;
  if (midpoint) {
    Eigen::Isometry3d X_W0M = Eigen::Isometry3d::Identity();
    X_W0M.linear() = Eigen::Quaterniond(prev_R_WB)
                         .slerp(0.5, Eigen::Quaterniond(R_WB))
                         .normalized()
                         .toRotationMatrix();
    mid_q = 0.5 * (q + prev_q);
    mid_dq = 0.5 * (dq + prev_dq);
    dyn.setState(X_W0M, 0.5 * (omega + prev_omega), mid_q, mid_dq);
  } else {
    dyn.setState(X_W0B, omega, q, dq);
  }
  prev_q = q;
  prev_R_WB = R_WB;

  for (int s = 0; s < ns; ++s) {
    const Eigen::Matrix3d R_WS = dyn.pose(sensors[s].body).linear() * sensors[s].X_BS.linear();
    wrenches[s].f_W = R_WS * y.segment<3>(ch_w + 6 * s);
    wrenches[s].tau_W = R_WS * y.segment<3>(ch_w + 6 * s + 3);
  }

  Eigen::Vector3d alpha;
  if (cfg.residual == ObserverConfig::Residual::kAcceleration) {
    alpha = bank.derivative().segment<3>(ch_omega);
    nu_dot.tail(dof) = ddq;
  } else {
    alpha = fresh ? Eigen::Vector3d::Zero() : Eigen::Vector3d((omega - prev_omega) / dt);
    if (fresh)
      nu_dot.tail(dof).setZero();
    else
      nu_dot.tail(dof) = (dq - prev_dq) / dt;
    prev_omega = omega;
    prev_dq = dq;
  }
  const Eigen::Vector3d r_W = R_WB * X_BI.translation();
  nu_dot.head<3>() = alpha;
  nu_dot.segment<3>(3) = a_WIo - alpha.cross(r_W) - omega.cross(omega.cross(r_W));

  dyn.residual(nu_dot, tau, wrenches, &raw_residual);
  if (tare_count < tare_samples) {
    if (tare_count >= tare_skip) {
      tare_sum += raw_residual;
      tare_tau_sum += tau;
    }
    if (++tare_count == tare_samples) {
      offset = tare_sum / double(tare_samples - tare_skip);
      tare_tau = tare_tau_sum / double(tare_samples - tare_skip);
    }
  }
  raw_residual -= offset;
  if (cfg.residual == ObserverConfig::Residual::kAcceleration) {
    residual = raw_residual;
  } else if (fresh) {
    residual.setZero();
  } else {
    // Discrete momentum observer: r_k = r_{k-1} + K T (M (nu_k - nu_{k-1}) / T + h - S^T tau -
    // sum J^T w - r_{k-1}), the first-order low-pass of the raw residual (method.md section 1);
    // over a bridged gap T is the time step (gain at most 1).
    residual += std::min(1.0, cfg.momentum_gain * dt) * (raw_residual - residual);
  }
}

void Observer::Impl::odometry() {
  const double stance = cfg.stance_ratio * weight;
  if (first) {
    Eigen::Vector2d mid = Eigen::Vector2d::Zero();
    double zmin = std::numeric_limits<double>::infinity();
    for (Sensor& s : sensors) {
      const Eigen::Isometry3d X = dyn.pose(s.body);
      mid += (X * s.p_BSole).head<2>();
      const Body& b = robot.bodies[s.body];
      const TriangleMesh& h = b.hull_B.empty() ? b.mesh_B : b.hull_B;
      if (h.vertices.empty()) zmin = std::min(zmin, (X * s.p_BSole).z());
      for (const Eigen::Vector3d& v : h.vertices) zmin = std::min(zmin, (X * v).z());
    }
    mid /= ns;
    p_WB = Eigen::Vector3d(-mid.x(), -mid.y(), -zmin);
    for (Sensor& s : sensors) {
      s.anchored = true;
      s.p_WFo_anchor = dyn.pose(s.body).translation() + p_WB;
    }
    return;
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int k = 0; k < ns; ++k) {
    Sensor& s = sensors[k];
    const bool standing = wrenches[k].f_W.z() > stance;
    if (!standing) {
      s.anchored = false;
      continue;
    }
    if (s.anchored) {
      sum += s.p_WFo_anchor - dyn.pose(s.body).translation();
      ++n;
    }
  }
  if (n > 0) p_WB = sum / n;
  for (int k = 0; k < ns; ++k) {
    Sensor& s = sensors[k];
    if (!s.anchored && wrenches[k].f_W.z() > stance) {
      s.anchored = true;
      s.p_WFo_anchor = dyn.pose(s.body).translation() + p_WB;
    }
  }
}

// Stance awareness (ObserverConfig::stance_check): false when the soles cannot be still.
bool Observer::Impl::standing() const {
  const Eigen::VectorXd& y = signals();
  const Eigen::Vector3d omega = y.segment<3>(ch_omega);
  if (omega.head<2>().norm() > cfg.stance_tilt_rate) return false;
  double load = 0.0;
  bool any = false;
  for (int k = 0; k < ns; ++k) {
    const Sensor& s = sensors[k];
    const Eigen::Vector3d f_B = s.X_BS.linear() * y.segment<3>(ch_w + 6 * k);
    const Eigen::Vector3d tau_B =
        s.X_BS.linear() * y.segment<3>(ch_w + 6 * k + 3) + s.X_BS.translation().cross(f_B);
    load += wrenches[k].f_W.z();
    if (wrenches[k].f_W.z() <= cfg.stance_ratio * weight) continue;
    any = true;
    if (!s.has_sole) continue;
    // Centre of pressure on the sole plane z = sole_z of the body frame.
    const Eigen::Vector2d cop((s.sole_z * f_B.x() - tau_B.y()) / f_B.z(),
                              (tau_B.x() + s.sole_z * f_B.y()) / f_B.z());
    const Eigen::Vector2d edge = cfg.stance_edge * (s.sole_hi - s.sole_lo);
    if ((cop.array() < (s.sole_lo + edge).array()).any() ||
        (cop.array() > (s.sole_hi - edge).array()).any())
      return false;
  }
  if (!any) return false;
  // The raw residual's force: the momentum observer's estimate lags the wrenches.
  return std::abs(load - (weight - raw_residual[5])) <= cfg.stance_load_tolerance * weight;
}

void Observer::Impl::isolate() {
  const int nj = static_cast<int>(robot.joints.size());
  for (int k = 0; k < nj; ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic()) {
      ratio[k] = 0.0;
      continue;
    }
    if (saturated[j.coordinate]) {
      ratio[k] = 0.0;  // a saturated torque reading says nothing about the excess torque
      continue;
    }
    const double thr = joint_thresholds[j.coordinate];
    const double r = std::abs(residual[6 + j.coordinate]);
    ratio[k] = thr > 0.0 ? r / thr : (r > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
  }
  int body = 0;
  if (cfg.isolation == ObserverConfig::Isolation::kPaper) {
    for (;;) {
      int next = -1;
      double best = 1.0;
      for (int k : robot.bodies[body].child_joints)
        if (ratio[k] > best) {
          best = ratio[k];
          next = robot.joints[k].child_body;
        }
      if (next < 0) break;
      body = next;
    }
  } else {
    const int nb = static_cast<int>(robot.bodies.size());
    for (int b = nb - 1; b >= 0; --b) {
      const int pj = robot.bodies[b].parent_joint;
      double s = pj >= 0 && ratio[pj] > 1.0 ? ratio[pj] : 0.0;
      for (int k : robot.bodies[b].child_joints) s = std::max(s, score[robot.joints[k].child_body]);
      score[b] = s;
    }
    for (int at = 0;;) {
      int next = -1;
      double best = 0.0;
      for (int k : robot.bodies[at].child_joints) {
        const int c = robot.joints[k].child_body;
        if (score[c] > best) {
          best = score[c];
          next = c;
        }
      }
      if (next < 0) break;
      at = next;
      if (ratio[robot.bodies[at].parent_joint] > 1.0) body = at;
    }
  }
  est.body = est.searched_body = body;
}

void Observer::Impl::lineOfAction() {
  const int body = est.body;
  rows.clear();
  if (cfg.rows == ObserverConfig::Rows::kAll)
    for (int i = 0; i < 6; ++i) rows.push_back(i);
  for (int b = body; robot.bodies[b].parent_joint >= 0;) {
    const Joint& j = robot.joints[robot.bodies[b].parent_joint];
    const int coordinate = j.isMimic() ? robot.joints[j.mimic.master].coordinate : j.coordinate;
    const int c = 6 + coordinate;
    if (!row_used[c] && !saturated[coordinate]) {
      row_used[c] = 1;
      rows.push_back(c);
    }
    b = j.parent_body;
  }
  for (int r : rows) row_used[r] = 0;
  est.line_rows = static_cast<int>(rows.size());

  dyn.jacobian(body, &J);
  const Eigen::Vector3d f = est.f_W;
  const Eigen::Vector3d f_hat = f.normalized();
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (int r : rows) {
    const Eigen::Vector3d a = J.block<3, 1>(0, r);
    const double b = residual[r] - J.block<3, 1>(3, r).dot(f);
    N.noalias() += a * a.transpose();
    g += b * a;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig3(N, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d sv = eig3.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const double smax = sv.maxCoeff();
  est.line_rank = 0;
  for (int i = 0; i < 3; ++i)
    if (smax > 0.0 && sv[i] > cfg.rank_tolerance * smax) ++est.line_rank;

  // m is normal to f: m = E y with E an orthonormal basis of the plane normal to f.
  Eigen::Matrix<double, 3, 2> E;
  E.col(0) = f_hat.unitOrthogonal();
  E.col(1) = f_hat.cross(E.col(0));
  const Eigen::Matrix2d N2 = E.transpose() * N * E;
  const Eigen::Vector2d g2 = E.transpose() * g;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig2(N2);
  const Eigen::Vector2d sv2 = eig2.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  est.line_determined = smax > 0.0 && sv2.minCoeff() > cfg.rank_tolerance * smax;
  const Eigen::Isometry3d X_W0L = dyn.pose(body);
  if (!est.line_determined) return;
  const Eigen::Matrix2d V = eig2.eigenvectors();
  const Eigen::Vector2d y = V * (V.transpose() * g2).cwiseQuotient(eig2.eigenvalues());
  const Eigen::Vector3d m = E * y;
  est.d_W = f_hat;
  est.p_WL = X_W0L.translation() + f.cross(m) / f.squaredNorm() + p_WB;
}

// Crossings of the line (point p_W0L on it in the base-at-origin frame, direction d_W) with the
// surfaces of `body`, its subtree or its successors, appended to candidates. Returns the number
// appended.
int Observer::Impl::collect(const std::vector<MeshQuery>& surfaces, int body,
                            const Eigen::Vector3d& p_W0L, const Eigen::Vector3d& d_W, Scope scope) {
  const size_t first_candidate = candidates.size();
  for (int b : subtree[body]) {
    if (b == body ? scope == Scope::kSuccessors : scope == Scope::kSelf) continue;
    if (surfaces[b].empty()) continue;
    const Eigen::Isometry3d X = dyn.pose(b);
    const Eigen::Vector3d p_B = X.linear().transpose() * (p_W0L - X.translation());
    const Eigen::Vector3d d_B = X.linear().transpose() * d_W;
    crossings.clear();
    surfaces[b].crossLine(p_B, d_B, &crossings);
    for (const LineCrossing& c : crossings) {
      if (candidates.size() == candidates.capacity()) break;
      candidates.push_back(Candidate{c, b});
    }
  }
  return static_cast<int>(candidates.size() - first_candidate);
}

bool Observer::Impl::select(int first_candidate, Candidate* chosen) const {
  const int n = static_cast<int>(candidates.size());
  int best = -1;
  double key = 0.0;
  for (int i = first_candidate; i < n; ++i) {
    const Candidate& c = candidates[i];
    double k = 0.0;
    switch (cfg.selection) {
      case ObserverConfig::Selection::kPush:
        if (!c.c.entering) continue;
        k = c.c.t;
        break;
      case ObserverConfig::Selection::kPull:
        if (c.c.entering) continue;
        k = -c.c.t;
        break;
      case ObserverConfig::Selection::kNearest:
        k = has_previous_point ? (est.p_WL + c.c.t * est.d_W - previous_p_WC).norm()
                               : std::abs(c.c.t);
        break;
    }
    if (best < 0 || k < key) {
      best = i;
      key = k;
    }
  }
  if (best < 0 && n > first_candidate) {
    // Only crossings of the other kind (an open or inconsistently oriented mesh): keep the first.
    best = first_candidate;
  }
  if (best < 0) return false;
  *chosen = candidates[best];
  return true;
}

void Observer::Impl::contactPoint() {
  const int body = est.body;
  const std::vector<MeshQuery>& surfaces =
      cfg.surface == ObserverConfig::Surface::kHull ? hull : mesh;
  const Eigen::Vector3d p_W0L = est.p_WL - p_WB;
  const Eigen::Vector3d& d_W = est.d_W;
  candidates.clear();
  PointMethod method = PointMethod::kNone;
  if (cfg.surface == ObserverConfig::Surface::kSubtree) {
    collect(surfaces, body, p_W0L, d_W, Scope::kSubtree);
    method = PointMethod::kSubtree;
  } else {
    collect(surfaces, body, p_W0L, d_W, Scope::kSelf);
    method =
        cfg.surface == ObserverConfig::Surface::kHull ? PointMethod::kHull : PointMethod::kMesh;
    if (candidates.empty() && cfg.isolation == ObserverConfig::Isolation::kRobust) {
      collect(surfaces, body, p_W0L, d_W, Scope::kSuccessors);
      method = PointMethod::kSubtree;
    }
  }
  Candidate chosen;
  if (select(0, &chosen)) {
    est.point_found = true;
    est.point_method = method;
    est.body = chosen.body;
    est.p_BC = chosen.c.p;
    est.p_WC = dyn.pose(chosen.body) * chosen.c.p + p_WB;
    est.miss_distance = 0.0;
    has_previous_point = true;
    previous_p_WC = est.p_WC;
    return;
  }
  // Nothing crossed: the point of the surface(s) nearest to the line, flagged as not found.
  est.point_found = false;
  double best = std::numeric_limits<double>::infinity();
  const bool whole_subtree = cfg.surface == ObserverConfig::Surface::kSubtree;
  for (int b : subtree[body]) {
    if (b != body && !whole_subtree) continue;
    if (surfaces[b].empty()) continue;
    const Eigen::Isometry3d X = dyn.pose(b);
    const LineNearest near = surfaces[b].nearestToLine(
        X.linear().transpose() * (p_W0L - X.translation()), X.linear().transpose() * d_W);
    if (near.valid && near.distance < best) {
      best = near.distance;
      est.point_method = PointMethod::kNearest;
      est.p_BC = near.p_mesh;
      est.p_WC = X * near.p_mesh + p_WB;
      est.miss_distance = near.distance;
    }
  }
}

Observer::Observer(const RobotModel& model, const SensorLayout& layout,
                   const ObserverConfig& config)
    : impl_(std::make_unique<Impl>(model, layout, config)) {}

Observer::~Observer() = default;

const Estimate& Observer::update(const SensorFrame& frame) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  if (frame.q.size() != m.dof || frame.dq.size() != m.dof || frame.tau.size() != m.dof)
    fail("update: expected q, dq, tau of size " + std::to_string(m.dof) + ", got " +
         std::to_string(frame.q.size()) + ", " + std::to_string(frame.dq.size()) + ", " +
         std::to_string(frame.tau.size()) + " (hint: SensorFrame::resize(layout))");
  if (static_cast<int>(frame.wrenches.size()) != m.ns)
    fail("update: expected " + std::to_string(m.ns) + " wrenches, got " +
         std::to_string(frame.wrenches.size()));

  Estimate& est = m.est;
  est.faults = 0;
  est.fault = InputFault::kNone;
  est.fault_channel = -1;
  est.restarted = false;
  const auto finish = [&]() -> const Estimate& {
    if (est.faults & faultBit(InputFault::kInvalidValue))
      est.status = EstimateStatus::kInvalidInput;
    else if (est.faults &
             (faultBit(InputFault::kRepeatedTime) | faultBit(InputFault::kBackwardTime)))
      est.status = EstimateStatus::kBadTimestamp;
    else if (est.faults & faultBit(InputFault::kGap))
      est.status = EstimateStatus::kGap;
    else if (est.faults & faultBit(InputFault::kSaturated))
      est.status = EstimateStatus::kSaturated;
    est.update_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return est;
  };

  // The time stamp: missing samples, repeated or backwards stamps.
  const double period = 1.0 / m.cfg.rate;
  double t = frame.t;
  int bridge = 0;
  bool restart = false;
  if (!std::isfinite(t)) {
    m.flag(InputFault::kInvalidValue, 0);
    t = m.first ? 0.0 : m.last_t + period;
  } else if (!m.first) {
    const double step = t - m.last_t;
    if (step <= 0.0) {
      m.flag(step == 0.0 ? InputFault::kRepeatedTime : InputFault::kBackwardTime, 0);
      if (-step <= m.cfg.max_bridged_gap) {
        est.t = t;  // dropped: everything else is the previous sample's estimate
        return finish();
      }
      restart = true;  // the clock started again
    } else if (step > m.cfg.gap_ratio * period) {
      m.flag(InputFault::kGap, 0);
      if (step <= m.cfg.max_bridged_gap + 0.5 * period)
        bridge = std::max(0, static_cast<int>(std::lround(step / period)) - 1);
      else
        restart = true;
    }
    m.dt = restart ? period : step;
  }
  // The values: hold bad channels; a first sample with a bad channel is rejected.
  if (!m.cleanInput(frame)) {
    est.t = t;  // rejected: nothing to hold yet, the estimate says nothing
    est.detected = false;
    est.residual.setZero();
    est.f_W.setZero();
    est.n_Bo_W.setZero();
    m.clearContact();
    return finish();
  }
  m.clean.t = t;
  m.checkSaturation();
  if (restart) {
    m.fresh = true;
    m.detected = false;
    m.above = 0;
    m.has_previous_point = false;
    m.dt = period;
    est.restarted = true;
  }

  m.readSignals(m.clean, bridge);
  m.computeResidual();
  m.odometry();
  m.first = false;
  m.fresh = false;
  m.last_t = t;

  est.t = t;
  est.residual = m.residual;
  est.n_Bo_W = m.residual.head<3>();
  est.f_W = m.residual.segment<3>(3);
  m.clearContact();

  const double mag = est.f_W.norm();
  if (m.tare_count < m.tare_samples) {
    m.detected = false;  // calibrating: the stream is declared contact-free
    m.above = 0;
  } else if (m.detected) {
    if (mag < m.cfg.release_ratio * m.threshold) {
      m.detected = false;
      m.above = 0;
    }
  } else if (mag > m.threshold) {
    if (++m.above > m.cfg.debounce) m.detected = true;
  } else {
    m.above = 0;
  }
  if (m.cfg.stance_check && m.tare_count >= m.tare_samples) {
    if (!m.standing()) {
      m.stance_lost_samples =
          std::max(1, static_cast<int>(std::lround(m.cfg.stance_hold * m.cfg.rate)));
      for (Sensor& s : m.sensors) s.anchored = false;  // the soles moved: re-anchor afterwards
    } else if (m.stance_lost_samples > 0) {
      --m.stance_lost_samples;
    }
  }
  if (m.stance_lost_samples > 0) {
    m.detected = false;
    m.above = 0;
    m.has_previous_point = false;
    est.detected = false;
    est.status = EstimateStatus::kStanceLost;
    est.update_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return est;
  }
  est.detected = m.detected;
  if (!m.detected) {
    est.status = EstimateStatus::kNoContact;
    m.has_previous_point = false;
  } else if (m.ft_saturated) {
    est.status = EstimateStatus::kSaturated;  // every row carries the saturated wrench
  } else {
    m.isolate();
    if (est.body == 0 && !m.cfg.root_when_no_joint) {
      est.status = EstimateStatus::kNotIsolated;
    } else {
      m.lineOfAction();
      if (!est.line_determined) {
        est.status = EstimateStatus::kLineUndetermined;
      } else {
        est.status = EstimateStatus::kContact;
        m.contactPoint();
      }
    }
  }
  return finish();
}

void Observer::reset() {
  Impl& m = *impl_;
  m.first = true;
  m.fresh = true;
  m.detected = false;
  m.above = 0;
  m.has_previous_point = false;
  m.residual.setZero();
  m.tare_count = 0;
  m.tare_sum.setZero();
  m.offset.setZero();
  m.tare_tau_sum.setZero();
  m.tare_tau.setZero();
  m.last_quat = Eigen::Vector4d(0, 0, 0, 1);
  m.p_WB.setZero();
  m.stance_lost_samples = 0;
  for (Sensor& s : m.sensors) s.anchored = false;
}

const RobotModel& Observer::robot() const { return impl_->robot; }
const ObserverConfig& Observer::config() const { return impl_->cfg; }
double Observer::threshold() const { return impl_->threshold; }
const Eigen::VectorXd& Observer::jointThresholds() const { return impl_->joint_thresholds; }

double Observer::delay() const {
  return impl_->cfg.residual == ObserverConfig::Residual::kMomentum ? 1.0 / impl_->cfg.momentum_gain
                                                                    : impl_->bank.delay();
}

double Observer::settlingTime() const { return impl_->settling; }

Eigen::Isometry3d Observer::basePose() const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = impl_->R_WB;
  X.translation() = impl_->p_WB;
  return X;
}

Eigen::Isometry3d Observer::bodyPose(int body) const {
  Eigen::Isometry3d X = impl_->dyn.pose(body);
  X.translation() += impl_->p_WB;
  return X;
}

void Observer::bodyJacobian(int body, Eigen::Matrix<double, 6, Eigen::Dynamic>* J_WB) const {
  impl_->dyn.jacobian(body, J_WB);
}

const MeshQuery& Observer::meshQuery(int body) const { return impl_->mesh[body]; }
const MeshQuery& Observer::hullQuery(int body) const { return impl_->hull[body]; }
const std::vector<int>& Observer::subtree(int body) const { return impl_->subtree[body]; }
bool Observer::calibrating() const { return impl_->tare_count < impl_->tare_samples; }
const Eigen::VectorXd& Observer::jointTorques() const { return impl_->tau; }
const Eigen::VectorXd& Observer::tareTorques() const { return impl_->tare_tau; }
bool Observer::torqueSaturated(int coordinate) const { return impl_->saturated[coordinate] != 0; }
bool Observer::wrenchSaturated() const { return impl_->ft_saturated; }

}  // namespace proprio
