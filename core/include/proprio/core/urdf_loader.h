#pragma once
/// @file
/// Builds a RobotModel from a URDF file: urdfdom parses, fixed joints are merged, mimic joints
/// followed, link covers loaded (assimp) and their convex hulls computed (qhull).

#include <map>
#include <stdexcept>
#include <string>

#include "proprio/core/robot_model.h"

namespace proprio {

/// Bad input to the loader: the message names the file (with the line where known), the element
/// and what was expected.
class LoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How to load a URDF.
struct LoadOptions {
  /// The root body moves freely (6 DoF, not counted in RobotModel::dof()); false welds it to the
  /// world.
  bool floating_base = true;
  /// package://NAME/... resolves to packages[NAME]/...; packages not listed here are looked up in
  /// the folders of the environment variable ROS_PACKAGE_PATH (a folder NAME, or a folder whose
  /// package.xml is named NAME).
  std::map<std::string, std::string> packages;
  /// Load link covers and compute their convex hulls; false leaves Body::mesh_B and Body::hull_B
  /// empty (and needs no mesh file).
  bool load_meshes = true;
  /// An inertia tensor that is physically invalid by at most this much, relative to its largest
  /// principal moment (a smallest moment above -tolerance * largest, a triangle inequality short
  /// by less than tolerance * largest), is taken as valid up to rounding and repaired minimally;
  /// a worse one is replaced (see loadUrdf()).
  double inertia_repair_tolerance = 1e-3;
};

/// Loads the URDF file at `path`.
///
/// Bodies are the URDF links that are not welded to a parent, in depth-first order from the root
/// (children in document order); joints[k] moves bodies[k + 1]. A link welded by fixed joints is
/// merged into its body: mass properties combined (parallel-axis theorem), its geometry appended,
/// its name kept in Body::merged_links and as a Frame. Every URDF link becomes a Frame. Independent
/// coordinates are numbered in joint order; mimic joints (q = multiplier * q_master + offset) get
/// none, and a mimic of a mimic is resolved to the final master. Collision geometry is used for the
/// link cover, visual geometry when a link has none.
///
/// A massive link's inertia that is not physically valid (principal moments positive and obeying
/// the triangle inequality) is changed, with a warning in RobotModel::warnings saying by how much
/// and a record in RobotModel::inertia_repairs:
/// - valid up to LoadOptions::inertia_repair_tolerance (rounding in a CAD export): repaired
///   minimally. The principal moments are projected, in the least-squares sense, onto those that
///   are at least 1e-9 times the largest and obey the triangle inequality with that margin; the
///   principal axes are kept. This is the valid tensor nearest in Frobenius norm.
/// - grossly invalid (zero, not finite, or beyond the tolerance): replaced by the inertia of a
///   solid box of the link geometry's bounding box (or of a small sphere when it has none).
///
/// @throws LoadError naming the file, the line and the element for: a missing or unreadable file,
///   malformed XML, several root links (all named), an unsupported or unknown joint type, a mimic
///   joint whose master does not exist or does not move, an unresolvable package:// URI, a missing
///   or unreadable mesh file, a negative mass, or a joint axis of zero length.
RobotModel loadUrdf(const std::string& path, const LoadOptions& options = {});

/// Loads a URDF given as text; relative mesh paths are resolved against `base_dir`. Messages name
/// `source_name` as the file.
/// @throws LoadError as loadUrdf().
RobotModel loadUrdfString(const std::string& xml, const std::string& base_dir,
                          const LoadOptions& options = {},
                          const std::string& source_name = "<string>");

/// Resolves a URDF mesh URI (package://NAME/rest, file://path, an absolute path, or a path relative
/// to `base_dir`) to a file path, as loadUrdf() does. Existence of the file is not checked.
/// @throws LoadError when a package is not found, naming the URI and where it was looked for.
std::string resolveMeshUri(const std::string& uri, const std::string& base_dir,
                           const std::map<std::string, std::string>& packages);

}  // namespace proprio
