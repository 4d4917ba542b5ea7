#include "branch.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace proprio::mc::detail {

BranchAnalysis::BranchAnalysis(const RobotModel& robot)
    : robot_(robot),
      ratio_(Eigen::VectorXd::Zero(static_cast<int>(robot.joints.size()))),
      below_(robot.bodies.size(), 0) {}

double BranchAnalysis::ratioOf(double value, double threshold) const {
  const double r = std::abs(value);
  if (threshold > 0.0) return r / threshold;
  return r > 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
}

void BranchAnalysis::setResidual(const Eigen::VectorXd& residual,
                                 const Eigen::VectorXd& thresholds) {
  const int off = robot_.floating_base ? 6 : 0;
  any_ = false;
  for (size_t k = 0; k < robot_.joints.size(); ++k) {
    const Joint& j = robot_.joints[k];
    ratio_[k] = j.isMimic() ? 0.0 : ratioOf(residual[off + j.coordinate], thresholds[j.coordinate]);
    any_ = any_ || ratio_[k] > 1.0;
  }
  // Bodies come in topological order: children after parents.
  std::fill(below_.begin(), below_.end(), 0);
  for (int b = static_cast<int>(robot_.bodies.size()) - 1; b > 0; --b) {
    const int k = robot_.bodies[b].parent_joint;
    const int p = robot_.joints[k].parent_body;
    if (ratio_[k] > 1.0 || below_[b]) below_[p] = 1;
  }
}

int BranchAnalysis::leaves(int max, int* bodies) const {
  int n = 0;
  for (int b = 1; b < static_cast<int>(robot_.bodies.size()); ++b) {
    const int k = robot_.bodies[b].parent_joint;
    if (ratio_[k] > 1.0 && !below_[b]) {
      // Insertion by decreasing ratio, keeping the `max` largest.
      int at = n;
      while (at > 0 && ratio_[robot_.bodies[bodies[at - 1]].parent_joint] < ratio_[k]) --at;
      if (at >= max) continue;
      const int last = std::min(n, max - 1);
      for (int i = last; i > at; --i) bodies[i] = bodies[i - 1];
      bodies[at] = b;
      n = std::min(n + 1, max);
    }
  }
  return n;
}

int BranchAnalysis::largestExcess(const Eigen::VectorXd& residual,
                                  const Eigen::VectorXd& thresholds) const {
  const int off = robot_.floating_base ? 6 : 0;
  int best = -1;
  double best_ratio = 1.0;
  for (size_t k = 0; k < robot_.joints.size(); ++k) {
    const Joint& j = robot_.joints[k];
    if (j.isMimic()) continue;
    const double r = ratioOf(residual[off + j.coordinate], thresholds[j.coordinate]);
    if (r > best_ratio) {
      best_ratio = r;
      best = static_cast<int>(k);
    }
  }
  return best;
}

}  // namespace proprio::mc::detail
