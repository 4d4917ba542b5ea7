#pragma once
/// @file
/// The single-contact observer's answer for one sample.

#include <Eigen/Core>

namespace proprio {

enum class EstimateStatus {
  kNoContact,         ///< ||f|| below the detection threshold
  kContact,           ///< detected, link isolated, line determined
  kLineUndetermined,  ///< detected and isolated, but the rows used leave the line undetermined
  kNotIsolated,       ///< detected, but no joint carries excess torque
  /// The robot no longer stands on still soles (ObserverConfig::stance_check): the leg odometry
  /// and the contact model do not hold, so no contact is reported (no link, not detected).
  kStanceLost,
};
const char* toString(EstimateStatus status);

/// How the contact point was obtained.
enum class PointMethod { kNone, kMesh, kHull, kSubtree, kNearest };
const char* toString(PointMethod method);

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
};

}  // namespace proprio
