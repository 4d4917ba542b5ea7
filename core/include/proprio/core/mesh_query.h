#pragma once
/// @file
/// Line queries on a closed triangle mesh: every crossing of an infinite line with the surface
/// (entering or leaving), and the mesh point nearest to a line.
///
/// The hierarchy is FCL's: a BVHModel<OBBRSS> built by FCL over the mesh. FCL's own collide() and
/// distance() are not used for the line (they need a primitive shape for the line, run GJK per
/// triangle and allocate contact lists); instead an allocation-free traversal of FCL's tree tests
/// the line against each node's oriented box (slab test) and the leaves' triangles exactly
/// (Moller-Trumbore). FCL types stay inside mesh_query.cpp.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "proprio/core/robot_model.h"

namespace proprio {

/// One crossing of the line p + t d with the mesh, in the mesh's frame.
struct LineCrossing {
  double t = 0.0;                               ///< parameter along the line
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< crossing point
  Eigen::Vector3d n = Eigen::Vector3d::Zero();  ///< outward unit normal of the triangle
  int triangle = -1;                            ///< index into TriangleMesh::triangles
  bool entering = false;                        ///< d . n < 0: the line enters the body here
};

/// The mesh point nearest to a line.
struct LineNearest {
  bool valid = false;                                ///< false for an empty mesh
  Eigen::Vector3d p_mesh = Eigen::Vector3d::Zero();  ///< nearest point on the mesh
  Eigen::Vector3d p_line = Eigen::Vector3d::Zero();  ///< its closest point on the line
  double t = 0.0;                                    ///< parameter of p_line
  double distance = 0.0;  ///< |p_mesh - p_line| (0 when the line crosses the mesh)
  int triangle = -1;
};

/// The mesh point nearest to a point.
struct PointNearest {
  bool valid = false;                           ///< false for an empty mesh
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< nearest point on the mesh
  Eigen::Vector3d n = Eigen::Vector3d::Zero();  ///< outward unit normal of its triangle
  double distance = 0.0;                        ///< |p - query point|
  int triangle = -1;
};

/// An immutable query structure over one mesh. Copyable handles are not provided; move only.
class MeshQuery {
 public:
  /// An empty query (every line misses).
  MeshQuery();
  /// Builds FCL's OBBRSS hierarchy over `mesh` (the mesh is copied). Cost: O(n log n) in the
  /// triangle count.
  /// @throws std::invalid_argument when a triangle refers to a vertex out of range.
  explicit MeshQuery(const TriangleMesh& mesh);
  ~MeshQuery();
  MeshQuery(MeshQuery&&) noexcept;
  MeshQuery& operator=(MeshQuery&&) noexcept;

  bool empty() const;
  int numTriangles() const;

  /// Appends to `out` every crossing of the line p + t d (d unit) with the mesh, sorted by t
  /// (only the appended part is sorted), coincident crossings (the line through an edge or a
  /// vertex) reported once. Returns the number appended. Degenerate triangles and triangles
  /// parallel to the line are not crossed.
  /// Cost: O(log n + crossings) for a line through a well-shaped mesh. Allocates only when `out`
  /// has to grow beyond its capacity (reserve it once for an allocation-free hot path).
  /// @pre |d| = 1.
  int crossLine(const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                std::vector<LineCrossing>* out) const;

  /// The mesh point nearest to the infinite line p + t d (d unit), by branch and bound over the
  /// hierarchy (oriented-box bounding spheres as lower bounds, exact line-triangle distances at
  /// the leaves). Cost: O(log n) typically, O(n) worst case. No allocation.
  LineNearest nearestToLine(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const;

  /// The mesh point nearest to the point p, over every triangle (a set-up query: O(n) in the
  /// triangle count, no allocation). An empty mesh, or a point so far off that no distance is
  /// finite, gives `valid` false.
  PointNearest nearestToPoint(const Eigen::Vector3d& p) const;

  /// Whether p lies inside the closed mesh: the parity of the crossings ahead of p along a fixed
  /// skew ray (one that no axis-aligned or symmetric mesh feature lies along). `scratch` holds the
  /// crossings (cleared first; reserve it once for an allocation-free loop). False for an empty
  /// mesh; a point on the surface itself may go either way.
  bool contains(const Eigen::Vector3d& p, std::vector<LineCrossing>* scratch) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The mesh point nearest to the point p, over every triangle, without building a hierarchy:
/// what MeshQuery::nearestToPoint returns, for a one-off query (a set-up check). O(n), no
/// allocation.
/// @throws std::invalid_argument when a triangle refers to a vertex out of range.
PointNearest nearestPointOnMesh(const TriangleMesh& mesh, const Eigen::Vector3d& p);

}  // namespace proprio
