#pragma once
/// @file
/// The single-contact observer's answer for one sample.

#include <Eigen/Core>
#include <cstdint>

namespace proprio {

enum class EstimateStatus {
  kNoContact,         ///< ||f|| below the detection threshold
  kContact,           ///< detected, link isolated, line determined
  kLineUndetermined,  ///< detected and isolated, but the rows used leave the line undetermined
  kNotIsolated,       ///< detected, but no joint carries excess torque
  // Stream faults (Estimate::fault says which, Estimate::fault_channel where); they take the
  // place of the contact status for that sample, Estimate::detected still says whether a contact
  // is detected.
  kInvalidInput,  ///< a NaN or infinite channel (held at its last valid value), or a bad quaternion
  kBadTimestamp,  ///< a repeated or backwards time stamp: the sample was dropped, estimate held
  kGap,           ///< samples missing before this one (bridged, or the filters restarted)
  kSaturated,     ///< a channel at its range: isolation does not use it
  /// The robot no longer stands on still soles (ObserverConfig::stance_check): the leg odometry
  /// and the contact model do not hold, so no contact is reported (no link, not detected).
  kStanceLost,
};
const char* toString(EstimateStatus status);

/// How the contact point was obtained.
enum class PointMethod { kNone, kMesh, kHull, kSubtree, kNearest };
const char* toString(PointMethod method);

/// A fault of the input stream seen at one sample (ObserverConfig's input checks). A sample can
/// have several (Estimate::faults); Estimate::fault is the first in this order.
enum class InputFault {
  kNone,
  kInvalidValue,  ///< NaN or infinite value, or an IMU quaternion far from unit norm
  kRepeatedTime,  ///< time stamp equal to the previous sample's: dropped
  kBackwardTime,  ///< time stamp before the previous sample's: dropped (restart if far back)
  kGap,           ///< time step above ObserverConfig::gap_ratio sample periods
  kSaturated,     ///< a motor torque at its URDF effort limit or an F/T channel at its range
};
const char* toString(InputFault fault);
/// Bit of `fault` in Estimate::faults.
constexpr std::uint32_t faultBit(InputFault fault) { return 1u << static_cast<int>(fault); }

struct Estimate {
  double t = 0.0;
  EstimateStatus status = EstimateStatus::kNoContact;
  bool detected = false;
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();     ///< identified total external force, in W
  Eigen::Vector3d n_Bo_W = Eigen::Vector3d::Zero();  ///< its moment about the base origin, in W
  int body = -1;  ///< isolated body (index into RobotModel::bodies), -1 when none
  /// Body found by the joint search, before the contact point moved the isolation to a successor
  /// (robust isolation, Surface::kSubtree); equals `body` otherwise.
  int searched_body = -1;

  /// Line of action p(lambda) = p_WL + lambda * d_W (d_W unit, along f).
  bool line_determined = false;
  int line_rank = 0;  ///< rank of the rotational rows used (2 or more determine the line)
  int line_rows = 0;  ///< number of rows of tau_delta used for the line
  Eigen::Vector3d p_WL = Eigen::Vector3d::Zero();
  Eigen::Vector3d d_W = Eigen::Vector3d::Zero();

  bool point_found = false;  ///< the line crosses the chosen surface
  PointMethod point_method = PointMethod::kNone;
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();  ///< contact point in W
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  ///< contact point in the body frame
  double miss_distance = 0.0;  ///< when not found: distance from the line to the nearest point

  Eigen::VectorXd residual;  ///< tau_delta, size nv (base rows [moment; force] first)
  double update_seconds = 0.0;

  /// Input faults of this sample: faultBit()s, 0 for a clean sample; `fault` the first of them
  /// (InputFault order), `fault_channel` the first channel concerned (sensorChannelName() gives its
  /// log column; 0 is the time stamp), -1 when none.
  std::uint32_t faults = 0;
  InputFault fault = InputFault::kNone;
  int fault_channel = -1;
  /// The filters and the momentum observer restarted at this sample (a long gap, or the clock
  /// jumped back): estimates are back to their accuracy after Observer::settlingTime().
  bool restarted = false;
};

}  // namespace proprio
