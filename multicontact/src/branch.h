#pragma once
// Internal to the multi-contact estimator: branch analysis (method.md section 6, "Candidates").
// The joints whose |tau_delta_j| exceeds their threshold, with their ancestors, form a subtree of
// the kinematic tree; each leaf of it (a joint above its threshold with none above below it)
// gives a candidate body, the body that joint moves.

#include <Eigen/Core>
#include <vector>

#include "proprio/core/robot_model.h"

namespace proprio::mc::detail {

class BranchAnalysis {
 public:
  /// Buffers for the robot's bodies and joints; the only allocation.
  explicit BranchAnalysis(const RobotModel& robot);

  /// Per joint, ratio_j = |residual[6 + coordinate_j]| / threshold[coordinate_j] (0 for mimic
  /// joints; a zero threshold makes any nonzero residual infinitely large). No allocation.
  /// @pre residual has nv entries, thresholds dof entries.
  void setResidual(const Eigen::VectorXd& residual, const Eigen::VectorXd& thresholds);

  /// Ratio of joint k (index into RobotModel::joints) after setResidual().
  double ratio(int joint) const { return ratio_[joint]; }
  /// True when some joint exceeds its threshold.
  bool anyExcess() const { return any_; }

  /// The leaf bodies, by decreasing ratio of the joint that moves them (the `max` largest are
  /// written to bodies[0..max)). Returns the number written. No allocation.
  int leaves(int max, int* bodies) const;

  /// The joint (index into RobotModel::joints) whose |residual| exceeds its threshold by the
  /// largest ratio, or -1 when none exceeds it (e.g. the leftover after a solve). No allocation.
  int largestExcess(const Eigen::VectorXd& residual, const Eigen::VectorXd& thresholds) const;

 private:
  double ratioOf(double value, double threshold) const;

  const RobotModel& robot_;
  Eigen::VectorXd ratio_;    // per joint
  std::vector<char> below_;  // per body: some joint in its subtree (itself excluded) exceeds
  bool any_ = false;
};

}  // namespace proprio::mc::detail
