#include "proprio/core/convex_hull.h"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullError.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <Eigen/Eigenvalues>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

namespace proprio {

namespace {

/// Runs qhull with `options`; returns false (with qhull's message in *error) when it fails.
bool runHull(const std::vector<double>& coords, const char* options, TriangleMesh* hull,
             std::string* error) {
  std::ostringstream log;
  try {
    orgQhull::Qhull qh;
    qh.setErrorStream(&log);
    qh.setOutputStream(&log);
    qh.runQhull("", 3, static_cast<int>(coords.size() / 3), coords.data(), options);
    std::unordered_map<int, int> index;  // qhull point id -> hull vertex
    std::vector<Eigen::Vector3i> triangles;
    for (const orgQhull::QhullFacet& facet : qh.facetList()) {
      if (!facet.isGood()) continue;
      const orgQhull::QhullVertexSet vertices = facet.vertices();
      if (vertices.size() != 3) continue;  // 'Qt'/'QJ' make every facet a triangle
      Eigen::Vector3i t;
      int k = 0;
      for (const orgQhull::QhullVertex& v : vertices) {
        const int id = v.point().id();
        auto it = index.find(id);
        if (it == index.end()) {
          it = index.emplace(id, static_cast<int>(hull->vertices.size())).first;
          hull->vertices.emplace_back(coords[3 * id], coords[3 * id + 1], coords[3 * id + 2]);
        }
        t[k++] = it->second;
      }
      triangles.push_back(t);
    }
    hull->triangles = std::move(triangles);
  } catch (const orgQhull::QhullError& e) {
    *error = e.what();
    hull->vertices.clear();
    hull->triangles.clear();
    return false;
  }
  if (hull->triangles.size() < 4) {
    *error = "qhull returned " + std::to_string(hull->triangles.size()) + " triangles";
    hull->vertices.clear();
    hull->triangles.clear();
    return false;
  }
  // Orient outward: the centroid of the hull vertices lies inside a convex hull.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& v : hull->vertices) centroid += v;
  centroid /= static_cast<double>(hull->vertices.size());
  for (auto& t : hull->triangles) {
    const Eigen::Vector3d& a = hull->vertices[t[0]];
    const Eigen::Vector3d n = (hull->vertices[t[1]] - a).cross(hull->vertices[t[2]] - a);
    if (n.dot(a - centroid) < 0.0) std::swap(t[1], t[2]);
  }
  return true;
}

}  // namespace

TriangleMesh convexHull(const TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  if (n < 4)
    throw std::invalid_argument("convexHull: expected a mesh with at least 4 vertices, got " +
                                std::to_string(n));
  // Points on one line (or one point) span no hull, not even a joggled one.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) mean += v;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& v : mesh.vertices) scatter += (v - mean) * (v - mean).transpose();
  const Eigen::Vector3d spread =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  if (!(spread[1] > 1e-20 * spread[2]))
    throw std::invalid_argument("convexHull: the " + std::to_string(n) +
                                " vertices lie on one line or point (expected them to span a "
                                "plane at least)");
  std::vector<double> coords;
  coords.reserve(3 * n);
  for (const auto& v : mesh.vertices) coords.insert(coords.end(), {v.x(), v.y(), v.z()});
  TriangleMesh hull;
  std::string error;
  if (runHull(coords, "Qt", &hull, &error)) return hull;
  // Flat (coplanar) input: joggle the points so qhull returns a thin hull.
  std::string joggle_error;
  if (runHull(coords, "QJ", &hull, &joggle_error)) return hull;
  throw std::invalid_argument("convexHull: the " + std::to_string(n) +
                              " vertices span no volume (expected points not all on one line); "
                              "qhull: " +
                              error + " / " + joggle_error);
}

}  // namespace proprio
