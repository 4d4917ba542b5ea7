#include "proprio/core/mesh_query.h"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/math/bv/OBBRSS.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace proprio {

struct MeshQuery::Impl {
  fcl::BVHModel<fcl::OBBRSSd> bvh;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector3d> normals;  // unit outward normal per triangle (zero if degenerate)
  double scale = 1.0;                    // size of the mesh, for tolerances
};

namespace {

constexpr double kBarycentricSlack = 1e-12;

// Infinite line against an oriented box (slab test), with a small padding.
bool lineHitsObb(const fcl::OBBd& obb, const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                 double pad) {
  const Eigen::Vector3d pl = obb.axis.transpose() * (p - obb.To);
  const Eigen::Vector3d dl = obb.axis.transpose() * d;
  double t0 = -std::numeric_limits<double>::infinity();
  double t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    const double e = obb.extent[i] + pad;
    if (std::abs(dl[i]) < 1e-15) {
      if (std::abs(pl[i]) > e) return false;
      continue;
    }
    double a = (-e - pl[i]) / dl[i], b = (e - pl[i]) / dl[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// Lower bound of the distance from the line to anything inside the box.
double lineObbLowerBound(const fcl::OBBd& obb, const Eigen::Vector3d& p, const Eigen::Vector3d& d) {
  const Eigen::Vector3d w = obb.To - p;
  const double dist = (w - w.dot(d) * d).norm();
  return std::max(0.0, dist - obb.extent.norm());
}

// Moller-Trumbore, two-sided, t unrestricted. Returns true and t on a crossing.
bool lineTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& d, const Eigen::Vector3d& v0,
                  const Eigen::Vector3d& v1, const Eigen::Vector3d& v2, double* t) {
  const Eigen::Vector3d e1 = v1 - v0, e2 = v2 - v0;
  const Eigen::Vector3d h = d.cross(e2);
  const double det = e1.dot(h);
  const double scale = e1.squaredNorm() * e2.squaredNorm();
  if (det * det <= 1e-24 * scale || scale == 0.0) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = p - v0;
  const double u = inv * s.dot(h);
  if (u < -kBarycentricSlack || u > 1.0 + kBarycentricSlack) return false;
  const Eigen::Vector3d qv = s.cross(e1);
  const double v = inv * d.dot(qv);
  if (v < -kBarycentricSlack || u + v > 1.0 + kBarycentricSlack) return false;
  *t = inv * e2.dot(qv);
  return true;
}

// Closest points of the line p + s d (d unit) and the segment a + u (b - a), u in [0, 1].
double lineSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b, double* s, Eigen::Vector3d* q) {
  const Eigen::Vector3d w = a - p, e = b - a;
  const Eigen::Vector3d w_perp = w - w.dot(d) * d;
  const Eigen::Vector3d e_perp = e - e.dot(d) * d;
  const double ee = e_perp.squaredNorm();
  double u = ee > 1e-30 ? -w_perp.dot(e_perp) / ee : 0.0;
  u = std::clamp(u, 0.0, 1.0);
  *q = a + u * e;
  *s = (*q - p).dot(d);
  return (w_perp + u * e_perp).norm();
}

}  // namespace

MeshQuery::MeshQuery() : impl_(std::make_unique<Impl>()) {}

MeshQuery::MeshQuery(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.vertices = mesh.vertices;
  m.triangles = mesh.triangles;
  const int nv = static_cast<int>(mesh.vertices.size());
  std::vector<fcl::Triangle> tris;
  tris.reserve(mesh.triangles.size());
  m.normals.reserve(mesh.triangles.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    for (int k = 0; k < 3; ++k)
      if (t[k] < 0 || t[k] >= nv)
        throw std::invalid_argument("MeshQuery: triangle " + std::to_string(i) +
                                    " refers to vertex " + std::to_string(t[k]) + ", expected 0.." +
                                    std::to_string(nv - 1));
    tris.emplace_back(t[0], t[1], t[2]);
    const Eigen::Vector3d n =
        (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
    const double len = n.norm();
    m.normals.push_back(len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero());
  }
  if (tris.empty()) return;
  m.bvh.beginModel(static_cast<int>(tris.size()), nv);
  m.bvh.addSubModel(m.vertices, tris);
  m.bvh.endModel();
  m.scale = std::max(1e-9, 2.0 * m.bvh.getBV(0).bv.obb.extent.norm());
}

MeshQuery::~MeshQuery() = default;
MeshQuery::MeshQuery(MeshQuery&&) noexcept = default;
MeshQuery& MeshQuery::operator=(MeshQuery&&) noexcept = default;

bool MeshQuery::empty() const { return impl_->triangles.empty(); }
int MeshQuery::numTriangles() const { return static_cast<int>(impl_->triangles.size()); }

namespace {

struct CrossVisitor {
  const fcl::BVHModel<fcl::OBBRSSd>* bvh;
  const std::vector<Eigen::Vector3d>* vertices;
  const std::vector<Eigen::Vector3i>* triangles;
  const std::vector<Eigen::Vector3d>* normals;
  Eigen::Vector3d p, d;
  double pad;
  std::vector<LineCrossing>* out;

  void visit(int id) {
    const fcl::BVNode<fcl::OBBRSSd>& node = bvh->getBV(id);
    if (!lineHitsObb(node.bv.obb, p, d, pad)) return;
    if (!node.isLeaf()) {
      visit(node.leftChild());
      visit(node.rightChild());
      return;
    }
    const int tri = node.primitiveId();
    const Eigen::Vector3i& t = (*triangles)[tri];
    double s = 0.0;
    if (!lineTriangle(p, d, (*vertices)[t[0]], (*vertices)[t[1]], (*vertices)[t[2]], &s)) return;
    LineCrossing c;
    c.t = s;
    c.p = p + s * d;
    c.n = (*normals)[tri];
    c.triangle = tri;
    c.entering = d.dot(c.n) < 0.0;
    out->push_back(c);
  }
};

}  // namespace

int MeshQuery::crossLine(const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                         std::vector<LineCrossing>* out) const {
  const Impl& m = *impl_;
  if (m.triangles.empty()) return 0;
  const size_t first = out->size();
  CrossVisitor v{&m.bvh, &m.vertices, &m.triangles, &m.normals, p, d, 1e-9 * m.scale, out};
  v.visit(0);
  const auto begin = out->begin() + static_cast<std::ptrdiff_t>(first);
  std::sort(begin, out->end(),
            [](const LineCrossing& a, const LineCrossing& b) { return a.t < b.t; });
  const double tol = 1e-9 * m.scale;
  const auto last =
      std::unique(begin, out->end(), [tol](const LineCrossing& a, const LineCrossing& b) {
        return a.entering == b.entering && std::abs(a.t - b.t) <= tol;
      });
  out->erase(last, out->end());
  return static_cast<int>(out->size() - first);
}

namespace {

struct NearestVisitor {
  const fcl::BVHModel<fcl::OBBRSSd>* bvh;
  const std::vector<Eigen::Vector3d>* vertices;
  const std::vector<Eigen::Vector3i>* triangles;
  Eigen::Vector3d p, d;
  LineNearest best;

  void leaf(int tri) {
    const Eigen::Vector3i& t = (*triangles)[tri];
    const Eigen::Vector3d& a = (*vertices)[t[0]];
    const Eigen::Vector3d& b = (*vertices)[t[1]];
    const Eigen::Vector3d& c = (*vertices)[t[2]];
    double s = 0.0;
    if (lineTriangle(p, d, a, b, c, &s)) {
      best.valid = true;
      best.distance = 0.0;
      best.t = s;
      best.p_line = p + s * d;
      best.p_mesh = best.p_line;
      best.triangle = tri;
      return;
    }
    const Eigen::Vector3d* ends[3][2] = {{&a, &b}, {&b, &c}, {&c, &a}};
    for (const auto& e : ends) {
      Eigen::Vector3d q;
      const double dist = lineSegment(p, d, *e[0], *e[1], &s, &q);
      if (dist < best.distance) {
        best.valid = true;
        best.distance = dist;
        best.t = s;
        best.p_line = p + s * d;
        best.p_mesh = q;
        best.triangle = tri;
      }
    }
  }

  void visit(int id, double bound) {
    if (bound >= best.distance) return;
    const fcl::BVNode<fcl::OBBRSSd>& node = bvh->getBV(id);
    if (node.isLeaf()) {
      leaf(node.primitiveId());
      return;
    }
    const int l = node.leftChild(), r = node.rightChild();
    const double bl = lineObbLowerBound(bvh->getBV(l).bv.obb, p, d);
    const double br = lineObbLowerBound(bvh->getBV(r).bv.obb, p, d);
    if (bl <= br) {
      visit(l, bl);
      visit(r, br);
    } else {
      visit(r, br);
      visit(l, bl);
    }
  }
};

}  // namespace

LineNearest MeshQuery::nearestToLine(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const {
  const Impl& m = *impl_;
  NearestVisitor v{&m.bvh, &m.vertices, &m.triangles, p, d, LineNearest{}};
  v.best.distance = std::numeric_limits<double>::infinity();
  if (m.triangles.empty()) {
    v.best.distance = 0.0;
    return v.best;
  }
  v.visit(0, lineObbLowerBound(m.bvh.getBV(0).bv.obb, p, d));
  return v.best;
}

namespace {

// The point of triangle abc nearest to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace

namespace {

// Brute force over the triangles; `normals` (unit, zero for a degenerate triangle) when known,
// else computed per triangle.
PointNearest nearestOnTriangles(const std::vector<Eigen::Vector3d>& vertices,
                                const std::vector<Eigen::Vector3i>& triangles,
                                const std::vector<Eigen::Vector3d>* normals,
                                const Eigen::Vector3d& p) {
  PointNearest best;
  best.distance = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < triangles.size(); ++i) {
    const Eigen::Vector3i& t = triangles[i];
    Eigen::Vector3d n;
    if (normals) {
      n = (*normals)[i];
    } else {
      n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
      const double len = n.norm();
      n = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    }
    if (n.isZero()) continue;
    const Eigen::Vector3d q = closestOnTriangle(p, vertices[t[0]], vertices[t[1]], vertices[t[2]]);
    const double dist = (q - p).norm();
    if (dist < best.distance) {
      best.valid = true;
      best.p = q;
      best.n = n;
      best.distance = dist;
      best.triangle = static_cast<int>(i);
    }
  }
  if (!best.valid) best.distance = 0.0;
  return best;
}

}  // namespace

PointNearest MeshQuery::nearestToPoint(const Eigen::Vector3d& p) const {
  return nearestOnTriangles(impl_->vertices, impl_->triangles, &impl_->normals, p);
}

PointNearest nearestPointOnMesh(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  const int nv = static_cast<int>(mesh.vertices.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles[i][k] < 0 || mesh.triangles[i][k] >= nv)
        throw std::invalid_argument("nearestPointOnMesh: triangle " + std::to_string(i) +
                                    " refers to vertex " + std::to_string(mesh.triangles[i][k]) +
                                    ", expected 0.." + std::to_string(nv - 1));
  return nearestOnTriangles(mesh.vertices, mesh.triangles, nullptr, p);
}

bool MeshQuery::contains(const Eigen::Vector3d& p, std::vector<LineCrossing>* scratch) const {
  static const Eigen::Vector3d d = Eigen::Vector3d(0.5377, 0.3012, 0.7873).normalized();
  scratch->clear();
  crossLine(p, d, scratch);
  int ahead = 0;
  for (const LineCrossing& c : *scratch) ahead += c.t > 0.0;
  return ahead % 2 == 1;
}

}  // namespace proprio
