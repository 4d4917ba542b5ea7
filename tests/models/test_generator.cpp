// The committed humanoid (models/proprio_humanoid) is exactly what the generator writes, and its
// link covers are closed, outward-facing meshes of reasonable size.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;

const fs::path kModelDir = fs::path(PROPRIO_MODELS_DIR) / "proprio_humanoid";
const fs::path kUrdf = kModelDir / "urdf" / "proprio_humanoid.urdf";

std::string readFile(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

std::vector<std::string> listDir(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::is_directory(dir)) return names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

using Vertex = std::array<float, 3>;
using Triangle = std::array<Vertex, 3>;

struct Stl {
  std::string header;
  std::vector<Triangle> triangles;
  bool valid = false;
};

/// Binary STL: 80-byte header, uint32 count, 50 bytes per triangle (normal, 3 vertices, uint16).
Stl readStl(const fs::path& path) {
  Stl stl;
  const std::string b = readFile(path);
  if (b.size() < 84) return stl;
  stl.header = b.substr(0, 80);
  auto u32 = [&](std::size_t at) {
    std::uint32_t x = 0;
    for (int i = 0; i < 4; ++i)
      x |= static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
    return x;
  };
  auto f32 = [&](std::size_t at) {
    const std::uint32_t bits = u32(at);
    float f = 0.0f;
    std::memcpy(&f, &bits, sizeof(f));
    return f;
  };
  const std::uint32_t n = u32(80);
  if (b.size() != 84 + 50 * static_cast<std::size_t>(n)) return stl;
  for (std::uint32_t t = 0; t < n; ++t) {
    const std::size_t at = 84 + 50 * static_cast<std::size_t>(t) + 12;
    Triangle tri;
    for (int v = 0; v < 3; ++v) {
      for (int k = 0; k < 3; ++k) tri[v][k] = f32(at + 12 * v + 4 * k);
    }
    stl.triangles.push_back(tri);
  }
  stl.valid = true;
  return stl;
}

double signedVolume(const std::vector<Triangle>& triangles) {
  double v = 0.0;
  for (const Triangle& t : triangles) {
    const double a[3] = {t[0][0], t[0][1], t[0][2]};
    const double b[3] = {t[1][0], t[1][1], t[1][2]};
    const double c[3] = {t[2][0], t[2][1], t[2][2]};
    v += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
         a[2] * (b[0] * c[1] - b[1] * c[0]);
  }
  return v / 6.0;
}

std::string attribute(const std::string& element, const std::string& name) {
  std::smatch m;
  if (std::regex_search(element, m, std::regex("\\b" + name + "=\"([^\"]*)\""))) return m[1];
  return "";
}

std::array<double, 3> triple(const std::string& text) {
  std::array<double, 3> v{0, 0, 0};
  std::sscanf(text.c_str(), "%lf %lf %lf", &v[0], &v[1], &v[2]);
  return v;
}

struct UrdfLink {
  double mass = 0.0;
  std::string mesh;
};

struct UrdfJoint {
  std::string type, parent, child, rpy;
  std::array<double, 3> xyz{0, 0, 0};
};

struct Urdf {
  std::map<std::string, UrdfLink> links;
  std::map<std::string, UrdfJoint> joints;
};

/// Enough of the generator's URDF layout for the checks below (one element per line).
Urdf readUrdf(const std::string& text) {
  Urdf u;
  const std::regex link_re("<link name=\"([^\"]+)\"(/?)>");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), link_re);
       it != std::sregex_iterator(); ++it) {
    UrdfLink l;
    if ((*it)[2] != "/") {
      const std::size_t begin = it->position(0);
      const std::string body = text.substr(begin, text.find("</link>", begin) - begin);
      std::smatch m;
      if (std::regex_search(body, m, std::regex("<mass value=\"([^\"]+)\""))) {
        l.mass = std::stod(m[1]);
      }
      if (std::regex_search(body, m, std::regex("<mesh filename=\"([^\"]+)\""))) l.mesh = m[1];
    }
    u.links[(*it)[1]] = l;
  }
  const std::regex joint_re("<joint name=\"([^\"]+)\" type=\"([^\"]+)\">");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), joint_re);
       it != std::sregex_iterator(); ++it) {
    const std::size_t begin = it->position(0);
    const std::string body = text.substr(begin, text.find("</joint>", begin) - begin);
    UrdfJoint j;
    j.type = (*it)[2];
    std::smatch m;
    if (std::regex_search(body, m, std::regex("<parent link=\"([^\"]+)\""))) j.parent = m[1];
    if (std::regex_search(body, m, std::regex("<child link=\"([^\"]+)\""))) j.child = m[1];
    if (std::regex_search(body, m, std::regex("<origin [^>]*>"))) {
      j.xyz = triple(attribute(m[0], "xyz"));
      j.rpy = attribute(m[0], "rpy");
    }
    u.joints[(*it)[1]] = j;
  }
  return u;
}

TEST(ModelGenerator, OutputIsByteIdenticalToCommittedModel) {
  const fs::path out =
      fs::temp_directory_path() / ("proprio_model_generator_test_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string command =
      std::string("\"") + PROPRIO_MODEL_GENERATOR + "\" \"" + out.string() + "\"";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  for (const char* sub : {"urdf", "meshes"}) {
    const std::vector<std::string> committed = listDir(kModelDir / sub);
    const std::vector<std::string> generated = listDir(out / sub);
    ASSERT_FALSE(committed.empty()) << (kModelDir / sub);
    EXPECT_EQ(committed, generated) << sub;
    for (const std::string& name : generated) {
      EXPECT_TRUE(readFile(kModelDir / sub / name) == readFile(out / sub / name))
          << sub << "/" << name << " differs from the committed file; regenerate the model";
    }
  }
  fs::remove_all(out);
}

TEST(ModelGenerator, MeshesAreClosedOutwardFacingAndSized) {
  const std::vector<std::string> meshes = listDir(kModelDir / "meshes");
  ASSERT_EQ(meshes.size(), 38u);
  for (const std::string& name : meshes) {
    SCOPED_TRACE(name);
    const Stl stl = readStl(kModelDir / "meshes" / name);
    ASSERT_TRUE(stl.valid);
    EXPECT_NE(stl.header.compare(0, 5, "solid"), 0);
    const int n = static_cast<int>(stl.triangles.size());
    EXPECT_GE(n, 200);
    EXPECT_LE(n, 5000);
    // Weld vertices by their exact stored coordinates, then count directed edges.
    std::map<Vertex, int> index;
    std::map<std::pair<int, int>, int> edges;
    int degenerate = 0;
    for (const Triangle& t : stl.triangles) {
      int id[3];
      for (int v = 0; v < 3; ++v) {
        id[v] = index.emplace(t[v], static_cast<int>(index.size())).first->second;
      }
      if (id[0] == id[1] || id[1] == id[2] || id[2] == id[0]) ++degenerate;
      for (int e = 0; e < 3; ++e) ++edges[{id[e], id[(e + 1) % 3]}];
    }
    EXPECT_EQ(degenerate, 0);
    int bad = 0;
    for (const auto& [edge, count] : edges) {
      const auto reverse = edges.find({edge.second, edge.first});
      if (count != 1 || reverse == edges.end() || reverse->second != 1) ++bad;
    }
    EXPECT_EQ(bad, 0) << "edges not shared by exactly two oppositely oriented triangles";
    EXPECT_EQ(edges.size(), 3u * stl.triangles.size());
    EXPECT_GT(signedVolume(stl.triangles), 0.0);
  }
}

TEST(ModelGenerator, UrdfHasTheSpecifiedStructureAndZeroPosture) {
  const Urdf urdf = readUrdf(readFile(kUrdf));
  int revolute = 0;
  for (const auto& [name, j] : urdf.joints) {
    EXPECT_TRUE(j.type == "revolute" || j.type == "fixed") << name;
    EXPECT_EQ(j.rpy, "0 0 0") << name;
    if (j.type == "revolute") ++revolute;
  }
  EXPECT_EQ(revolute, 37);
  double total = 0.0;
  for (const auto& [name, l] : urdf.links) {
    total += l.mass;
    if (l.mass > 0.0) {
      EXPECT_EQ(l.mesh, "../meshes/" + name + ".stl");
      EXPECT_TRUE(fs::exists(kUrdf.parent_path() / l.mesh)) << l.mesh;
    } else {
      EXPECT_TRUE(l.mesh.empty()) << name;
    }
  }
  EXPECT_NEAR(total, 40.0, 1e-9);
  for (const char* frame :
       {"r_sole", "l_sole", "r_foot_ft_sensor", "l_foot_ft_sensor", "imu_link"}) {
    EXPECT_EQ(urdf.links.count(frame), 1u) << frame;
  }

  // Zero posture: every joint origin is a pure translation, so link frames are sums of offsets.
  std::map<std::string, const UrdfJoint*> parent_joint;
  for (const auto& [name, j] : urdf.joints) parent_joint[j.child] = &j;
  auto position = [&](std::string link) {
    std::array<double, 3> p{0, 0, 0};
    for (auto it = parent_joint.find(link); it != parent_joint.end();
         it = parent_joint.find(link)) {
      for (int k = 0; k < 3; ++k) p[k] += it->second->xyz[k];
      link = it->second->parent;
    }
    return p;
  };
  const double floor = position("r_sole")[2];
  EXPECT_NEAR(position("l_sole")[2], floor, 1e-12);
  EXPECT_NEAR(position("r_sole")[1], -0.08, 1e-12);
  EXPECT_NEAR(position("l_sole")[1], 0.08, 1e-12);
  auto zRange = [&](const std::string& link) {
    const Stl stl = readStl(kModelDir / "meshes" / (link + ".stl"));
    double lo = 1e9, hi = -1e9;
    for (const Triangle& t : stl.triangles) {
      for (const Vertex& v : t) {
        lo = std::min(lo, static_cast<double>(v[2]));
        hi = std::max(hi, static_cast<double>(v[2]));
      }
    }
    const double z = position(link)[2] - floor;
    return std::make_pair(z + lo, z + hi);
  };
  EXPECT_NEAR(zRange("head_link").second, 1.55, 1e-6);
  for (const char* side : {"r_", "l_"}) {
    const std::string s = side;
    EXPECT_NEAR(zRange(s + "foot_link").first, 0.0, 1e-6);
    EXPECT_NEAR(zRange(s + "toe_link").first, 0.002, 1e-6);
    const double sensor = position(s + "foot_ft_sensor")[2] - floor;
    EXPECT_GT(sensor, 0.01);
    EXPECT_LT(sensor, 0.06);
  }
}

}  // namespace
