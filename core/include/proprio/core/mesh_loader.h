#pragma once
/// @file
/// Triangle meshes from files (through assimp) and from URDF primitive shapes.

#include <Eigen/Core>
#include <string>

#include "proprio/core/robot_model.h"

namespace proprio {

/// Loads every triangle of a mesh file (STL, binary or ASCII, Collada, OBJ, ... whatever assimp
/// reads) into one mesh in the file's frame: node transforms are applied (the node tree is walked
/// from the root, transforms multiplied), Collada's up axis is ignored (ROS convention), identical
/// vertices are joined, polygons are triangulated and points and lines are dropped. Each vertex is
/// then multiplied component-wise by `scale`; a scale (or node transform) with a negative
/// determinant mirrors the mesh, and the winding of its triangles is flipped so they stay
/// counter-clockwise seen from outside.
/// @throws std::runtime_error naming the file when it does not exist, assimp cannot read it, or it
///   holds no triangle.
TriangleMesh loadMesh(const std::string& file,
                      const Eigen::Vector3d& scale = Eigen::Vector3d::Ones());

/// A closed box centred at the origin with edge lengths `size` (12 triangles, outward).
/// @throws std::invalid_argument when an edge length is not positive.
TriangleMesh boxMesh(const Eigen::Vector3d& size);

/// A closed cylinder centred at the origin, axis z, as a prism over a regular `segments`-gon
/// inscribed in the circle of radius `radius` (4 * segments triangles, outward).
/// @throws std::invalid_argument when radius or length is not positive or segments < 3.
TriangleMesh cylinderMesh(double radius, double length, int segments = 32);

/// A closed UV sphere centred at the origin with `segments` meridians and segments / 2 parallels
/// bands, vertices on the sphere (outward).
/// @throws std::invalid_argument when radius is not positive or segments < 4.
TriangleMesh sphereMesh(double radius, int segments = 32);

/// Signed volume enclosed by a closed mesh: positive when the triangles face outward.
double signedVolume(const TriangleMesh& mesh);

}  // namespace proprio
