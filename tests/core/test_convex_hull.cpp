#include <gtest/gtest.h>

#include <map>
#include <random>
#include <utility>

#include "proprio/core/convex_hull.h"
#include "proprio/core/mesh_loader.h"

namespace proprio {
namespace {

/// Largest signed distance of any point outside the hull's triangle planes (<= 0: all inside).
double maxOutside(const TriangleMesh& hull, const std::vector<Eigen::Vector3d>& points) {
  double worst = -1e300;
  for (const auto& t : hull.triangles) {
    const Eigen::Vector3d a = hull.vertices[t[0]];
    const Eigen::Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a).normalized();
    for (const auto& p : points) worst = std::max(worst, n.dot(p - a));
  }
  return worst;
}

void expectClosed(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, count] : edges) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(edges.count({e.second, e.first}), 1u);
  }
}

TEST(ConvexHull, CubeWithInteriorPointsHasTwelveOutwardTriangles) {
  TriangleMesh cube = boxMesh(Eigen::Vector3d(1.0, 2.0, 3.0));
  cube.vertices.emplace_back(0.1, 0.2, 0.3);  // interior points, not part of the hull
  cube.vertices.emplace_back(-0.2, 0.0, 1.0);
  const TriangleMesh hull = convexHull(cube);
  EXPECT_EQ(hull.numTriangles(), 12);
  EXPECT_EQ(hull.vertices.size(), 8u);
  EXPECT_NEAR(signedVolume(hull), 6.0, 1e-12);
  expectClosed(hull);
  EXPECT_LE(maxOutside(hull, cube.vertices), 1e-12);
}

TEST(ConvexHull, RandomCloudInsideAndHullVerticesFromInput) {
  std::mt19937 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  TriangleMesh cloud;
  for (int i = 0; i < 2000; ++i) cloud.vertices.emplace_back(g(rng), 0.5 * g(rng), 2.0 * g(rng));
  const TriangleMesh hull = convexHull(cloud);
  EXPECT_GT(hull.numTriangles(), 20);
  EXPECT_GT(signedVolume(hull), 0.0);
  expectClosed(hull);
  EXPECT_LE(maxOutside(hull, cloud.vertices), 1e-9);
  for (const auto& v : hull.vertices) {
    bool found = false;
    for (const auto& p : cloud.vertices) found = found || (p - v).norm() == 0.0;
    EXPECT_TRUE(found) << v.transpose();
  }
}

TEST(ConvexHull, SphereMeshHullKeepsAllVertices) {
  const TriangleMesh sphere = sphereMesh(0.3, 16);
  const TriangleMesh hull = convexHull(sphere);
  EXPECT_EQ(hull.vertices.size(), sphere.vertices.size());
  EXPECT_NEAR(signedVolume(hull), signedVolume(sphere), 1e-12);
  EXPECT_LE(maxOutside(hull, sphere.vertices), 1e-12);
}

TEST(ConvexHull, FlatInputStillGivesAHull) {
  TriangleMesh square;
  for (double x : {0.0, 1.0})
    for (double y : {0.0, 1.0}) square.vertices.emplace_back(x, y, 0.0);
  square.vertices.emplace_back(0.5, 0.5, 0.0);
  const TriangleMesh hull = convexHull(square);
  EXPECT_GE(hull.numTriangles(), 4);
  EXPECT_NEAR(signedVolume(hull), 0.0, 1e-9);
}

TEST(ConvexHull, TooFewOrCollinearPointsRejected) {
  TriangleMesh three;
  three.vertices = {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  try {
    convexHull(three);
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("got 3"), std::string::npos) << e.what();
  }
  TriangleMesh line;
  for (int i = 0; i < 6; ++i) line.vertices.emplace_back(i, 2.0 * i, 0.0);
  EXPECT_THROW(convexHull(line), std::invalid_argument);
}

}  // namespace
}  // namespace proprio
