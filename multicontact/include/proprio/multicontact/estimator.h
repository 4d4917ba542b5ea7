#pragma once
/// @file
/// The multi-contact estimator (method.md section 6): per sample it takes the single-contact
/// observer's residual tau_delta (computed once, by core's Observer), finds the branches of the
/// kinematic tree that carry excess torque, and distributes the residual over one point contact per
/// branch leaf (plus the root body when the base rows are left unexplained) by solving the
/// distribution problem (problem.h) with a pluggable Solver (solver.h). Contacts are tracked across
/// samples with stable ids. A new contact is reported once it has been solved above the detection
/// threshold on ObserverConfig::debounce consecutive samples; one that comes back where a reported
/// contact was just pruned, on at least 3 (a hysteresis: a departing contact's estimate straddles
/// the threshold for a sample or two).
///
/// Per-sample path: no heap allocation after construction outside the solver library itself
/// (tested as the observer is).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "proprio/core/estimate.h"
#include "proprio/core/observer.h"
#include "proprio/multicontact/solver.h"

namespace proprio::mc {

/// What the estimator does and how. Every field has a usable default.
struct MultiContactConfig {
  /// At most this many simultaneous contacts (candidates are capped to it), in
  /// [1, kMaxContacts] (problem.h).
  int max_contacts = 4;
  /// Unilateral constraint on every contact force: push (f . n <= 0, the environment pushes on
  /// the robot), pull (f . n >= 0), or none.
  enum class Direction { kPush, kPull, kEither } direction = Direction::kPush;
  /// Keep every force inside the friction cone ||f_t|| <= mu |f . n|.
  bool friction_cone = false;
  double mu = 0.7;
  /// Regularization rho of the objective (method.md section 6), relative to the row weights.
  double regularization = 1e-6;
  /// Relative singular-value tolerance of the identifiability rank test.
  double rank_tolerance = 1e-3;
  /// Row weights W (method.md section 6): a joint row is weighted by the inverse of its isolation
  /// threshold (Observer::jointThresholds()), the base force rows by the inverse of the detection
  /// threshold, the base moment rows by the inverse of (detection threshold * base_moment_arm).
  double base_moment_arm = 0.1;  ///< m
  /// Relative bound on the motor torque readings' gain error (a fraction, e.g. two standard
  /// deviations of the drives' calibration; 0: exact gains). A gain error g_j leaves
  /// g_j (tau_j - tau_j at the tare) in joint j's residual row (Observer::jointTorques(),
  /// Observer::tareTorques()): torque that no contact causes, largest on the joints that carry
  /// the pushes down to the feet. Per sample, joint j's threshold grows to
  /// threshold_j + torque_gain_error |tau_j - tau_j at the tare| in the branch analysis and in
  /// the tests that add and keep a candidate, so a candidate needs evidence beyond what the gain
  /// error explains. The row weights stay the observer's thresholds' inverses (reweighting by the
  /// bound moved the two-contact estimates by 0.3-0.4 N and 1-2 mm more under realistic noise).
  double torque_gain_error = 0.0;
  /// Solves per sample alternating with moving the charts onto the meshes (solveOnSurface).
  int surface_rounds = 4;
  /// Solver options (iterations, tolerance, time budget and solver-specific ones).
  SolverOptions solver;
};

/// One estimated contact.
struct ContactEstimate {
  int id = -1;                                    ///< stable across samples while the contact lasts
  int body = -1;                                  ///< index into RobotModel::bodies
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();  ///< force on the robot, in W
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();  ///< contact point, in W
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  ///< contact point, in the body frame
  /// Moment of the contact's wrench about the body origin, in W: (p_WC - p_WBo) x f_W for an
  /// identifiable contact, the summed wrench's moment for a non-identifiable one.
  Eigen::Vector3d n_W = Eigen::Vector3d::Zero();
  /// p_BC lies on the body's mesh (within 1 mm) and on the force's line of action.
  bool point_on_mesh = false;
  /// Its 5 unknowns' columns are independent of the others' in the stacked problem. When false,
  /// [n_W; f_W] is the summed wrench of the contacts on this body it cannot be told apart from
  /// (two contacts on one link), and no point is claimed: p_BC = 0 (the body origin),
  /// point_on_mesh = false.
  bool identifiable = true;
};

enum class MultiStatus {
  kNoContact,        ///< ||f|| below the detection threshold
  kSolved,           ///< the solver converged
  kFallback,         ///< the solver failed (not converged, time budget, NaN): the linear guess
  kNotIdentifiable,  ///< solved, but at least one contact is not identifiable
  /// The observer's estimate of this sample is not a valid residual, or a force/torque reading of
  /// it is at its range (Observer::wrenchSaturated(): every row carries the saturated wrench):
  /// nothing is reported, the tracked contacts wait for the next sample.
  kInputRejected,
  /// The observer dropped the sample (a repeated or backwards time stamp, Estimate::faults): the
  /// previous sample's contacts are held and nothing else changes.
  kHeld,
};
const char* toString(MultiStatus status);

/// The estimator's answer for one sample.
struct MultiEstimate {
  double t = 0.0;
  MultiStatus status = MultiStatus::kNoContact;
  bool detected = false;
  int count = 0;                          ///< contacts[0..count) are valid
  std::vector<ContactEstimate> contacts;  ///< capacity max_contacts, size count
  /// Candidates the branch analysis and the tracks proposed this sample (before pruning).
  int candidates = 0;
  double leftover_norm = 0.0;  ///< ||W (tau_delta - sum J^T f)||
  SolveStatus solver_status = SolveStatus::kNotRun;
  int iterations = 0;
  double solve_seconds = 0.0;
  double update_seconds = 0.0;
  /// The stream's faults at this sample: the Estimate::faults of the observer's estimate it was
  /// given (docs/sensors.md). A motor torque reading at its effort limit
  /// (Observer::torqueSaturated()) leaves its joint's row out of the branch analysis and of the
  /// distribution problem (weight 0) for that sample.
  std::uint32_t faults = 0;
};

class MultiContactEstimator {
 public:
  /// Builds the per-body surface representations and every per-sample buffer.
  /// @param observer the observer whose residual and kinematics each update() reads; it must
  ///   outlive the estimator.
  /// @throws std::invalid_argument naming the value for a bad configuration or a null solver.
  MultiContactEstimator(const Observer& observer, const MultiContactConfig& config,
                        std::unique_ptr<Solver> solver);
  ~MultiContactEstimator();
  MultiContactEstimator(const MultiContactEstimator&) = delete;
  MultiContactEstimator& operator=(const MultiContactEstimator&) = delete;

  /// Processes the sample the observer has just processed (call right after
  /// observer.update(frame), with its result). No heap allocation outside the solver library.
  /// Stream faults (Estimate::faults): a dropped sample is MultiStatus::kHeld, a saturated
  /// force/torque reading kInputRejected, a saturated torque reading's row is not used; a held
  /// non-finite channel, a gap or a restart are processed as the observer's residual gives them.
  const MultiEstimate& update(const Estimate& single);

  /// Forgets the tracked contacts (ids restart).
  void reset();

  const MultiContactConfig& config() const;
  const Solver& solver() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace proprio::mc
