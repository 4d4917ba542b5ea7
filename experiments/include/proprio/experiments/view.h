#pragma once
/// @file
/// `view.html`: a self-contained page (three.js inlined, no network, no server) that shows a run or
/// a replay in 3-D: the robot's link meshes posed at each frame on a floor grid with an orbit
/// camera, a time slider with play/pause and speed, a time-series panel of |f| per estimator (true
/// and estimated), and at the current frame the true contacts and each estimator's contacts. And
/// the isolability map of a sweep: the robot with each link coloured by its isolation rate.
///
/// The data model knows no estimator: an estimator fills one ViewTrack (a name, a colour and per
/// sample a status and a list of estimated contacts). The single-contact observer and each of its
/// variants fill one track each (viewSample(const Estimate&)), the multi-contact estimator another
/// (viewSample(const mc::MultiEstimate&)).
///
/// three.js comes from Debian's libjs-three (three.min.js and
/// examples/js/controls/OrbitControls.js, r111), read when the page is written; PROPRIO_THREE_DIR
/// overrides its folder.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

#include "proprio/core/estimate.h"
#include "proprio/core/robot_model.h"
#include "proprio/core/sensors.h"
#include "proprio/multicontact/estimator.h"

namespace proprio {

/// One contact as an estimator reports it, in W.
struct ViewContact {
  int body = -1;  ///< the isolated link (index into RobotModel::bodies); -1 when none
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();  ///< force on the robot
  bool has_line = false;                          ///< a line of action p_WL + lambda d_W
  Eigen::Vector3d p_WL = Eigen::Vector3d::Zero();
  Eigen::Vector3d d_W = Eigen::Vector3d::Zero();
  bool has_point = false;  ///< a contact point
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();
};

/// One estimator at one sample.
struct ViewSample {
  /// The status is a contact: the contacts are drawn. Otherwise `status` is shown in words (and
  /// contacts that carry a link, a line or a point are still drawn, as what the estimator has).
  bool contact = false;
  std::string status;                             ///< e.g. "contact", "no contact", "not isolated"
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();  ///< total estimated force, plotted as |f|
  std::vector<ViewContact> contacts;
};

/// One estimator over the run.
struct ViewTrack {
  std::string name;                 ///< shown in the legend
  std::string colour;               ///< "#rrggbb"; empty: the next colour of the page's palette
  double threshold = 0.0;           ///< N, dashed in the |f| panel; 0: none
  std::vector<ViewSample> samples;  ///< one per ViewData::t
};

/// What the page shows. Per-sample vectors have the size of `t`.
struct ViewData {
  std::string title;
  std::string kind = "run";             ///< "run" or "replay"
  std::vector<double> t;                ///< s, increasing
  std::vector<Eigen::VectorXd> q;       ///< independent joint coordinates (RobotModel::dof())
  std::vector<Eigen::Isometry3d> X_WB;  ///< root body pose
  std::vector<std::vector<ViewContact>> truth;  ///< empty (replay) or one entry per sample
  std::vector<ViewTrack> tracks;
};

struct ViewOptions {
  double max_fps = 30.0;  ///< poses and contacts sub-sampled to at most this many frames per s
  /// Link meshes above this many triangles are decimated (vertex clustering) to at most it.
  int max_triangles_per_body = 6000;
  std::string three_dir;  ///< folder of libjs-three; empty: $PROPRIO_THREE_DIR, then Debian's
};

/// The single-contact observer's estimate as a view sample: one contact when detected (the link
/// when isolated, the line when determined, the point when found), the status in words otherwise.
ViewSample viewSample(const Estimate& e);

/// The multi-contact estimator's estimate as a view sample: each contact with its link, force,
/// point and the line of action through it; a contact that is not identifiable is shown with its
/// (summed) force and no point or line. Only kSolved counts as a contact: a fallback or a
/// not-identifiable sample shows its status in words beside its contacts.
ViewSample viewSample(const mc::MultiEstimate& m);

/// The true contacts of one sample.
std::vector<ViewContact> viewTruth(const TruthFrame& truth);

/// The page's sizes, for the caller's report.
struct ViewStats {
  size_t bytes = 0;
  int frames = 0;
  int triangles = 0;  ///< drawn, after decimation
};

/// The page as one HTML string.
/// @throws std::invalid_argument when the data do not fit the robot (sizes, a body index, a
///   colour), std::runtime_error when three.js cannot be found (naming where it looked).
std::string viewHtml(const RobotModel& robot, const ViewData& data, const ViewOptions& options = {},
                     ViewStats* stats = nullptr);

/// Writes viewHtml() to `path`. @throws as viewHtml(), or std::runtime_error when it cannot write.
ViewStats writeView(const std::string& path, const RobotModel& robot, const ViewData& data,
                    const ViewOptions& options = {});

/// The folder holding three.min.js and examples/js/controls/OrbitControls.js.
/// @throws std::runtime_error naming where it looked and the package to install.
std::string findThreeJs(const std::string& three_dir = "");

/// A sweep's isolability map: the robot at a posture, each link coloured by its isolation rate.
struct IsolabilityMapData {
  std::string title = "Isolability map";
  Eigen::VectorXd q;  ///< posture; empty: all zero
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  std::map<std::string, double> rate;  ///< body name -> isolation rate in [0, 1]; others grey
  std::string table;                   ///< the summary table beside the map
  bool table_is_html = false;          ///< `table` is an HTML fragment (else preformatted text)
};

/// The isolability map page. @throws std::invalid_argument for an unknown link (with a hint) or a
/// rate outside [0, 1], std::runtime_error when three.js cannot be found.
std::string isolabilityMapHtml(const RobotModel& robot, const IsolabilityMapData& data,
                               const ViewOptions& options = {});
ViewStats writeIsolabilityMap(const std::string& path, const RobotModel& robot,
                              const IsolabilityMapData& data, const ViewOptions& options = {});

/// Vertex clustering: merges the vertices in each cell of a grid (cell size grown until the mesh
/// has at most max_triangles) and drops the triangles that collapse. Exposed for its test.
TriangleMesh decimateMesh(const TriangleMesh& mesh, int max_triangles);

}  // namespace proprio
