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

int sensorChannelCount(const SensorLayout& layout) {
  return 1 + 3 * static_cast<int>(layout.joints.size()) +
         6 * static_cast<int>(layout.force_sensors.size()) + 10;
}

std::string sensorChannelName(const SensorLayout& layout, int channel) {
  static const char* const kWrench[6] = {"_fx", "_fy", "_fz", "_tx", "_ty", "_tz"};
  static const char* const kImu[10] = {"imu_qw", "imu_qx", "imu_qy", "imu_qz", "imu_wx",
                                       "imu_wy", "imu_wz", "imu_ax", "imu_ay", "imu_az"};
  if (channel == 0) return "t";
  const int nj = static_cast<int>(layout.joints.size());
  const int ns = static_cast<int>(layout.force_sensors.size());
  int c = channel - 1;
  if (c >= 0 && c < 3 * nj) {
    static const char* const kJoint[3] = {"q_", "dq_", "tau_"};
    return kJoint[c % 3] + layout.joints[c / 3];
  }
  c -= 3 * nj;
  if (c >= 0 && c < 6 * ns) return layout.force_sensors[c / 6].name + kWrench[c % 6];
  c -= 6 * ns;
  if (c >= 0 && c < 10) return kImu[c];
  return "?";
}

const char* toString(InputFault fault) {
  switch (fault) {
    case InputFault::kNone:
      return "none";
    case InputFault::kInvalidValue:
      return "invalid_value";
    case InputFault::kRepeatedTime:
      return "repeated_time";
    case InputFault::kBackwardTime:
      return "backward_time";
    case InputFault::kGap:
      return "gap";
    case InputFault::kSaturated:
      return "saturated";
  }
  return "unknown";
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
    case EstimateStatus::kInvalidInput:
      return "invalid_input";
    case EstimateStatus::kBadTimestamp:
      return "bad_timestamp";
    case EstimateStatus::kGap:
      return "gap";
    case EstimateStatus::kSaturated:
      return "saturated";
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
