#pragma once
/// @file
/// Convex hulls of triangle meshes (through qhull).

#include "proprio/core/robot_model.h"

namespace proprio {

/// The convex hull of the vertices of `mesh` as a closed triangle mesh: only the hull's vertices
/// are kept, every facet is triangulated, and every triangle is counter-clockwise seen from
/// outside. Nearly flat input is joggled (qhull option QJ) so a thin hull still comes out.
/// Unreferenced vertices of `mesh` are taken into account as well. Cost: O(n log n) in the vertex
/// count.
/// @throws std::invalid_argument when the mesh has fewer than 4 vertices or all of them lie on one
///   line or point, with the vertex count and qhull's message.
TriangleMesh convexHull(const TriangleMesh& mesh);

}  // namespace proprio
