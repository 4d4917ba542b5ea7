// proprio_model_generator: writes the project's own HRP-4-class humanoid.
//
//   proprio_model_generator OUTDIR
//
// writes OUTDIR/urdf/proprio_humanoid.urdf and OUTDIR/meshes/<link>.stl. Every link with mass
// gets a closed, outward-facing link cover built analytically (superellipsoids, tapered rounded
// cylinders, flat-bottomed rounded boxes) and mass properties computed from that cover as a
// uniform-density solid scaled to the link mass. The output is a pure function of this file:
// no timestamps, fixed formatting, fixed iteration order.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
constexpr double kPi = 3.14159265358979323846;
constexpr double kTotalMass = 40.0;

// ------------------------------------------------------------------------------------------------
// Meshes

struct Mesh {
  /// Stored as the STL stores them (float), so that the mass properties and the normals are those
  /// of the file's own vertices. (A Vec3 of values cast to float is not enough: gcc 12's SLP
  /// vectorizer at -O2 dropped that round trip, and the output then depended on the optimisation
  /// level.)
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<int, 3>> triangles;
};

/// A rounded, optionally tapered, superelliptic cylinder along the local w axis:
/// - a straight section from w0 to w1 whose cross-section (superellipse with half-widths a along
///   u and b along v, exponent pc) interpolates linearly from (a0, b0) to (a1, b1);
/// - a dome of height h0 below w0 and h1 above w1 with superelliptic profile (exponent pe);
///   a height of 0 gives a flat cap.
/// w0 == w1 with h0 == h1 gives a superellipsoid. (u, v, w) map to link axes by `rotation`
/// (a proper rotation) and are offset by `center`.
struct Shape {
  double w0 = 0.0, w1 = 0.0;
  double a0 = 0.0, b0 = 0.0, a1 = 0.0, b1 = 0.0;
  double h0 = 0.0, h1 = 0.0;
  double pc = 2.0, pe = 2.0;
  int around = 32;  ///< vertices per ring
  int dome = 8;     ///< ring intervals per dome (pole included)
  int mid = 4;      ///< ring intervals along the straight section
  Mat3 rotation = Mat3::Identity();
  Vec3 center = Vec3::Zero();
};

double signedPow(double x, double e) { return std::copysign(std::pow(std::fabs(x), e), x); }

/// (cos, sin) of 2 pi i / n for n a multiple of 4, exactly mirror-symmetric about both axes.
std::pair<double, double> unitCircle(int i, int n) {
  const int quarter = n / 4;
  const int r = i % quarter;
  const double t = 2.0 * kPi * r / n;
  const double c = r == 0 ? 1.0 : std::cos(t), s = r == 0 ? 0.0 : std::sin(t);
  switch (i / quarter) {
    case 0:
      return {c, s};
    case 1:
      return {-s, c};
    case 2:
      return {-c, -s};
    default:
      return {s, -c};
  }
}

/// (u, v, w) = (x, y, z).
Mat3 alongZ() { return Mat3::Identity(); }
/// (u, v, w) = (z, x, y).
Mat3 alongY() {
  Mat3 r;
  r.col(0) = Vec3::UnitZ();
  r.col(1) = Vec3::UnitX();
  r.col(2) = Vec3::UnitY();
  return r;
}
/// (u, v, w) = (y, z, x).
Mat3 alongX() {
  Mat3 r;
  r.col(0) = Vec3::UnitY();
  r.col(1) = Vec3::UnitZ();
  r.col(2) = Vec3::UnitX();
  return r;
}

Mesh build(const Shape& s) {
  struct Ring {
    double w, a, b;
  };
  std::vector<Ring> rings;
  const double ee = 2.0 / s.pe;
  if (s.h0 > 0.0) {
    for (int j = s.dome - 1; j >= 1; --j) {
      const double t = 0.5 * kPi * j / s.dome;
      const double f = std::pow(std::cos(t), ee);
      rings.push_back({s.w0 - s.h0 * std::pow(std::sin(t), ee), s.a0 * f, s.b0 * f});
    }
  }
  rings.push_back({s.w0, s.a0, s.b0});
  if (s.w1 > s.w0) {
    for (int i = 1; i <= s.mid; ++i) {
      const double l = static_cast<double>(i) / s.mid;
      rings.push_back(
          {s.w0 + l * (s.w1 - s.w0), s.a0 + l * (s.a1 - s.a0), s.b0 + l * (s.b1 - s.b0)});
    }
  }
  if (s.h1 > 0.0) {
    for (int j = 1; j <= s.dome - 1; ++j) {
      const double t = 0.5 * kPi * j / s.dome;
      const double f = std::pow(std::cos(t), ee);
      rings.push_back({s.w1 + s.h1 * std::pow(std::sin(t), ee), s.a1 * f, s.b1 * f});
    }
  }

  Mesh m;
  auto add = [&](double u, double v, double w) {
    const Vec3 p = s.center + s.rotation * Vec3(u, v, w);
    m.vertices.push_back(p.cast<float>());
    return static_cast<int>(m.vertices.size()) - 1;
  };
  const double ec = 2.0 / s.pc;
  const int n = s.around;
  if (n % 4 != 0) throw std::runtime_error("ring vertex count must be a multiple of 4");
  const int bottom = add(0.0, 0.0, s.w0 - s.h0);
  std::vector<int> first;
  for (const Ring& r : rings) {
    first.push_back(static_cast<int>(m.vertices.size()));
    for (int i = 0; i < n; ++i) {
      const auto [c, sn] = unitCircle(i, n);
      add(r.a * signedPow(c, ec), r.b * signedPow(sn, ec), r.w);
    }
  }
  const int top = add(0.0, 0.0, s.w1 + s.h1);
  for (int i = 0; i < n; ++i) {
    const int i1 = (i + 1) % n;
    m.triangles.push_back({bottom, first.front() + i1, first.front() + i});
    for (std::size_t k = 0; k + 1 < first.size(); ++k) {
      const int lo = first[k], up = first[k + 1];
      m.triangles.push_back({lo + i, lo + i1, up + i1});
      m.triangles.push_back({lo + i, up + i1, up + i});
    }
    m.triangles.push_back({top, first.back() + i, first.back() + i1});
  }
  return m;
}

/// A superellipsoid with semi-axes (ax, ay, az) along the link axes.
Shape superellipsoid(const Vec3& center, double ax, double ay, double az, double pc, double pe) {
  Shape s;
  s.center = center;
  s.a0 = s.a1 = ax;
  s.b0 = s.b1 = ay;
  s.h0 = s.h1 = az;
  s.pc = pc;
  s.pe = pe;
  s.around = 40;
  s.dome = 12;
  return s;
}

/// A round-edged cylinder along `rotation`'s w axis, from w0 to w1 plus end roundings of
/// height `edge`, with half-widths a (along u) and b (along v).
Shape housing(const Mat3& rotation, const Vec3& center, double w0, double w1, double a, double b,
              double edge) {
  Shape s;
  s.rotation = rotation;
  s.center = center;
  s.w0 = w0;
  s.w1 = w1;
  s.a0 = s.a1 = a;
  s.b0 = s.b1 = b;
  s.h0 = s.h1 = edge;
  s.pe = 4.0;
  s.around = 32;
  s.dome = 5;
  s.mid = 2;
  return s;
}

/// A limb segment along z: elliptic sections (a0, b0) at z = w0 and (a1, b1) at z = w1 > w0,
/// closed by domes of height h0 and h1.
Shape limb(double w0, double a0, double b0, double h0, double w1, double a1, double b1, double h1) {
  Shape s;
  s.w0 = w0;
  s.w1 = w1;
  s.a0 = a0;
  s.b0 = b0;
  s.a1 = a1;
  s.b1 = b1;
  s.h0 = h0;
  s.h1 = h1;
  s.around = 32;
  s.dome = 8;
  s.mid = 8;
  return s;
}

// ------------------------------------------------------------------------------------------------
// Mass properties of a closed mesh as a uniform solid (divergence theorem; D. Eberly, "Polyhedral
// Mass Properties (Revisited)").

struct MassProperties {
  double volume = 0.0;
  Vec3 com = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();  ///< about the COM, per unit density
};

MassProperties massProperties(const Mesh& m) {
  double in[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  auto sub = [](double w0, double w1, double w2, double& f1, double& f2, double& f3, double& g0,
                double& g1, double& g2) {
    const double t0 = w0 + w1;
    f1 = t0 + w2;
    const double t1 = w0 * w0;
    const double t2 = t1 + w1 * t0;
    f2 = t2 + w2 * f1;
    f3 = w0 * t1 + w1 * t2 + w2 * f2;
    g0 = f2 + w0 * (f1 + w0);
    g1 = f2 + w1 * (f1 + w1);
    g2 = f2 + w2 * (f1 + w2);
  };
  for (const auto& t : m.triangles) {
    const Vec3 p0 = m.vertices[t[0]].cast<double>();
    const Vec3 p1 = m.vertices[t[1]].cast<double>();
    const Vec3 p2 = m.vertices[t[2]].cast<double>();
    const Vec3 d = (p1 - p0).cross(p2 - p0);
    double f1x, f2x, f3x, g0x, g1x, g2x, f1y, f2y, f3y, g0y, g1y, g2y, f1z, f2z, f3z, g0z, g1z, g2z;
    sub(p0.x(), p1.x(), p2.x(), f1x, f2x, f3x, g0x, g1x, g2x);
    sub(p0.y(), p1.y(), p2.y(), f1y, f2y, f3y, g0y, g1y, g2y);
    sub(p0.z(), p1.z(), p2.z(), f1z, f2z, f3z, g0z, g1z, g2z);
    in[0] += d.x() * f1x;
    in[1] += d.x() * f2x;
    in[2] += d.y() * f2y;
    in[3] += d.z() * f2z;
    in[4] += d.x() * f3x;
    in[5] += d.y() * f3y;
    in[6] += d.z() * f3z;
    in[7] += d.x() * (p0.y() * g0x + p1.y() * g1x + p2.y() * g2x);
    in[8] += d.y() * (p0.z() * g0y + p1.z() * g1y + p2.z() * g2y);
    in[9] += d.z() * (p0.x() * g0z + p1.x() * g1z + p2.x() * g2z);
  }
  const double mult[10] = {1.0 / 6,  1.0 / 24, 1.0 / 24,  1.0 / 24,  1.0 / 60,
                           1.0 / 60, 1.0 / 60, 1.0 / 120, 1.0 / 120, 1.0 / 120};
  for (int i = 0; i < 10; ++i) in[i] *= mult[i];
  MassProperties mp;
  mp.volume = in[0];
  if (!(mp.volume > 0.0)) throw std::runtime_error("mesh with non-positive volume");
  const Vec3 c(in[1] / in[0], in[2] / in[0], in[3] / in[0]);
  mp.com = c;
  const double v = in[0];
  Mat3& I = mp.inertia;
  I(0, 0) = in[5] + in[6] - v * (c.y() * c.y() + c.z() * c.z());
  I(1, 1) = in[4] + in[6] - v * (c.z() * c.z() + c.x() * c.x());
  I(2, 2) = in[4] + in[5] - v * (c.x() * c.x() + c.y() * c.y());
  I(0, 1) = I(1, 0) = -(in[7] - v * c.x() * c.y());
  I(1, 2) = I(2, 1) = -(in[8] - v * c.y() * c.z());
  I(0, 2) = I(2, 0) = -(in[9] - v * c.z() * c.x());
  return mp;
}

// ------------------------------------------------------------------------------------------------
// Output

/// The shortest of %.15g, %.16g, %.17g that reads back to the same double; "-0" becomes "0".
std::string num(double x) {
  if (x == 0.0) return "0";
  char buf[64];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

std::string vec(const Vec3& v) { return num(v.x()) + " " + num(v.y()) + " " + num(v.z()); }

void putU32(std::string& out, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((x >> (8 * i)) & 0xffu));
}

void putF32(std::string& out, float f) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &f, sizeof(bits));
  putU32(out, bits);
}

/// Binary STL, little-endian, with an 80-byte header that does not start with "solid".
std::string stl(const std::string& link, const Mesh& m) {
  std::string out;
  std::string header = "proprio_humanoid link cover " + link + " (proprio_model_generator)";
  header.resize(80, ' ');
  out += header;
  putU32(out, static_cast<std::uint32_t>(m.triangles.size()));
  for (const auto& t : m.triangles) {
    const Vec3 p0 = m.vertices[t[0]].cast<double>();
    const Vec3 p1 = m.vertices[t[1]].cast<double>();
    const Vec3 p2 = m.vertices[t[2]].cast<double>();
    const Vec3 normal = (p1 - p0).cross(p2 - p0).normalized();
    for (int k = 0; k < 3; ++k) putF32(out, static_cast<float>(normal[k]));
    for (const Vec3* p : {&p0, &p1, &p2}) {
      for (int k = 0; k < 3; ++k) putF32(out, static_cast<float>((*p)[k]));
    }
    out.push_back('\0');
    out.push_back('\0');
  }
  return out;
}

void writeFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

// ------------------------------------------------------------------------------------------------
// The robot

struct Link {
  std::string name;
  double mass = 0.0;  ///< 0 for a massless frame (no mesh)
  Shape shape;
};

struct Joint {
  std::string name;
  std::string type;  ///< "revolute" or "fixed"
  std::string parent, child;
  Vec3 origin = Vec3::Zero();
  Vec3 axis = Vec3::UnitZ();
  double lower = 0.0, upper = 0.0, effort = 0.0, velocity = 0.0;
};

struct Robot {
  std::vector<Link> links;
  std::vector<Joint> joints;

  void root(const std::string& name, double mass, const Shape& shape) {
    links.push_back({name, mass, shape});
  }
  void revolute(const std::string& name, const std::string& parent, const std::string& child,
                const Vec3& origin, const Vec3& axis, double lower, double upper, double effort,
                double velocity, double mass, const Shape& shape) {
    links.push_back({child, mass, shape});
    joints.push_back(
        {name, "revolute", parent, child, origin, axis, lower, upper, effort, velocity});
  }
  void frame(const std::string& name, const std::string& parent, const Vec3& origin) {
    links.push_back({name, 0.0, Shape()});
    joints.push_back({name + "_joint", "fixed", parent, name, origin, Vec3::UnitZ()});
  }
};

// Zero posture, world heights (soles at z = 0): ankle 0.08, knee 0.38, hip 0.68, hip yaw 0.74,
// waist (base_link) 0.80, chest yaw 0.88, chest pitch/roll 0.93, shoulders 1.24, neck yaw 1.30,
// neck pitch 1.36, top of the head 1.55.
constexpr double kHipY = 0.08;
constexpr double kShoulderY = 0.185;

void addArm(Robot& r, double s) {
  const std::string p = s > 0 ? "l_" : "r_";
  const Vec3 ex = Vec3::UnitX(), ey = Vec3::UnitY(), ez = Vec3::UnitZ();
  // Shoulder-roll limits are mirrored: the large (abduction) range is on the outer side.
  const double out = 2.8, in = 0.3;

  r.revolute(p + "shoulder_pitch", "torso_link", p + "shoulder_pitch_link",
             Vec3(0, s * kShoulderY, 0.31), ey, -3.0, 1.0, 45, 6, 0.35,
             housing(alongY(), Vec3::Zero(), s > 0 ? -0.075 : 0.05, s > 0 ? -0.05 : 0.075, 0.042,
                     0.042, 0.01));
  r.revolute(p + "shoulder_roll", p + "shoulder_pitch_link", p + "shoulder_roll_link", Vec3::Zero(),
             ex, s > 0 ? -in : -out, s > 0 ? out : in, 40, 6, 0.35,
             housing(alongX(), Vec3::Zero(), -0.035, 0.035, 0.036, 0.042, 0.012));
  r.revolute(p + "shoulder_yaw", p + "shoulder_roll_link", p + "shoulder_yaw_link",
             Vec3(0, 0, -0.05), ez, -2.0, 2.0, 25, 7, 1.1,
             limb(-0.17, 0.036, 0.034, 0.034, -0.025, 0.042, 0.038, 0.04));
  r.revolute(p + "elbow", p + "shoulder_yaw_link", p + "elbow_link", Vec3(0, 0, -0.19), ey, -2.4,
             0.0, 30, 7, 0.8, limb(-0.10, 0.032, 0.030, 0.03, 0.0, 0.036, 0.034, 0.035));
  r.revolute(p + "wrist_yaw", p + "elbow_link", p + "forearm_link", Vec3(0, 0, -0.12), ez, -2.0,
             2.0, 10, 8, 0.45, limb(-0.085, 0.027, 0.025, 0.025, -0.01, 0.031, 0.029, 0.028));
  r.revolute(p + "wrist_pitch", p + "forearm_link", p + "wrist_pitch_link", Vec3(0, 0, -0.10), ey,
             -1.2, 1.2, 8, 8, 0.15, [] {
               Shape w = superellipsoid(Vec3::Zero(), 0.028, 0.026, 0.026, 2.5, 2.5);
               w.around = 24;
               w.dome = 6;
               return w;
             }());
  r.revolute(p + "wrist_roll", p + "wrist_pitch_link", p + "hand_link", Vec3::Zero(), ex, -0.8, 0.8,
             8, 8, 0.42, [] {
               Shape h = superellipsoid(Vec3(0, 0, -0.055), 0.04, 0.017, 0.045, 4.0, 4.0);
               h.around = 32;
               h.dome = 8;
               return h;
             }());
  // The palm faces the body (+y for the right hand, -y for the left): the finger curls towards
  // it about +-x and the thumb, on the front edge, swings across it about +-z. Positive closes.
  r.revolute(p + "thumb", p + "hand_link", p + "thumb_link", Vec3(0.038, 0, -0.03),
             Vec3(0, 0, s > 0 ? -1 : 1), 0.0, 1.2, 2, 4, 0.08, [] {
               Shape t = limb(0.008, 0.012, 0.013, 0.012, 0.045, 0.012, 0.013, 0.012);
               t.rotation =
                   Eigen::AngleAxisd(kPi * 150.0 / 180.0, Vec3::UnitY()).toRotationMatrix();
               t.dome = 6;
               t.mid = 3;
               t.around = 24;
               return t;
             }());
  r.revolute(p + "finger", p + "hand_link", p + "finger_link", Vec3(0, 0, -0.10),
             Vec3(s > 0 ? -1 : 1, 0, 0), 0.0, 1.5, 3, 4, 0.15, [] {
               Shape f = superellipsoid(Vec3(0, 0, -0.033), 0.036, 0.012, 0.035, 4.0, 3.0);
               f.around = 32;
               f.dome = 8;
               return f;
             }());
}

void addLeg(Robot& r, double s) {
  const std::string p = s > 0 ? "l_" : "r_";
  const Vec3 ex = Vec3::UnitX(), ey = Vec3::UnitY(), ez = Vec3::UnitZ();
  // Hip-roll and hip-yaw limits are mirrored: the larger range is outward (abduction, toe-out).
  const double out = 0.8, in = 0.4;

  r.revolute(p + "hip_yaw", "base_link", p + "hip_yaw_link", Vec3(0, s * kHipY, -0.06), ez,
             s > 0 ? -0.6 : -0.8, s > 0 ? 0.8 : 0.6, 40, 6, 0.45,
             housing(alongZ(), Vec3::Zero(), -0.025, 0.0, 0.042, 0.042, 0.01));
  r.revolute(p + "hip_roll", p + "hip_yaw_link", p + "hip_roll_link", Vec3(0, 0, -0.06), ex,
             s > 0 ? -in : -out, s > 0 ? out : in, 80, 6, 0.6,
             housing(alongX(), Vec3::Zero(), -0.05, 0.05, 0.04, 0.04, 0.012));
  r.revolute(p + "hip_pitch", p + "hip_roll_link", p + "thigh_link", Vec3::Zero(), ey, -2.0, 0.6,
             100, 6, 3.3, limb(-0.27, 0.048, 0.045, 0.045, -0.04, 0.062, 0.056, 0.06));
  r.revolute(p + "knee", p + "thigh_link", p + "shin_link", Vec3(0, 0, -0.30), ey, 0.0, 2.4, 120, 6,
             2.1, limb(-0.25, 0.036, 0.034, 0.032, -0.03, 0.048, 0.045, 0.045));
  r.revolute(p + "ankle_pitch", p + "shin_link", p + "ankle_pitch_link", Vec3(0, 0, -0.30), ey,
             -1.0, 0.7, 80, 6, 0.4,
             housing(alongY(), Vec3::Zero(), -0.03, 0.03, 0.034, 0.034, 0.01));
  // The sole: 0.23 m x 0.10 m rounded rectangle (15 % of the robot's height long, as HRP-4's), flat
  // at z = -0.08 (the floor in the zero posture), from 0.11 m behind to 0.12 m in front of the
  // ankle.
  Shape foot;
  foot.center = Vec3(0.005, 0, 0);
  foot.w0 = -0.08;
  foot.w1 = -0.045;
  foot.a0 = foot.a1 = 0.115;
  foot.b0 = foot.b1 = 0.05;
  foot.h0 = 0.0;
  foot.h1 = 0.018;
  foot.pc = 6.0;
  foot.pe = 4.0;
  foot.around = 64;
  foot.dome = 6;
  foot.mid = 4;
  r.revolute(p + "ankle_roll", p + "ankle_pitch_link", p + "foot_link", Vec3::Zero(), ex, -0.6, 0.6,
             50, 6, 1.2, foot);
  // The toe: flat bottom 2 mm above the sole plane, so that standing only the foot touches.
  Shape toe;
  toe.center = Vec3(0.028, 0, 0);
  toe.w0 = -0.018;
  toe.w1 = -0.005;
  toe.a0 = toe.a1 = 0.025;
  toe.b0 = toe.b1 = 0.048;
  toe.h0 = 0.0;
  toe.h1 = 0.012;
  toe.pc = 4.0;
  toe.pe = 4.0;
  toe.around = 40;
  toe.dome = 5;
  toe.mid = 2;
  r.revolute(p + "toe", p + "foot_link", p + "toe_link", Vec3(0.12, 0, -0.06), ey, -1.0, 0.3, 10, 8,
             0.2, toe);
  r.frame(p + "sole", p + "foot_link", Vec3(0.005, 0, -0.08));
  r.frame(p + "foot_ft_sensor", p + "foot_link", Vec3(0, 0, -0.045));
}

Robot makeRobot() {
  Robot r;
  const Vec3 ex = Vec3::UnitX(), ey = Vec3::UnitY(), ez = Vec3::UnitZ();
  {
    Shape pelvis = superellipsoid(Vec3(0, 0, -0.005), 0.085, 0.125, 0.07, 3.0, 3.0);
    r.root("base_link", 5.0, pelvis);
  }
  r.frame("imu_link", "base_link", Vec3::Zero());
  r.revolute("chest_yaw", "base_link", "chest_yaw_link", Vec3(0, 0, 0.08), ez, -0.8, 0.8, 40, 6,
             0.3, housing(alongZ(), Vec3::Zero(), -0.015, 0.02, 0.06, 0.06, 0.01));
  r.revolute("chest_pitch", "chest_yaw_link", "chest_pitch_link", Vec3(0, 0, 0.05), ey, -0.3, 0.8,
             80, 6, 0.4, housing(alongY(), Vec3::Zero(), -0.065, 0.065, 0.04, 0.04, 0.01));
  {
    Shape torso = limb(0.13, 0.085, 0.105, 0.10, 0.26, 0.10, 0.12, 0.12);
    torso.center = Vec3(-0.005, 0, 0);
    torso.pc = 3.0;
    torso.pe = 2.5;
    torso.around = 48;
    torso.dome = 10;
    torso.mid = 6;
    r.revolute("chest_roll", "chest_pitch_link", "torso_link", Vec3::Zero(), ex, -0.4, 0.4, 60, 6,
               8.1, torso);
  }
  r.revolute("neck_yaw", "torso_link", "neck_yaw_link", Vec3(0, 0, 0.37), ez, -1.2, 1.2, 10, 6,
             0.15, housing(alongZ(), Vec3::Zero(), -0.02, 0.04, 0.035, 0.035, 0.01));
  r.revolute("neck_pitch", "neck_yaw_link", "head_link", Vec3(0, 0, 0.06), ey, -0.6, 0.8, 10, 6,
             1.85, superellipsoid(Vec3(0.01, 0, 0.085), 0.095, 0.08, 0.105, 2.2, 2.2));
  addArm(r, -1.0);
  addArm(r, 1.0);
  addLeg(r, -1.0);
  addLeg(r, 1.0);
  return r;
}

void writeInertia(std::string& u, double mass, const MassProperties& mp) {
  // Scale the unit-density tensor to the link mass; drop round-off (the covers' vertices are
  // stored as floats) below 1e-9 of the largest moment and 1e-9 m: mirror-symmetric covers have
  // zero products of inertia and centres of mass on their symmetry planes.
  Mat3 I = mp.inertia * (mass / mp.volume);
  const double scale = I.diagonal().maxCoeff();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (i != j && std::fabs(I(i, j)) < 1e-9 * scale) I(i, j) = 0.0;
    }
  }
  Vec3 c = mp.com;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(c[i]) < 1e-9) c[i] = 0.0;
  }
  u += "    <inertial>\n";
  u += "      <origin xyz=\"" + vec(c) + "\" rpy=\"0 0 0\"/>\n";
  u += "      <mass value=\"" + num(mass) + "\"/>\n";
  u += "      <inertia ixx=\"" + num(I(0, 0)) + "\" ixy=\"" + num(I(0, 1)) + "\" ixz=\"" +
       num(I(0, 2)) + "\" iyy=\"" + num(I(1, 1)) + "\" iyz=\"" + num(I(1, 2)) + "\" izz=\"" +
       num(I(2, 2)) + "\"/>\n";
  u += "    </inertial>\n";
}

void generate(const std::filesystem::path& outdir) {
  const Robot robot = makeRobot();
  double total = 0.0;
  for (const Link& l : robot.links) total += l.mass;
  if (std::fabs(total - kTotalMass) > 1e-9) throw std::runtime_error("total mass is not 40 kg");

  std::filesystem::create_directories(outdir / "urdf");
  std::filesystem::create_directories(outdir / "meshes");

  std::string u;
  u += "<?xml version=\"1.0\"?>\n";
  u += "<!-- proprio_humanoid: the project's HRP-4-class humanoid (37 DoF, 1.55 m, 40 kg).\n";
  u += "     Generated by proprio_model_generator (models/generator); do not edit by hand. -->\n";
  u += "<robot name=\"proprio_humanoid\">\n";
  u += "  <material name=\"proprio_grey\">\n";
  u += "    <color rgba=\"0.7 0.72 0.75 1\"/>\n";
  u += "  </material>\n";
  for (const Link& l : robot.links) {
    if (l.mass == 0.0) {
      u += "  <link name=\"" + l.name + "\"/>\n";
      continue;
    }
    const Mesh mesh = build(l.shape);
    writeFile(outdir / "meshes" / (l.name + ".stl"), stl(l.name, mesh));
    u += "  <link name=\"" + l.name + "\">\n";
    writeInertia(u, l.mass, massProperties(mesh));
    const std::string geometry =
        "      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry>\n        <mesh "
        "filename=\"../meshes/" +
        l.name + ".stl\"/>\n      </geometry>\n";
    u += "    <visual>\n" + geometry + "      <material name=\"proprio_grey\"/>\n    </visual>\n";
    u += "    <collision>\n" + geometry + "    </collision>\n";
    u += "  </link>\n";
  }
  for (const Joint& j : robot.joints) {
    u += "  <joint name=\"" + j.name + "\" type=\"" + j.type + "\">\n";
    u += "    <parent link=\"" + j.parent + "\"/>\n";
    u += "    <child link=\"" + j.child + "\"/>\n";
    u += "    <origin xyz=\"" + vec(j.origin) + "\" rpy=\"0 0 0\"/>\n";
    if (j.type == "revolute") {
      u += "    <axis xyz=\"" + vec(j.axis) + "\"/>\n";
      u += "    <limit lower=\"" + num(j.lower) + "\" upper=\"" + num(j.upper) + "\" effort=\"" +
           num(j.effort) + "\" velocity=\"" + num(j.velocity) + "\"/>\n";
      u += "    <dynamics damping=\"0\" friction=\"0\"/>\n";
    }
    u += "  </joint>\n";
  }
  u += "</robot>\n";
  writeFile(outdir / "urdf" / "proprio_humanoid.urdf", u);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: proprio_model_generator OUTDIR\n";
    return 2;
  }
  try {
    generate(argv[1]);
  } catch (const std::exception& e) {
    std::cerr << "proprio_model_generator: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
