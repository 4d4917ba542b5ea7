#pragma once
/// @file
/// The figures of a run as SVG text (no plotting dependency): the force over time with the isolated
/// link (the paper's Fig. 3 and 6) and an orthographic view of the robot with the lines of action
/// and contact points (Fig. 4 and 7). Long series are decimated to about two points per pixel
/// column, so a file stays small whatever the run's length.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "proprio/core/robot_model.h"

namespace proprio {

/// Time series of one run for forcePlotSvg(); all vectors have the size of `t`, except the truth
/// ones, which are empty without ground truth.
struct ForcePlotData {
  std::string title;
  std::vector<double> t;                  ///< s
  std::vector<Eigen::Vector3d> f_est_W;   ///< N
  std::vector<int> body_est;              ///< isolated body while detected, else -1
  std::vector<Eigen::Vector3d> f_true_W;  ///< N, total true external force
  std::vector<int> body_true;             ///< body of the dominant true contact, else -1
  double threshold = 0.0;                 ///< N
};

/// Three panels over time: force norm estimated vs true with the threshold; force components
/// (estimated solid, true dashed); and a lane per link showing the isolated link (dark, narrow)
/// over the true one (pale, wide).
std::string forcePlotSvg(const RobotModel& robot, const ForcePlotData& data);

/// One contact's lane of multiForcePlotSvg(): a true contact and the estimate matched to it (with
/// truth), or one tracked estimate (without). Vectors have the size of MultiForcePlotData::t,
/// except the truth ones, which are empty without ground truth.
struct ContactLane {
  std::string label;
  std::vector<double> f_est;   ///< N, force norm of the lane's estimate (0 when none)
  std::vector<int> body_est;   ///< its body, -1 when none
  std::vector<double> f_true;  ///< N, the true contact's force norm
  std::vector<int> body_true;  ///< the true contact's body while it is above the threshold, else -1
};

/// Time series of a multi-contact run for multiForcePlotSvg().
struct MultiForcePlotData {
  std::string title;
  std::vector<double> t;  ///< s
  double threshold = 0.0;
  std::vector<int> count_est;   ///< estimated contact count
  std::vector<int> count_true;  ///< true count (contacts above the threshold); empty without truth
  std::vector<ContactLane> lanes;
};

/// A panel of the contact count over time (estimated over true), then one lane per contact: its
/// force norm, estimated over true with the threshold, and a strip of the estimate's link (green on
/// the true link, orange on another, the true contact's time pale beneath).
std::string multiForcePlotSvg(const RobotModel& robot, const MultiForcePlotData& data);

/// One estimated line of action, with its contact point when found.
struct PlotLine {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();   ///< a point of the line, in W
  Eigen::Vector3d d_W = Eigen::Vector3d::UnitZ();  ///< unit direction, in W
  bool point_found = false;
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();
};

/// The robot at one posture with lines and points, for robotPlotSvg().
struct RobotPlotData {
  std::string title;
  Eigen::VectorXd q;  ///< independent joint coordinates (size dof)
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< root body pose in W
  std::vector<PlotLine> lines;
  std::vector<Eigen::Vector3d> true_points_W;
  std::vector<int> estimated_bodies;  ///< filled orange
  std::vector<int> true_bodies;       ///< outlined green
  /// Per body (index into RobotModel::bodies) an SVG fill colour that replaces the default one
  /// (empty entries and bodies past the end keep it), e.g. a rate map.
  std::vector<std::string> body_fill;
  /// Caption lines under the panels; empty: the lines / points / links legend.
  std::vector<std::string> caption;
};

/// Front (looking along -x of W) and side (looking along +y) orthographic panels: one silhouette
/// per body (the 2-D convex hull of its projected hull vertices), painted back to front; lines of
/// action clipped to 0.4 m either side of their point nearest the robot; found points as dots,
/// true points as crosses.
std::string robotPlotSvg(const RobotModel& robot, const RobotPlotData& data);

}  // namespace proprio
