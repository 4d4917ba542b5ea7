#pragma once
/// @file
/// The single-contact observer of Ito et al. (method.md sections 1-5): from a stream of sensor
/// samples (SensorFrame) it computes the residual tau_delta, detects a contact, identifies the
/// force, isolates the contact link, reconstructs the line of action and intersects it with the
/// link's surface. It knows the robot model and the sensor layout, nothing else (no ground truth,
/// no base position sensor).
///
/// World frame: the plant's (floor z = 0, z up, origin midway between the soles at the first
/// sample). The base position comes from leg odometry: at the first sample (after construction or
/// reset()) the robot is placed so that the midpoint of the soles is at the origin in x-y and the
/// lowest sole point at z = 0; afterwards the soles carrying weight are assumed not to move and
/// the base position follows from the kinematics. The base orientation is the IMU's (imu_frame is
/// rigidly on the root body), the base angular velocity the gyro's, the base linear acceleration
/// the accelerometer's specific force plus g minus the lever-arm terms from the IMU origin to the
/// base origin.
///
/// Per-sample path: no heap allocation after construction (tested). The residual is evaluated by
/// an allocation-free recursive Newton-Euler pass on the RobotModel (Simbody's inverse dynamics
/// allocates temporaries on every call); it computes exactly what Multibody's calcResidual does
/// and is checked against it to rounding (tests/core/test_observer.cpp).

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "proprio/core/estimate.h"
#include "proprio/core/robot_model.h"
#include "proprio/core/sensors.h"

namespace proprio {

class MeshQuery;

/// What the observer does and how. Every field has a usable default.
struct ObserverConfig {
  /// Residual source (method.md section 1).
  ///  - kAcceleration: the paper's residual M nu_dot + h - S^T tau - sum J_s^T w_s, with nu_dot
  ///    from the causal differentiator (see filters.h) and, with delay_matching, every other signal
  ///    through the same low-pass, so all terms carry the same delay.
  ///  - kMomentum: the generalized-momentum observer, a first-order low-pass of tau_delta with
  ///    time constant 1 / momentum_gain, needing no filtered acceleration.
  enum class Residual { kAcceleration, kMomentum } residual = Residual::kAcceleration;
  /// Link isolation (method.md section 3).
  ///  - kPaper: depth-first from the base, descending only through joints above their threshold;
  ///    the link moved by the last such joint.
  ///  - kRobust: searches past quiet joints (the deepest joint above its threshold in the branch
  ///    with the largest excess), per-joint thresholds raised to friction_margin times the joint's
  ///    friction, and when the line misses the isolated link's surface but crosses a successor's,
  ///    the isolation moves to that successor (the paper's remedy).
  enum class Isolation { kPaper, kRobust } isolation = Isolation::kPaper;
  /// Rows of tau_delta used for the line of action (method.md section 4): the joints between the
  /// base and the isolated link (the paper), or those plus the 6 base rows.
  enum class Rows { kChain, kAll } rows = Rows::kChain;
  /// Surface intersected with the line (method.md section 5): the link's mesh, its convex hull,
  /// or the joined meshes of the link and all its successor links (the body of the selected
  /// crossing becomes the contact link).
  enum class Surface { kMesh, kHull, kSubtree } surface = Surface::kMesh;
  /// Which crossing is the contact point.
  ///  - kPush: f points into the body: the first crossing along f where the line enters.
  ///  - kPull: f points out of the body: the last crossing along f where the line leaves (the
  ///    paper's simulations pull; the default).
  ///  - kNearest: the crossing nearest to the previous sample's point (on the first detected
  ///    sample, the crossing nearest to the foot of the perpendicular from the link origin).
  enum class Selection { kPush, kPull, kNearest } selection = Selection::kPull;

  /// Detection threshold on ||f|| as a fraction of the robot's weight m_total * g (paper: 1.5 %).
  double threshold_ratio = 0.015;
  /// Absolute detection threshold in N; > 0 overrides threshold_ratio.
  double threshold_abs = 0.0;
  /// Hysteresis: once detected, the contact is released when ||f|| < release_ratio * threshold
  /// (1 = no hysteresis; must be in (0, 1]).
  double release_ratio = 1.0;
  /// Debounce: consecutive samples above the threshold needed before detection (0 = immediate).
  int debounce = 0;

  /// Sample rate of the stream, Hz (the filters' and the momentum observer's sample period).
  double rate = 200.0;
  /// Cut-off (natural frequency) of the causal second-order differentiator, Hz.
  double filter_cutoff = 15.0;
  /// Damping ratio of the differentiator (1 = critically damped, no overshoot).
  double filter_damping = 1.0;
  /// kAcceleration only: low-pass q, dq, tau, the wrenches and the IMU with the differentiator's
  /// filter so every term of the residual has the same delay (2 zeta / omega_c + T / 2).
  bool delay_matching = true;
  /// Gain K_O of the momentum observer, 1/s (kMomentum).
  double momentum_gain = 50.0;
  /// kMomentum only: evaluate the model (M, h, the sensors' Jacobians and frames) at the period's
  /// midpoint, the mean of the last two samples' q, dq, base rate and orientation. Set it for
  /// sensors that report the period's mean (PlantConfig::period_mean_sensors, oversampling
  /// F/T sensors): the discrete identity M (nu_k - nu_{k-1}) = T mean(tau + J^T w - h) then holds
  /// to O(T^2) also when a sole point lifts or slips inside the period (docs/plant.md, "Sensor
  /// timing"). The estimate is then the period's mean contact force (T / 2 older).
  bool model_at_midpoint = false;
  /// Standstill calibration, s (0 = off): the first tare_time seconds of the stream (after
  /// construction or reset()) are declared contact-free; the mean raw residual over their second
  /// half is taken as the model's offset (e.g. mass errors: the base force rows carry
  /// -sum(delta m) g) and subtracted from then on. Nothing is detected during the window. The
  /// usual practice on a real robot standing still before an experiment.
  double tare_time = 0.0;

  /// Default per-joint isolation threshold on |tau_delta_j|, N m (N for a prismatic joint).
  double joint_threshold = 0.5;
  /// Per-joint thresholds by joint name (N m); override joint_threshold. Unknown names throw.
  std::map<std::string, double> joint_thresholds;
  /// kRobust: estimated friction per joint name (N m), e.g. static friction identified on the
  /// robot, and position-control stiffness per joint name (N m/rad, the PD gain); the joint's
  /// threshold becomes max(threshold, friction_margin * (friction + stiffness *
  /// stiffness_deflection)): a stiff joint turns a small unmodelled deflection (encoder
  /// resolution, backlash, transmission compliance) into torque the model cannot explain.
  /// Joints not listed in joint_friction use the model's Joint::friction when use_model_friction.
  std::map<std::string, double> joint_friction;
  std::map<std::string, double> joint_stiffness;
  bool use_model_friction = true;
  double friction_margin = 1.2;
  /// rad; see joint_stiffness.
  double stiffness_deflection = 1e-3;

  /// A contact detected while no joint exceeds its threshold is on the root body (a contact on
  /// the root gives no joint torque); false reports EstimateStatus::kNotIsolated instead.
  bool root_when_no_joint = true;
  /// Relative singular-value threshold for the rank of the rotational rows (line of action).
  double rank_tolerance = 1e-3;
  /// Gravity, m/s^2 (along -z of W).
  double gravity = 9.81;
  /// Leg odometry: a foot carries weight when its sensor's vertical force exceeds this fraction
  /// of the robot's weight.
  double stance_ratio = 0.1;

  /// Input checks (every sample; Estimate::faults). A channel that is NaN or infinite (or an IMU
  /// quaternion whose norm is off 1 by more than 0.1) is held at its last valid value; on the
  /// first sample, which has none, the sample is rejected and the next one is the first. A time
  /// stamp equal to or before the previous one drops the sample (the estimate is held), unless it
  /// is more than max_bridged_gap before it (the clock started again: the filters restart). A time
  /// step above gap_ratio sample periods is a gap: up to max_bridged_gap seconds it is bridged
  /// (the filters run over the missing samples on the straight line between the two samples they
  /// have, their own first-order hold); a longer one restarts the filters and the momentum
  /// observer at the new sample, keeping the tare offset and the odometry anchors.
  double gap_ratio = 1.5;
  double max_bridged_gap = 0.05;  ///< s
  /// Saturation: a motor torque reading with |tau| at or above its joint's URDF effort limit
  /// (Joint::effort, when finite), and a force/torque reading with a force component at or above
  /// ft_force_range (N) or a torque component at or above ft_torque_range (N m) (0 = no range).
  /// A saturated joint's row is left out of isolation and of the line of action; a saturated
  /// force/torque sensor makes every row unreliable, so that sample is not isolated.
  bool effort_saturation = true;
  double ft_force_range = 0.0;
  double ft_torque_range = 0.0;
  /// Stance awareness: the robot stands on still soles only while (1) every foot carrying more
  /// than stance_ratio of the weight has its centre of pressure inside its sole, farther than
  /// stance_edge (a fraction of the sole's length or width) from the sole's edge (the sole's
  /// extent is the bounding box of its hull's bottom vertices, in the foot body frame); (2) some
  /// foot carries weight; (3) the base's horizontal angular velocity (gyro) stays below
  /// stance_tilt_rate; (4) the feet's vertical load stays within stance_load_tolerance of the
  /// weight minus the estimated contact's vertical force. Otherwise the estimate is
  /// EstimateStatus::kStanceLost (no link, not detected), for at least stance_hold seconds after
  /// the last violation, and the leg odometry re-anchors the soles afterwards.
  /// Off here (synthetic streams need not stand); on in every scenario run (docs/scenario.md).
  bool stance_check = false;
  double stance_edge = 0.05;
  double stance_tilt_rate = 0.5;        ///< rad/s
  double stance_load_tolerance = 0.25;  ///< fraction of the weight
  double stance_hold = 0.2;             ///< s
};

/// The observer. Built once from a model (which may be a perturbed one) and a sensor layout;
/// update() per sample.
class Observer {
 public:
  /// Builds the multibody model, the mesh hierarchies of every body (mesh, hull) and all
  /// per-sample buffers. Cost: milliseconds (Simbody system, FCL BVH builds).
  /// @pre layout.joints names every independent joint of `model` exactly once (any order);
  ///   layout.force_sensors are frames of `model`; layout.imu_frame is a frame on the root body.
  /// @throws std::invalid_argument naming the value for: a fixed-base model, a layout joint that
  ///   is unknown, a mimic joint or repeated, a missing joint, an unknown sensor frame, an IMU
  ///   frame not on the root body, no force sensor, a bad rate, cutoff, damping, gain, release
  ///   ratio, negative debounce or threshold, an unknown joint name in joint_thresholds or
  ///   joint_friction.
  Observer(const RobotModel& model, const SensorLayout& layout, const ObserverConfig& config);
  ~Observer();
  Observer(const Observer&) = delete;
  Observer& operator=(const Observer&) = delete;

  /// Processes one sample and returns the estimate for it (valid until the next call).
  /// Cost: O(n) dynamics (one residual) plus O(chain) kinematics and an O(log triangles) mesh
  /// query; no heap allocation.
  /// @pre frame sizes match the layout (checked; @throws std::invalid_argument otherwise);
  ///   samples arrive at ObserverConfig::rate. A stream that breaks this (NaN or infinite values,
  ///   missing samples, repeated or backwards time stamps, saturated channels) is handled as
  ///   ObserverConfig's input checks say and reported in Estimate::faults (docs/sensors.md).
  const Estimate& update(const SensorFrame& frame);

  /// Forgets the past: filters, momentum, detection state, odometry anchors. The next sample is
  /// treated as the first.
  void reset();

  const RobotModel& robot() const;
  const ObserverConfig& config() const;
  /// The detection threshold in N.
  double threshold() const;
  /// The isolation threshold of every independent coordinate's row (size dof), N m.
  const Eigen::VectorXd& jointThresholds() const;
  /// Delay of the residual with respect to the signals, s (the filter's DC group delay for
  /// kAcceleration, 1 / momentum_gain for kMomentum).
  double delay() const;
  /// Settling time of the residual's filter, s: the time its step response takes to stay within
  /// 2 % of the step (for kAcceleration the differentiator's low-pass, measured on the discrete
  /// filter: 60 ms at 15 Hz critically damped and 200 Hz, 5.8 / omega = 62 ms continuous;
  /// ln(50) / momentum_gain = 78 ms at 50 1/s for kMomentum). After a restart
  /// (Estimate::restarted) or a bridged gap, estimates are back to their accuracy within it.
  double settlingTime() const;
  /// The estimated base pose of the last sample (odometry + IMU), for diagnostics.
  Eigen::Isometry3d basePose() const;

  /// Kinematics of the last sample at the observer's own estimated state (odometry + IMU + the
  /// joint angles the residual used), lent to estimators that share its residual (the
  /// multi-contact estimator): no allocation, valid until the next update() or reset().
  /// The pose X_WB of `body` (index into RobotModel::bodies). O(1).
  Eigen::Isometry3d bodyPose(int body) const;
  /// The body Jacobian J_WB of `body`, rows [w; v of the body origin] in W, columns the nv
  /// generalized velocities. O(chain).
  /// @pre J_WB is 6 x nv (preallocated; the call does not resize it).
  void bodyJacobian(int body, Eigen::Matrix<double, 6, Eigen::Dynamic>* J_WB) const;
  /// The line queries over the body's mesh and over its convex hull, in the body frame (built at
  /// construction).
  const MeshQuery& meshQuery(int body) const;
  const MeshQuery& hullQuery(int body) const;
  /// The bodies of the subtree rooted at `body` (itself first).
  const std::vector<int>& subtree(int body) const;
  /// True while the standstill calibration (ObserverConfig::tare_time) is running: the stream is
  /// declared contact-free and the residual is not yet corrected.
  bool calibrating() const;
  /// The motor torques the last sample's residual used (filtered as its other terms), by
  /// independent coordinate (size dof), N m (N for a prismatic joint).
  const Eigen::VectorXd& jointTorques() const;
  /// Their mean over the standstill calibration's window (zero without one, or until it ends).
  /// The tare takes a torque reading's gain error g_j at the standstill torque into the offset:
  /// what is left of it in the residual is g_j (jointTorques() - tareTorques()).
  const Eigen::VectorXd& tareTorques() const;
  /// Saturation of the last sample processed (ObserverConfig's input checks, InputFault::
  /// kSaturated): whether the motor torque reading of independent coordinate `coordinate` was at
  /// its effort limit (its row was left out of isolation), and whether a force/torque reading was
  /// at its range (the sample was not isolated). For estimators that share the residual. O(1).
  bool torqueSaturated(int coordinate) const;
  bool wrenchSaturated() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace proprio
