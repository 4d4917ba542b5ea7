#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>

#include "proprio/core/mesh_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::makeTempDir;
using test::writeFile;

/// A unit cube centred at the origin as OBJ text (quads, counter-clockwise from outside).
const char* kCubeObj =
    "v -0.5 -0.5 -0.5\nv 0.5 -0.5 -0.5\nv 0.5 0.5 -0.5\nv -0.5 0.5 -0.5\n"
    "v -0.5 -0.5 0.5\nv 0.5 -0.5 0.5\nv 0.5 0.5 0.5\nv -0.5 0.5 0.5\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

/// Every directed edge appears once and its reverse once: closed and consistently oriented.
void expectClosedAndConsistent(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  for (const auto& [e, count] : edges) {
    EXPECT_EQ(count, 1) << "edge " << e.first << "-" << e.second << " used twice the same way";
    EXPECT_EQ(edges.count({e.second, e.first}), 1u)
        << "edge " << e.first << "-" << e.second << " has no twin: mesh not closed";
  }
}

/// For a convex mesh around the origin every triangle normal points away from the origin.
void expectOutwardAroundOrigin(const TriangleMesh& m) {
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
    EXPECT_GT((b - a).cross(c - a).dot((a + b + c) / 3.0), 0.0);
  }
}

void bounds(const TriangleMesh& m, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  *lo = Eigen::Vector3d::Constant(1e300);
  *hi = -*lo;
  for (const auto& v : m.vertices) {
    *lo = lo->cwiseMin(v);
    *hi = hi->cwiseMax(v);
  }
}

TEST(MeshLoader, ObjCubeTriangulatedClosedOutward) {
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/cube.obj", kCubeObj);
  const TriangleMesh m = loadMesh(dir + "/cube.obj");
  EXPECT_EQ(m.numTriangles(), 12);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NEAR(signedVolume(m), 1.0, 1e-12);
  expectClosedAndConsistent(m);
  expectOutwardAroundOrigin(m);
}

TEST(MeshLoader, ScaleAppliedPerAxis) {
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/cube.obj", kCubeObj);
  const TriangleMesh m = loadMesh(dir + "/cube.obj", Eigen::Vector3d(2.0, 3.0, 4.0));
  EXPECT_NEAR(signedVolume(m), 24.0, 1e-12);
  Eigen::Vector3d lo, hi;
  bounds(m, &lo, &hi);
  EXPECT_TRUE(hi.isApprox(Eigen::Vector3d(1.0, 1.5, 2.0)));
  EXPECT_TRUE(lo.isApprox(Eigen::Vector3d(-1.0, -1.5, -2.0)));
}

TEST(MeshLoader, NegativeScaleMirrorsAndFlipsWinding) {
  const std::string dir = makeTempDir("proprio-mesh");
  // An off-centre box so the mirror is visible in the vertices.
  writeFile(dir + "/box.obj",
            "v 1 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 0 1\nv 2 0 1\nv 2 1 1\nv 1 1 1\n"
            "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const TriangleMesh plain = loadMesh(dir + "/box.obj");
  ASSERT_NEAR(signedVolume(plain), 1.0, 1e-12);
  for (const Eigen::Vector3d& scale : {Eigen::Vector3d(-1, 1, 1), Eigen::Vector3d(-2, -1, -1)}) {
    const TriangleMesh m = loadMesh(dir + "/box.obj", scale);
    EXPECT_NEAR(signedVolume(m), std::abs(scale.prod()), 1e-12) << scale.transpose();
    expectClosedAndConsistent(m);
    Eigen::Vector3d lo, hi;
    bounds(m, &lo, &hi);
    EXPECT_NEAR(hi.x(), scale.x() * 1.0, 1e-12);
    EXPECT_NEAR(lo.x(), scale.x() * 2.0, 1e-12);
  }
  // Two negative axes: no mirror, winding unchanged, volume still positive.
  const TriangleMesh rotated = loadMesh(dir + "/box.obj", Eigen::Vector3d(-1, -1, 1));
  EXPECT_NEAR(signedVolume(rotated), 1.0, 1e-12);
}

TEST(MeshLoader, ColladaNodeTransformsAppliedAndUpAxisIgnored) {
  // A unit cube under two nested nodes: translate (1 2 3), then a child scaled by 2 along x. The
  // file says Y_UP; ROS ignores that, so no rotation may appear.
  const std::string dae = R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube"><mesh>
      <source id="cube-pos">
        <float_array id="cube-pos-array" count="24">-0.5 -0.5 -0.5 0.5 -0.5 -0.5 0.5 0.5 -0.5 -0.5 0.5 -0.5 -0.5 -0.5 0.5 0.5 -0.5 0.5 0.5 0.5 0.5 -0.5 0.5 0.5</float_array>
        <technique_common><accessor source="#cube-pos-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="cube-vtx"><input semantic="POSITION" source="#cube-pos"/></vertices>
      <triangles count="12">
        <input semantic="VERTEX" source="#cube-vtx" offset="0"/>
        <p>0 3 2 0 2 1 4 5 6 4 6 7 0 1 5 0 5 4 1 2 6 1 6 5 2 3 7 2 7 6 3 0 4 3 4 7</p>
      </triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="outer" name="outer">
        <translate>1 2 3</translate>
        <node id="inner" name="inner">
          <scale>2 1 1</scale>
          <instance_geometry url="#cube"/>
        </node>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
)";
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/cube.dae", dae);
  const TriangleMesh m = loadMesh(dir + "/cube.dae");
  EXPECT_EQ(m.numTriangles(), 12);
  Eigen::Vector3d lo, hi;
  bounds(m, &lo, &hi);
  EXPECT_TRUE(lo.isApprox(Eigen::Vector3d(0.0, 1.5, 2.5), 1e-6)) << lo.transpose();
  EXPECT_TRUE(hi.isApprox(Eigen::Vector3d(2.0, 2.5, 3.5), 1e-6)) << hi.transpose();
  EXPECT_NEAR(signedVolume(m), 2.0, 1e-6);
}

void putFloat(std::string* s, float f) {
  char b[4];
  std::memcpy(b, &f, 4);
  s->append(b, 4);
}

TEST(MeshLoader, BinaryStlWhoseHeaderStartsWithSolid) {
  const TriangleMesh cube = boxMesh(Eigen::Vector3d::Ones());
  std::string stl = "solid this header lies: the file is binary";
  stl.resize(80, ' ');
  const uint32_t n = static_cast<uint32_t>(cube.triangles.size());
  char count[4];
  std::memcpy(count, &n, 4);
  stl.append(count, 4);
  for (const auto& t : cube.triangles) {
    for (int k = 0; k < 3; ++k) putFloat(&stl, 0.0f);  // normal: unused
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) putFloat(&stl, static_cast<float>(cube.vertices[t[k]][c]));
    stl.append(2, '\0');
  }
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/cube.stl", stl);
  const TriangleMesh m = loadMesh(dir + "/cube.stl");
  EXPECT_EQ(m.numTriangles(), 12);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NEAR(signedVolume(m), 1.0, 1e-6);
  expectClosedAndConsistent(m);
}

TEST(MeshLoader, AsciiStl) {
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/tri.stl",
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
            "endloop\nendfacet\nendsolid t\n");
  const TriangleMesh m = loadMesh(dir + "/tri.stl");
  ASSERT_EQ(m.numTriangles(), 1);
  const auto& t = m.triangles[0];
  const Eigen::Vector3d n =
      (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
  EXPECT_GT(n.z(), 0.0);
}

TEST(MeshLoader, JvrcColladaMeshHasPlausibleSize) {
  const TriangleMesh m = loadMesh(test::jvrcPackageDir() + "/meshes/R_KNEE_S.dae");
  EXPECT_GT(m.numTriangles(), 100);
  Eigen::Vector3d lo, hi;
  bounds(m, &lo, &hi);
  // A shank of a 1.7 m robot: between 0.2 and 0.5 m long, under 0.2 m wide.
  const Eigen::Vector3d size = hi - lo;
  EXPECT_GT(size.maxCoeff(), 0.2);
  EXPECT_LT(size.maxCoeff(), 0.5);
  EXPECT_LT(size.minCoeff(), 0.2);
}

TEST(MeshLoader, MissingFileNamesTheFile) {
  try {
    loadMesh("/nonexistent/dir/foot.stl");
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/foot.stl"), std::string::npos)
        << e.what();
  }
}

TEST(MeshLoader, UnreadableFileNamesTheFile) {
  const std::string dir = makeTempDir("proprio-mesh");
  writeFile(dir + "/junk.stl", "this is not a mesh");
  try {
    loadMesh(dir + "/junk.stl");
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.stl"), std::string::npos) << e.what();
  }
}

TEST(Primitives, BoxClosedOutwardExactVolume) {
  const TriangleMesh m = boxMesh(Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(m.numTriangles(), 12);
  EXPECT_NEAR(signedVolume(m), 0.006, 1e-15);
  expectClosedAndConsistent(m);
  expectOutwardAroundOrigin(m);
}

TEST(Primitives, CylinderClosedOutward) {
  const int n = 32;
  const double r = 0.05, l = 0.4;
  const TriangleMesh m = cylinderMesh(r, l, n);
  EXPECT_EQ(m.numTriangles(), 4 * n);
  EXPECT_NEAR(signedVolume(m), 0.5 * n * r * r * std::sin(2 * M_PI / n) * l, 1e-12);
  expectClosedAndConsistent(m);
  expectOutwardAroundOrigin(m);
  Eigen::Vector3d lo, hi;
  bounds(m, &lo, &hi);
  EXPECT_NEAR(hi.z(), 0.2, 1e-15);
  EXPECT_NEAR(lo.z(), -0.2, 1e-15);
}

TEST(Primitives, SphereClosedOutward) {
  const double r = 0.1;
  const TriangleMesh m = sphereMesh(r, 32);
  expectClosedAndConsistent(m);
  expectOutwardAroundOrigin(m);
  const double exact = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_GT(signedVolume(m), 0.97 * exact);
  EXPECT_LT(signedVolume(m), exact);
  for (const auto& v : m.vertices) EXPECT_NEAR(v.norm(), r, 1e-15);
}

TEST(Primitives, BadSizesRejectedWithTheValue) {
  EXPECT_THROW(boxMesh(Eigen::Vector3d(0.1, 0.0, 0.1)), std::invalid_argument);
  EXPECT_THROW(cylinderMesh(-1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(sphereMesh(0.1, 2), std::invalid_argument);
  try {
    sphereMesh(-0.25);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("-0.25"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace proprio
