#include "proprio/core/sensors.h"

#include "proprio/core/estimate.h"

namespace proprio {

void SensorFrame::resize(const SensorLayout& layout) {
  const auto n = static_cast<Eigen::Index>(layout.joints.size());
  q = Eigen::VectorXd::Zero(n);
  dq = Eigen::VectorXd::Zero(n);
  tau = Eigen::VectorXd::Zero(n);
  wrenches.assign(layout.force_sensors.size(), WrenchReading{});
}

const char* toString(EstimateStatus status) {
  switch (status) {
    case EstimateStatus::kNoContact:
      return "no_contact";
    case EstimateStatus::kContact:
      return "contact";
    case EstimateStatus::kLineUndetermined:
      return "line_undetermined";
    case EstimateStatus::kNotIsolated:
      return "not_isolated";
    case EstimateStatus::kStanceLost:
      return "stance_lost";
  }
  return "unknown";
}

const char* toString(PointMethod method) {
  switch (method) {
    case PointMethod::kNone:
      return "none";
    case PointMethod::kMesh:
      return "mesh";
    case PointMethod::kHull:
      return "hull";
    case PointMethod::kSubtree:
      return "subtree";
    case PointMethod::kNearest:
      return "nearest";
  }
  return "unknown";
}

}  // namespace proprio
