#include "proprio/core/mesh_loader.h"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace proprio {

namespace {

Eigen::Matrix4d toEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d out;
  out << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return out;
}

/// Appends the triangles of every mesh under `node`, placed by the accumulated node transform
/// T_FileNode and then scaled.
void collect(const aiScene& scene, const aiNode& node, const Eigen::Matrix4d& T_FileParent,
             const Eigen::Vector3d& scale, TriangleMesh* out) {
  const Eigen::Matrix4d T_FileNode = T_FileParent * toEigen(node.mTransformation);
  Eigen::Matrix4d T = scale.homogeneous().asDiagonal() * T_FileNode;
  const bool mirrored = T.topLeftCorner<3, 3>().determinant() < 0.0;
  for (unsigned k = 0; k < node.mNumMeshes; ++k) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[k]];
    const int offset = static_cast<int>(out->vertices.size());
    bool any = false;
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;
      any = true;
      const Eigen::Vector3i t(offset + static_cast<int>(face.mIndices[0]),
                              offset + static_cast<int>(face.mIndices[1]),
                              offset + static_cast<int>(face.mIndices[2]));
      out->triangles.push_back(mirrored ? Eigen::Vector3i(t[0], t[2], t[1]) : t);
    }
    if (!any) continue;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      out->vertices.push_back((T * Eigen::Vector4d(p.x, p.y, p.z, 1.0)).head<3>());
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    collect(scene, *node.mChildren[c], T_FileNode, scale, out);
}

void requirePositive(double value, const char* what, const char* shape) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw std::invalid_argument(std::string(shape) + ": expected a positive finite " + what +
                                ", got " + std::to_string(value));
}

}  // namespace

TriangleMesh loadMesh(const std::string& file, const Eigen::Vector3d& scale) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw std::runtime_error("loadMesh: mesh file '" + file + "' does not exist");
  if (!scale.allFinite() || (scale.array() == 0.0).any())
    throw std::invalid_argument("loadMesh: expected a finite non-zero scale for '" + file +
                                "', got " + std::to_string(scale.x()) + " " +
                                std::to_string(scale.y()) + " " + std::to_string(scale.z()));
  Assimp::Importer importer;
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr)
    throw std::runtime_error("loadMesh: assimp cannot read mesh file '" + file +
                             "': " + importer.GetErrorString());
  TriangleMesh mesh;
  collect(*scene, *scene->mRootNode, Eigen::Matrix4d::Identity(), scale, &mesh);
  if (mesh.empty())
    throw std::runtime_error("loadMesh: mesh file '" + file + "' holds no triangle");
  return mesh;
}

TriangleMesh boxMesh(const Eigen::Vector3d& size) {
  requirePositive(size.x(), "edge length x", "boxMesh");
  requirePositive(size.y(), "edge length y", "boxMesh");
  requirePositive(size.z(), "edge length z", "boxMesh");
  TriangleMesh m;
  const Eigen::Vector3d h = 0.5 * size;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                            (i & 4) ? h.z() : -h.z());
  // Two triangles per face, counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

TriangleMesh cylinderMesh(double radius, double length, int segments) {
  requirePositive(radius, "radius", "cylinderMesh");
  requirePositive(length, "length", "cylinderMesh");
  if (segments < 3)
    throw std::invalid_argument("cylinderMesh: expected at least 3 segments, got " +
                                std::to_string(segments));
  TriangleMesh m;
  const int n = segments;
  for (int side = 0; side < 2; ++side)
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * M_PI * i / n;
      m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a),
                              (side ? 0.5 : -0.5) * length);
    }
  const int bottom = 2 * n, top = 2 * n + 1;
  m.vertices.emplace_back(0.0, 0.0, -0.5 * length);
  m.vertices.emplace_back(0.0, 0.0, 0.5 * length);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.triangles.emplace_back(i, j, n + j);
    m.triangles.emplace_back(i, n + j, n + i);
    m.triangles.emplace_back(bottom, j, i);
    m.triangles.emplace_back(top, n + i, n + j);
  }
  return m;
}

TriangleMesh sphereMesh(double radius, int segments) {
  requirePositive(radius, "radius", "sphereMesh");
  if (segments < 4)
    throw std::invalid_argument("sphereMesh: expected at least 4 segments, got " +
                                std::to_string(segments));
  const int n = segments, bands = segments / 2;
  TriangleMesh m;
  m.vertices.emplace_back(0.0, 0.0, radius);
  for (int k = 1; k < bands; ++k) {
    const double theta = M_PI * k / bands;
    for (int i = 0; i < n; ++i) {
      const double phi = 2.0 * M_PI * i / n;
      m.vertices.emplace_back(radius * std::sin(theta) * std::cos(phi),
                              radius * std::sin(theta) * std::sin(phi), radius * std::cos(theta));
    }
  }
  const int south = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0.0, 0.0, -radius);
  auto ring = [n](int k, int i) { return 1 + (k - 1) * n + (i % n); };
  for (int i = 0; i < n; ++i) {
    m.triangles.emplace_back(0, ring(1, i), ring(1, i + 1));
    for (int k = 1; k + 1 < bands; ++k) {
      m.triangles.emplace_back(ring(k, i), ring(k + 1, i), ring(k + 1, i + 1));
      m.triangles.emplace_back(ring(k, i), ring(k + 1, i + 1), ring(k, i + 1));
    }
    m.triangles.emplace_back(south, ring(bands - 1, i + 1), ring(bands - 1, i));
  }
  return m;
}

double signedVolume(const TriangleMesh& mesh) {
  double v = 0.0;
  for (const auto& t : mesh.triangles)
    v += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]]));
  return v / 6.0;
}

}  // namespace proprio
