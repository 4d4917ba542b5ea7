#pragma once
/// @file
/// The robot as the project sees it: rigid bodies (URDF links with their fixed children merged in),
/// the joints between them, named frames, link covers (triangle meshes) and their convex hulls.
/// Plain data in Eigen types; built once by the loader (urdf_loader.h) and never changed by an
/// algorithm.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

namespace proprio {

/// A closed triangle mesh. Triangles are counter-clockwise seen from outside (outward normals).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;

  bool empty() const { return triangles.empty(); }
  int numTriangles() const { return static_cast<int>(triangles.size()); }
  /// Appends `other` with its vertices mapped by X_ThisOther.
  void append(const TriangleMesh& other,
              const Eigen::Isometry3d& X_ThisOther = Eigen::Isometry3d::Identity());
};

enum class JointType { kRevolute, kContinuous, kPrismatic, kFixed };
const char* toString(JointType type);

/// Mass properties of a body, in the body frame B.
struct SpatialInertia {
  double mass = 0.0;
  Eigen::Vector3d p_BBcm = Eigen::Vector3d::Zero();    ///< centre of mass, in B
  Eigen::Matrix3d I_BBcm_B = Eigen::Matrix3d::Zero();  ///< rotational inertia about Bcm, in B
};

/// A rigid body: one URDF link with every link welded to it by fixed joints merged in.
struct Body {
  std::string name;                       ///< the URDF link that owns the body frame
  int parent_joint = -1;                  ///< index into RobotModel::joints; -1 for the root body
  SpatialInertia inertia;                 ///< combined over the merged links
  TriangleMesh mesh_B;                    ///< link cover in the body frame (merged links included)
  TriangleMesh hull_B;                    ///< convex hull of mesh_B (empty when mesh_B is empty)
  std::vector<std::string> merged_links;  ///< URDF links welded into this body (not `name`)
  std::vector<int> child_joints;          ///< indices into RobotModel::joints
};

/// q_this = multiplier * q_master + offset.
struct Mimic {
  int master = -1;  ///< index into RobotModel::joints; -1 when the joint is not a mimic
  double multiplier = 1.0;
  double offset = 0.0;
};

/// A moving joint (fixed joints are merged away; see RobotModel::fixed_joints).
struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  int parent_body = -1;  ///< index into RobotModel::bodies
  int child_body = -1;   ///< index into RobotModel::bodies
  /// Joint frame J in the parent body frame P at q = 0. The child body frame coincides with J at
  /// q = 0 (URDF convention), and moves about / along axis_J.
  Eigen::Isometry3d X_PJ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d axis_J = Eigen::Vector3d::UnitZ();  ///< unit axis in J
  double lower = -std::numeric_limits<double>::infinity();
  double upper = std::numeric_limits<double>::infinity();
  double effort = std::numeric_limits<double>::infinity();    ///< N m or N
  double velocity = std::numeric_limits<double>::infinity();  ///< rad/s or m/s
  double damping = 0.0;                                       ///< URDF <dynamics damping>
  double friction = 0.0;                                      ///< URDF <dynamics friction>
  Mimic mimic;
  /// Index into the independent joint coordinates (size RobotModel::dof()); for a mimic joint, -1.
  int coordinate = -1;

  bool isMimic() const { return mimic.master >= 0; }
};

/// A fixed joint that was merged away, kept for reporting.
struct FixedJoint {
  std::string name, parent_link, child_link;
};

/// A named frame rigidly attached to a body: one per URDF link (the body-owning links with the
/// identity), so sensor frames and merged links stay addressable by their URDF names.
struct Frame {
  std::string name;
  int body = -1;
  Eigen::Isometry3d X_BF = Eigen::Isometry3d::Identity();
};

/// What the loader did to a URDF link's inertia tensor that was not physically valid as written.
struct InertiaRepair {
  enum class Kind {
    /// Valid up to rounding: eigenvalues raised to a small floor and the triangle inequality
    /// restored with the least change (Frobenius norm), the principal axes kept.
    kMinimal,
    /// Grossly invalid (zero, NaN, a large negative eigenvalue or triangle violation): replaced
    /// by that of a solid box of the link's geometry (or a small sphere).
    kReplaced
  };
  std::string link;  ///< the URDF link
  int body = -1;     ///< index into RobotModel::bodies of the body it was merged into
  Kind kind = Kind::kMinimal;
  Eigen::Matrix3d I_written = Eigen::Matrix3d::Zero();  ///< as in the URDF, inertial frame
  Eigen::Matrix3d I_used = Eigen::Matrix3d::Zero();     ///< what the model uses, same frame
  /// ||I_used - I_written||_F (kg m^2), and that over ||I_written||_F (NaN when not finite).
  double change_frobenius = 0.0;
  double relative_change = 0.0;
};
const char* toString(InertiaRepair::Kind kind);

struct RobotModel {
  std::string name;
  std::string source;  ///< the URDF file it was loaded from, if any
  bool floating_base = true;
  /// Bodies in topological order: bodies[0] is the root, a parent comes before its children.
  std::vector<Body> bodies;
  /// Moving joints; joints[k].child_body == k + 1 (one joint per non-root body, same order).
  std::vector<Joint> joints;
  std::vector<FixedJoint> fixed_joints;
  std::vector<Frame> frames;
  std::vector<std::string> warnings;
  /// Every link whose inertia the loader changed, in visiting order (each also has a warning).
  std::vector<InertiaRepair> inertia_repairs;

  /// Independent joint coordinates (mimic joints not counted; the floating base not counted).
  int dof() const;
  /// Generalized velocities of the independent coordinates: 6 (floating base) + dof().
  int nv() const { return (floating_base ? 6 : 0) + dof(); }
  double totalMass() const;
  /// Index of the body, the joint or the frame with that name. @throws std::invalid_argument with
  /// the name and a hint when there is none.
  int bodyIndex(const std::string& name) const;
  int jointIndex(const std::string& name) const;
  const Frame& frame(const std::string& name) const;
  bool hasFrame(const std::string& name) const;
  /// The joint that owns independent coordinate i.
  int jointOfCoordinate(int i) const;
  /// Joint indices from the root down to body b (the chain that moves b), root side first.
  std::vector<int> chainTo(int body) const;
  /// Pose of every body in the root frame at the given independent joint coordinates
  /// (mimic joints follow their masters).
  std::vector<Eigen::Isometry3d> bodyPosesInRoot(const Eigen::VectorXd& q) const;
};

}  // namespace proprio
