// Line queries against analytic answers (a cube, a sphere) and against brute force over every
// triangle on random lines.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "proprio/core/mesh_loader.h"
#include "proprio/core/mesh_query.h"

namespace proprio {
namespace {

// Axis-aligned cube [-h, h]^3, two counter-clockwise (outward) triangles per face.
TriangleMesh cube(double h) { return boxMesh(Eigen::Vector3d::Constant(2.0 * h)); }

// UV sphere of radius r (vertices on the sphere), outward triangles.
TriangleMesh sphere(double r, int rings, int segments) {
  TriangleMesh m;
  m.vertices.emplace_back(0, 0, r);
  for (int i = 1; i < rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2 * M_PI * j / segments;
      m.vertices.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                              r * std::cos(th));
    }
  }
  m.vertices.emplace_back(0, 0, -r);
  const int south = static_cast<int>(m.vertices.size()) - 1;
  const auto id = [&](int ring, int seg) { return 1 + (ring - 1) * segments + seg % segments; };
  for (int j = 0; j < segments; ++j) m.triangles.emplace_back(0, id(1, j), id(1, j + 1));
  for (int i = 1; i < rings - 1; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  for (int j = 0; j < segments; ++j)
    m.triangles.emplace_back(south, id(rings - 1, j + 1), id(rings - 1, j));
  return m;
}

TEST(MeshQuery, CubeCrossingsEnterAndLeave) {
  const MeshQuery q(cube(0.5));
  EXPECT_EQ(q.numTriangles(), 12);
  std::vector<LineCrossing> out;
  ASSERT_EQ(q.crossLine({0, 0.1, 0.2}, {1, 0, 0}, &out), 2);
  EXPECT_NEAR(out[0].t, -0.5, 1e-12);
  EXPECT_TRUE(out[0].entering);
  EXPECT_TRUE(out[0].n.isApprox(Eigen::Vector3d(-1, 0, 0), 1e-12));
  EXPECT_TRUE(out[0].p.isApprox(Eigen::Vector3d(-0.5, 0.1, 0.2), 1e-12));
  EXPECT_NEAR(out[1].t, 0.5, 1e-12);
  EXPECT_FALSE(out[1].entering);
  EXPECT_TRUE(out[1].n.isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
}

TEST(MeshQuery, LineThroughATriangleEdgeIsCrossedOnce) {
  // Each face's diagonal runs through its centre: the line through the centres of two faces
  // meets both triangles of each face on their shared edge.
  const MeshQuery q(cube(0.5));
  std::vector<LineCrossing> out;
  ASSERT_EQ(q.crossLine({0, 0, 0}, {0, 0, 1}, &out), 2);
  EXPECT_NEAR(out[0].t, -0.5, 1e-12);
  EXPECT_NEAR(out[1].t, 0.5, 1e-12);
}

TEST(MeshQuery, CrossingsAreAppendedSorted) {
  const MeshQuery q(cube(0.5));
  std::vector<LineCrossing> out(1);
  const Eigen::Vector3d d = Eigen::Vector3d(-1, -0.2, 0.1).normalized();
  ASSERT_EQ(q.crossLine({0, 0, 0}, d, &out), 2);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_LT(out[1].t, out[2].t);
  EXPECT_NEAR(out[1].t, -0.5 / std::abs(d.x()), 1e-12);
}

TEST(MeshQuery, MissingLineCrossesNothing) {
  const MeshQuery q(cube(0.5));
  std::vector<LineCrossing> out;
  EXPECT_EQ(q.crossLine({0, 0.6, 0}, {1, 0, 0}, &out), 0);
  EXPECT_TRUE(out.empty());
}

TEST(MeshQuery, NearestToLineOnCube) {
  const MeshQuery q(cube(0.5));
  // Parallel to a face: distance 1, nearest point on the face x = 0.5.
  LineNearest n = q.nearestToLine({1.5, 0.1, 0}, {0, 0, 1});
  ASSERT_TRUE(n.valid);
  EXPECT_NEAR(n.distance, 1.0, 1e-12);
  EXPECT_NEAR(n.p_mesh.x(), 0.5, 1e-12);
  EXPECT_NEAR(n.p_mesh.y(), 0.1, 1e-12);
  EXPECT_NEAR((n.p_line - Eigen::Vector3d(1.5, 0.1, 0)).norm(), std::abs(n.t), 1e-12);
  // Parallel to an edge: nearest points on the edge x = y = 0.5.
  n = q.nearestToLine({1.5, 1.5, 0}, {0, 0, 1});
  EXPECT_NEAR(n.distance, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(n.p_mesh.x(), 0.5, 1e-12);
  EXPECT_NEAR(n.p_mesh.y(), 0.5, 1e-12);
  // Skew line above a corner: closest to the vertex (0.5, 0.5, 0.5).
  const Eigen::Vector3d d = Eigen::Vector3d(1, -1, 0).normalized();
  n = q.nearestToLine({1, 1, 1.5}, d);
  EXPECT_NEAR(n.distance, (Eigen::Vector3d(1, 1, 1.5) - Eigen::Vector3d(0.5, 0.5, 0.5)).norm(),
              1e-12);
  EXPECT_TRUE(n.p_mesh.isApprox(Eigen::Vector3d(0.5, 0.5, 0.5), 1e-12));
  // A crossing line is at distance 0.
  n = q.nearestToLine({0, 0.2, 0}, {1, 0, 0});
  EXPECT_EQ(n.distance, 0.0);
}

TEST(MeshQuery, SphereCrossingsAndNearest) {
  const double r = 1.0;
  const MeshQuery q(sphere(r, 60, 120));
  // Faceting error of the chords: r (1 - cos(pi / 120)) ~ 3.4e-4.
  const double tol = 5e-4;
  std::vector<LineCrossing> out;
  ASSERT_EQ(q.crossLine({0.3, 0.4, 0}, {0, 0, 1}, &out), 2);
  const double h = std::sqrt(r * r - 0.25);
  EXPECT_NEAR(out[0].t, -h, tol);
  EXPECT_NEAR(out[1].t, h, tol);
  EXPECT_TRUE(out[0].entering);
  EXPECT_FALSE(out[1].entering);
  EXPECT_NEAR(out[1].n.dot(out[1].p.normalized()), 1.0, 1e-2);
  const LineNearest n = q.nearestToLine({0, 2, 0}, Eigen::Vector3d(1, 0, 1).normalized());
  EXPECT_NEAR(n.distance, 1.0, tol);
  EXPECT_NEAR(n.p_mesh.norm(), 1.0, tol);
  EXPECT_NEAR(n.p_mesh.y(), 1.0, tol);
}

// Brute force over all triangles, for comparison.
int bruteCrossings(const TriangleMesh& m, const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                   std::vector<double>* ts) {
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double dn = d.dot(n);
    if (std::abs(dn) < 1e-14) continue;
    const double s = (a - p).dot(n) / dn;
    const Eigen::Vector3d x = p + s * d;
    if ((b - a).cross(x - a).dot(n) >= 0 && (c - b).cross(x - b).dot(n) >= 0 &&
        (a - c).cross(x - c).dot(n) >= 0)
      ts->push_back(s);
  }
  std::sort(ts->begin(), ts->end());
  return static_cast<int>(ts->size());
}

TEST(MeshQuery, RandomLinesMatchBruteForce) {
  const TriangleMesh m = sphere(0.8, 24, 48);
  const MeshQuery q(m);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  int crossed = 0;
  for (int i = 0; i < 150; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const Eigen::Vector3d d = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    std::vector<LineCrossing> out;
    std::vector<double> ts;
    const int n = q.crossLine(p, d, &out);
    ASSERT_EQ(n, bruteCrossings(m, p, d, &ts)) << "line " << i;
    for (int k = 0; k < n; ++k) EXPECT_NEAR(out[k].t, ts[k], 1e-9);
    crossed += n > 0;
    // Nearest distance: brute force over triangle edges (exact for a non-crossing line).
    const LineNearest near = q.nearestToLine(p, d);
    if (n > 0) {
      EXPECT_EQ(near.distance, 0.0);
      continue;
    }
    double best = 1e9;
    for (const auto& t : m.triangles)
      for (int e = 0; e < 3; ++e) {
        const Eigen::Vector3d a = m.vertices[t[e]], b = m.vertices[t[(e + 1) % 3]];
        // Along the edge, the offset from the line is affine in the edge parameter once projected
        // on the plane normal to d, so the distance is that of the origin to a segment in the
        // plane: closed form (a ternary search here took 145 s under ASan, issue 25).
        const Eigen::Vector3d wa = (a - p) - (a - p).dot(d) * d;
        const Eigen::Vector3d wb = (b - p) - (b - p).dot(d) * d;
        const Eigen::Vector3d e_ab = wb - wa;
        const double len2 = e_ab.squaredNorm();
        const double s = len2 > 0.0 ? std::clamp(-wa.dot(e_ab) / len2, 0.0, 1.0) : 0.0;
        best = std::min(best, (wa + s * e_ab).norm());
      }
    EXPECT_NEAR(near.distance, best, 1e-6) << "line " << i;
    const Eigen::Vector3d w = near.p_mesh - near.p_line;
    EXPECT_NEAR(w.norm(), near.distance, 1e-12);
    EXPECT_NEAR(w.dot(d), 0.0, 1e-9);
  }
  EXPECT_GT(crossed, 30);
}

TEST(MeshQuery, NearestToPointOnCube) {
  const MeshQuery q(cube(1.0));
  const PointNearest face = q.nearestToPoint({2.0, 0.3, 0.1});
  ASSERT_TRUE(face.valid);
  EXPECT_NEAR(face.distance, 1.0, 1e-12);
  EXPECT_NEAR((face.p - Eigen::Vector3d(1.0, 0.3, 0.1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((face.n - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  const PointNearest inside = q.nearestToPoint({0.2, -0.7, 0.1});
  EXPECT_NEAR(inside.distance, 0.3, 1e-12);
  EXPECT_NEAR((inside.p - Eigen::Vector3d(0.2, -1.0, 0.1)).norm(), 0.0, 1e-12);
  const PointNearest corner = q.nearestToPoint({2.0, 3.0, -2.0});
  EXPECT_NEAR((corner.p - Eigen::Vector3d(1.0, 1.0, -1.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(corner.distance, std::sqrt(1.0 + 4.0 + 1.0), 1e-12);
  const PointNearest edge = q.nearestToPoint({2.0, 0.25, 2.0});
  EXPECT_NEAR((edge.p - Eigen::Vector3d(1.0, 0.25, 1.0)).norm(), 0.0, 1e-12);
}

// The one-off search gives the hierarchy's answer (same point, normal and triangle), and refuses
// an index out of range as the query's constructor does.
TEST(MeshQuery, NearestPointOnMeshMatchesTheQuery) {
  const TriangleMesh mesh = sphere(0.5, 12, 24);
  const MeshQuery q(mesh);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const PointNearest a = nearestPointOnMesh(mesh, p), b = q.nearestToPoint(p);
    ASSERT_TRUE(a.valid);
    EXPECT_EQ(a.triangle, b.triangle);
    EXPECT_NEAR((a.p - b.p).norm(), 0.0, 1e-15);
    EXPECT_NEAR((a.n - b.n).norm(), 0.0, 1e-15);
    EXPECT_NEAR(a.distance, (a.p - p).norm(), 1e-15);
  }
  EXPECT_NEAR(nearestPointOnMesh(cube(1.0), {2.0, 0.3, 0.1}).distance, 1.0, 1e-12);
  EXPECT_FALSE(nearestPointOnMesh(TriangleMesh{}, {0, 0, 0}).valid);
  TriangleMesh bad = cube(1.0);
  bad.triangles[2] = Eigen::Vector3i(0, -1, 2);
  EXPECT_THROW(nearestPointOnMesh(bad, {0, 0, 0}), std::invalid_argument);
}

// Inside or outside a sphere, against |p| < r away from the faceting (the facets lie within
// r (1 - cos(pi / 24)) of the sphere).
TEST(MeshQuery, ContainsMatchesTheSphere) {
  const double r = 0.5;
  const MeshQuery q(sphere(r, 24, 48));
  std::vector<LineCrossing> scratch;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  int inside = 0, outside = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    if (std::abs(p.norm() - r) < 0.01) continue;
    const bool in = p.norm() < r;
    EXPECT_EQ(q.contains(p, &scratch), in) << p.transpose();
    (in ? inside : outside) += 1;
  }
  EXPECT_GT(inside, 200);
  EXPECT_GT(outside, 200);
  const MeshQuery box(cube(1.0));
  EXPECT_TRUE(box.contains({0.2, 0.3, -0.1}, &scratch));
  EXPECT_FALSE(box.contains({1.5, 0.0, 0.0}, &scratch));
  // Points whose ray passes through the cube's vertices' and edges' planes.
  EXPECT_TRUE(box.contains({0.0, 0.0, 0.0}, &scratch));
  EXPECT_FALSE(box.contains({-1.5, -1.5, -1.5}, &scratch));
}

TEST(MeshQuery, EmptyMeshAndBadIndices) {
  const MeshQuery empty;
  EXPECT_TRUE(empty.empty());
  std::vector<LineCrossing> out;
  EXPECT_EQ(empty.crossLine({0, 0, 0}, {1, 0, 0}, &out), 0);
  EXPECT_FALSE(empty.nearestToLine({0, 0, 0}, {1, 0, 0}).valid);
  EXPECT_FALSE(empty.nearestToPoint({0, 0, 0}).valid);
  EXPECT_FALSE(empty.contains({0, 0, 0}, &out));
  TriangleMesh bad = cube(1.0);
  bad.triangles[3] = Eigen::Vector3i(0, 1, 8);
  try {
    MeshQuery q(bad);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 3 refers to vertex 8, expected 0..7"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace proprio
