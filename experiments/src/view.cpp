#include "proprio/experiments/view.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace proprio {

namespace fs = std::filesystem;

namespace {

// The page template (experiments/src/view_page.html, embedded at build time).
const char kPage[] =
#include "view_page.inc"
    ;

const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#9467bd", "#8c564b",
                          "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};
const char* kTruthColour = "#2ca02c";

std::string base64(const void* data, size_t bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((bytes + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes; i += 3) {
    const uint32_t v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    out += table[v >> 18];
    out += table[(v >> 12) & 63];
    out += table[(v >> 6) & 63];
    out += table[v & 63];
  }
  if (i < bytes) {
    uint32_t v = p[i] << 16;
    if (i + 1 < bytes) v |= p[i + 1] << 8;
    out += table[v >> 18];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

template <class T>
std::string base64(const std::vector<T>& v) {
  return base64(v.data(), v.size() * sizeof(T));
}

std::string readWhole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Text placed inside a <script> element: "</" could close it.
std::string scriptSafe(std::string s) {
  for (size_t p = s.find("</"); p != std::string::npos; p = s.find("</", p + 3))
    s.replace(p, 2, "<\\/");
  return s;
}

bool validColour(const std::string& c) {
  if (c.size() != 7 || c[0] != '#') return false;
  for (size_t i = 1; i < 7; ++i)
    if (!std::isxdigit(static_cast<unsigned char>(c[i]))) return false;
  return true;
}

void push3(std::vector<float>* v, const Eigen::Vector3d& p) {
  for (int i = 0; i < 3; ++i) v->push_back(static_cast<float>(p[i]));
}

/// The meshes of the bodies (decimated when above the budget) as JSON, and their triangle count.
nlohmann::json bodiesJson(const RobotModel& robot, const ViewOptions& options, int* triangles) {
  nlohmann::json bodies = nlohmann::json::array();
  *triangles = 0;
  for (const Body& b : robot.bodies) {
    const TriangleMesh mesh = b.mesh_B.numTriangles() > options.max_triangles_per_body
                                  ? decimateMesh(b.mesh_B, options.max_triangles_per_body)
                                  : b.mesh_B;
    std::vector<float> v;
    v.reserve(3 * mesh.vertices.size());
    for (const auto& p : mesh.vertices) push3(&v, p);
    std::vector<uint32_t> idx;
    idx.reserve(3 * mesh.triangles.size());
    for (const auto& t : mesh.triangles)
      for (int i = 0; i < 3; ++i) idx.push_back(static_cast<uint32_t>(t[i]));
    *triangles += mesh.numTriangles();
    bodies.push_back({{"name", b.name}, {"v", base64(v)}, {"i", base64(idx)}});
  }
  return bodies;
}

/// The page: the template with three.js, OrbitControls and the data put in.
std::string assemble(const nlohmann::json& data, const std::string& three_dir) {
  const std::string three = readWhole(fs::path(three_dir) / "three.min.js");
  const std::string orbit =
      readWhole(fs::path(three_dir) / "examples/js/controls/OrbitControls.js");
  const std::string page = kPage;
  const std::pair<const char*, std::string> parts[] = {
      {"/*PROPRIO_THREE*/", scriptSafe(three)},
      {"/*PROPRIO_ORBIT*/", scriptSafe(orbit)},
      {"/*PROPRIO_DATA*/", scriptSafe(data.dump())}};
  std::string out;
  out.reserve(page.size() + three.size() + orbit.size() + 1024);
  size_t from = 0;
  for (const auto& [marker, text] : parts) {
    const size_t at = page.find(marker, from);
    if (at == std::string::npos)
      throw std::logic_error(std::string("view page template lacks ") + marker);
    out.append(page, from, at - from);
    out += text;
    from = at + std::strlen(marker);
  }
  out.append(page, from, std::string::npos);
  return out;
}

void checkBody(const RobotModel& robot, int body, const std::string& where) {
  if (body < -1 || body >= static_cast<int>(robot.bodies.size()))
    throw std::invalid_argument(where + ": body index " + std::to_string(body) +
                                " is not a body of robot '" + robot.name + "' (0.." +
                                std::to_string(robot.bodies.size() - 1) + ", or -1)");
}

/// Appends one contact record: frame, body, flags (1 line, 2 point), f_W, p_WL, d_W, p_WC.
void pushContact(std::vector<float>* rec, int frame, const ViewContact& c) {
  rec->push_back(static_cast<float>(frame));
  rec->push_back(static_cast<float>(c.body));
  rec->push_back(static_cast<float>((c.has_line ? 1 : 0) | (c.has_point ? 2 : 0)));
  push3(rec, c.f_W);
  push3(rec, c.p_WL);
  push3(rec, c.d_W);
  push3(rec, c.p_WC);
}

/// The samples of the |f| panel: all of them, or the largest value of each bucket of a long run.
std::vector<size_t> seriesBuckets(size_t n, size_t max_points) {
  std::vector<size_t> begin;
  const size_t step = n > max_points ? (n + max_points - 1) / max_points : 1;
  for (size_t k = 0; k < n; k += step) begin.push_back(k);
  begin.push_back(n);
  return begin;
}

std::vector<float> seriesOf(const std::vector<size_t>& buckets,
                            const std::function<double(size_t)>& value) {
  std::vector<float> out;
  for (size_t b = 0; b + 1 < buckets.size(); ++b) {
    double v = 0.0;
    for (size_t k = buckets[b]; k < buckets[b + 1]; ++k) v = std::max(v, value(k));
    out.push_back(static_cast<float>(v));
  }
  return out;
}

}  // namespace

ViewSample viewSample(const Estimate& e) {
  ViewSample s;
  s.contact = e.status == EstimateStatus::kContact;
  s.status = toString(e.status);
  std::replace(s.status.begin(), s.status.end(), '_', ' ');  // in words: "no contact"
  s.f_W = e.f_W;
  if (!e.detected) return s;
  ViewContact c;
  c.body = e.body;
  c.f_W = e.f_W;
  c.has_line = e.line_determined;
  c.p_WL = e.p_WL;
  c.d_W = e.d_W;
  c.has_point = e.point_found;
  c.p_WC = e.p_WC;
  s.contacts.push_back(c);
  return s;
}

ViewSample viewSample(const mc::MultiEstimate& m) {
  ViewSample s;
  s.contact = m.detected && m.count > 0 && m.status == mc::MultiStatus::kSolved;
  s.status = mc::toString(m.status);
  std::replace(s.status.begin(), s.status.end(), '_', ' ');
  for (int i = 0; i < m.count; ++i) {
    const mc::ContactEstimate& c = m.contacts[i];
    ViewContact v;
    v.body = c.body;
    v.f_W = c.f_W;
    v.has_point = c.identifiable;
    v.p_WC = c.p_WC;
    if (c.identifiable && c.f_W.norm() > 0.0) {
      v.has_line = true;
      v.p_WL = c.p_WC;
      v.d_W = c.f_W.normalized();
    }
    s.f_W += c.f_W;
    s.contacts.push_back(v);
  }
  return s;
}

std::vector<ViewContact> viewTruth(const TruthFrame& truth) {
  std::vector<ViewContact> out;
  for (const auto& c : truth.contacts) {
    ViewContact v;
    v.body = c.body;
    v.f_W = c.f_W;
    v.has_point = true;
    v.p_WC = c.p_WC;
    out.push_back(v);
  }
  return out;
}

std::string findThreeJs(const std::string& three_dir) {
  std::vector<std::string> candidates;
  if (!three_dir.empty()) {
    candidates.push_back(three_dir);
  } else {
    const char* env = std::getenv("PROPRIO_THREE_DIR");
    candidates.push_back(env && *env ? env : "/usr/share/javascript/three");
  }
  std::string looked;
  for (const auto& dir : candidates) {
    const fs::path three = fs::path(dir) / "three.min.js";
    const fs::path orbit = fs::path(dir) / "examples/js/controls/OrbitControls.js";
    if (fs::is_regular_file(three) && fs::is_regular_file(orbit)) return dir;
    looked += (looked.empty() ? "" : ", ") + three.string() + " and " + orbit.string();
  }
  throw std::runtime_error(
      "view.html needs three.js: not found (looked for " + looked +
      "); install Debian's libjs-three (scripts/setup.sh does), set PROPRIO_THREE_DIR, or pass "
      "--no-view");
}

std::string viewHtml(const RobotModel& robot, const ViewData& d, const ViewOptions& options,
                     ViewStats* stats) {
  const std::string three_dir = findThreeJs(options.three_dir);
  const size_t n = d.t.size();
  if (d.q.size() != n || d.X_WB.size() != n)
    throw std::invalid_argument("view: " + std::to_string(n) + " times but " +
                                std::to_string(d.q.size()) + " postures and " +
                                std::to_string(d.X_WB.size()) + " base poses");
  if (!d.truth.empty() && d.truth.size() != n)
    throw std::invalid_argument("view: " + std::to_string(n) + " times but truth for " +
                                std::to_string(d.truth.size()) + " samples");
  if (d.kind != "run" && d.kind != "replay")
    throw std::invalid_argument("view: kind '" + d.kind + "', expected 'run' or 'replay'");
  if (!(options.max_fps > 0.0))
    throw std::invalid_argument("view: max_fps must be positive, got " +
                                std::to_string(options.max_fps));
  for (size_t k = 0; k < n; ++k) {
    if (d.q[k].size() != robot.dof())
      throw std::invalid_argument("view: posture " + std::to_string(k) + " has " +
                                  std::to_string(d.q[k].size()) + " coordinates, robot '" +
                                  robot.name + "' has " + std::to_string(robot.dof()));
    if (k > 0 && !(d.t[k] > d.t[k - 1]))
      throw std::invalid_argument("view: time does not increase at sample " + std::to_string(k) +
                                  " (" + std::to_string(d.t[k - 1]) + " then " +
                                  std::to_string(d.t[k]) + " s)");
  }
  for (size_t i = 0; i < d.tracks.size(); ++i) {
    const ViewTrack& tr = d.tracks[i];
    if (tr.samples.size() != n)
      throw std::invalid_argument("view: track '" + tr.name + "' has " +
                                  std::to_string(tr.samples.size()) + " samples, expected " +
                                  std::to_string(n));
    if (!tr.colour.empty() && !validColour(tr.colour))
      throw std::invalid_argument("view: track '" + tr.name + "' colour '" + tr.colour +
                                  "', expected #rrggbb");
  }

  // Frames: the first sample, then each one at least 1/max_fps after the last frame.
  std::vector<size_t> frames;
  for (size_t k = 0; k < n; ++k)
    if (frames.empty() || d.t[k] - d.t[frames.back()] >= 1.0 / options.max_fps - 1e-9)
      frames.push_back(k);
  const int nb = static_cast<int>(robot.bodies.size());
  std::vector<float> frame_t, pose;
  frame_t.reserve(frames.size());
  pose.reserve(frames.size() * nb * 7);
  for (size_t k : frames) {
    frame_t.push_back(static_cast<float>(d.t[k]));
    const std::vector<Eigen::Isometry3d> X_BBi = robot.bodyPosesInRoot(d.q[k]);
    for (int b = 0; b < nb; ++b) {
      const Eigen::Isometry3d X_WBi = d.X_WB[k] * X_BBi[b];
      push3(&pose, X_WBi.translation());
      const Eigen::Quaterniond quat(X_WBi.rotation());
      for (double c : {quat.x(), quat.y(), quat.z(), quat.w()})
        pose.push_back(static_cast<float>(c));
    }
  }

  const std::vector<size_t> buckets = seriesBuckets(n, 6000);
  std::vector<float> series_t;
  for (size_t b = 0; b + 1 < buckets.size(); ++b)
    series_t.push_back(static_cast<float>(d.t[buckets[b]]));

  nlohmann::json data;
  data["kind"] = d.kind;
  data["title"] = d.title;
  data["robot"] = robot.name;
  int triangles = 0;
  data["bodies"] = bodiesJson(robot, options, &triangles);
  data["frames"] = {{"n", frames.size()}, {"t", base64(frame_t)}, {"pose", base64(pose)}};
  data["series_t"] = base64(series_t);
  if (!d.truth.empty()) {
    std::vector<float> rec;
    for (size_t f = 0; f < frames.size(); ++f)
      for (const auto& c : d.truth[frames[f]]) {
        checkBody(robot, c.body, "view: truth at t = " + std::to_string(d.t[frames[f]]));
        pushContact(&rec, static_cast<int>(f), c);
      }
    const auto total = [&](size_t k) {
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      for (const auto& c : d.truth[k]) f += c.f_W;
      return f.norm();
    };
    data["truth"] = {{"name", "true"},
                     {"colour", kTruthColour},
                     {"contacts", base64(rec)},
                     {"series", base64(seriesOf(buckets, total))}};
  }
  nlohmann::json tracks = nlohmann::json::array();
  for (size_t i = 0; i < d.tracks.size(); ++i) {
    const ViewTrack& tr = d.tracks[i];
    std::vector<std::string> statuses;
    std::vector<bool> status_contact;
    std::vector<uint16_t> status_of_frame;
    std::vector<float> rec;
    for (size_t f = 0; f < frames.size(); ++f) {
      const ViewSample& s = tr.samples[frames[f]];
      size_t idx = 0;
      while (idx < statuses.size() &&
             (statuses[idx] != s.status || status_contact[idx] != s.contact))
        ++idx;
      if (idx == statuses.size()) {
        if (idx >= 65535)
          throw std::invalid_argument("view: track '" + tr.name + "' has too many statuses");
        statuses.push_back(s.status);
        status_contact.push_back(s.contact);
      }
      status_of_frame.push_back(static_cast<uint16_t>(idx));
      for (const auto& c : s.contacts) {
        checkBody(robot, c.body,
                  "view: track '" + tr.name + "' at t = " + std::to_string(d.t[frames[f]]));
        pushContact(&rec, static_cast<int>(f), c);
      }
    }
    nlohmann::json status_json = nlohmann::json::array();
    for (size_t s = 0; s < statuses.size(); ++s)
      status_json.push_back(
          {{"text", statuses[s]}, {"contact", static_cast<bool>(status_contact[s])}});
    tracks.push_back(
        {{"name", tr.name},
         {"colour",
          tr.colour.empty() ? kPalette[i % (sizeof(kPalette) / sizeof(*kPalette))] : tr.colour},
         {"threshold", tr.threshold},
         {"statuses", status_json},
         {"status", base64(status_of_frame)},
         {"contacts", base64(rec)},
         {"series",
          base64(seriesOf(buckets, [&](size_t k) { return tr.samples[k].f_W.norm(); }))}});
  }
  data["tracks"] = tracks;
  std::string html = assemble(data, three_dir);
  if (stats) {
    stats->bytes = html.size();
    stats->frames = static_cast<int>(frames.size());
    stats->triangles = triangles;
  }
  return html;
}

ViewStats writeView(const std::string& path, const RobotModel& robot, const ViewData& data,
                    const ViewOptions& options) {
  ViewStats stats;
  const std::string html = viewHtml(robot, data, options, &stats);
  std::ofstream out(path, std::ios::binary);
  out << html;
  if (!out) throw std::runtime_error("cannot write " + path);
  return stats;
}

std::string isolabilityMapHtml(const RobotModel& robot, const IsolabilityMapData& d,
                               const ViewOptions& options) {
  const std::string three_dir = findThreeJs(options.three_dir);
  const Eigen::VectorXd q = d.q.size() == 0 ? Eigen::VectorXd::Zero(robot.dof()) : d.q;
  if (q.size() != robot.dof())
    throw std::invalid_argument("isolability map: posture has " + std::to_string(q.size()) +
                                " coordinates, robot '" + robot.name + "' has " +
                                std::to_string(robot.dof()));
  std::vector<double> rate(robot.bodies.size(), -1.0);
  for (const auto& [name, r] : d.rate) {
    const int b = robot.bodyIndex(name);
    if (!(r >= 0.0 && r <= 1.0))
      throw std::invalid_argument("isolability map: link '" + name + "' has rate " +
                                  std::to_string(r) + ", expected a value in [0, 1]");
    rate[b] = r;
  }
  std::vector<float> pose;
  const std::vector<Eigen::Isometry3d> X_BBi = robot.bodyPosesInRoot(q);
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const Eigen::Isometry3d X_WBi = d.X_WB * X_BBi[b];
    push3(&pose, X_WBi.translation());
    const Eigen::Quaterniond quat(X_WBi.rotation());
    for (double c : {quat.x(), quat.y(), quat.z(), quat.w()}) pose.push_back(static_cast<float>(c));
  }
  nlohmann::json data;
  data["kind"] = "map";
  data["title"] = d.title;
  data["robot"] = robot.name;
  int triangles = 0;
  data["bodies"] = bodiesJson(robot, options, &triangles);
  data["frames"] = {{"n", 1}, {"t", base64(std::vector<float>{0.0f})}, {"pose", base64(pose)}};
  data["rate"] = rate;
  data["table"] = d.table;
  data["table_is_html"] = d.table_is_html;
  data["tracks"] = nlohmann::json::array();
  return assemble(data, three_dir);
}

ViewStats writeIsolabilityMap(const std::string& path, const RobotModel& robot,
                              const IsolabilityMapData& data, const ViewOptions& options) {
  const std::string html = isolabilityMapHtml(robot, data, options);
  std::ofstream out(path, std::ios::binary);
  out << html;
  if (!out) throw std::runtime_error("cannot write " + path);
  ViewStats stats;
  stats.bytes = html.size();
  stats.frames = 1;
  return stats;
}

TriangleMesh decimateMesh(const TriangleMesh& mesh, int max_triangles) {
  if (max_triangles < 4)
    throw std::invalid_argument("decimateMesh: max_triangles " + std::to_string(max_triangles) +
                                ", expected at least 4");
  if (mesh.numTriangles() <= max_triangles) return mesh;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : mesh.vertices) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double diag = (hi - lo).norm();
  // A cell of size h over a surface of area A leaves about 2 A / h^2 triangles; start a little
  // finer than that guess and grow until the budget holds.
  double area = 0.0;
  for (const auto& t : mesh.triangles)
    area += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                      .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                      .norm();
  double h = std::max(diag * 1e-6, 0.8 * std::sqrt(2.0 * area / max_triangles));
  for (int iter = 0; iter < 60; ++iter, h *= 1.15) {
    struct Cell {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int count = 0;
      int index = -1;
    };
    std::unordered_map<int64_t, Cell> cells;
    std::vector<int64_t> key_of(mesh.vertices.size());
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      const Eigen::Vector3d c = ((mesh.vertices[i] - lo) / h).array().floor();
      const int64_t key =
          (static_cast<int64_t>(c.x()) * 2097152 + static_cast<int64_t>(c.y())) * 2097152 +
          static_cast<int64_t>(c.z());
      key_of[i] = key;
      Cell& cell = cells[key];
      if (cell.index < 0) cell.index = static_cast<int>(cells.size()) - 1;
      cell.sum += mesh.vertices[i];
      ++cell.count;
    }
    // Cells are numbered in the order of their first vertex, so the output is deterministic.
    TriangleMesh out;
    out.vertices.resize(cells.size());
    for (const auto& [key, cell] : cells) out.vertices[cell.index] = cell.sum / cell.count;
    std::vector<Eigen::Vector3i> tris;
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3i m(cells[key_of[t[0]]].index, cells[key_of[t[1]]].index,
                              cells[key_of[t[2]]].index);
      if (m[0] == m[1] || m[1] == m[2] || m[0] == m[2]) continue;
      tris.push_back(m);
    }
    // Drop duplicates (the same three vertices in the same rotation-normalized order).
    for (auto& t : tris) {
      int r = 0;
      if (t[1] < t[r]) r = 1;
      if (t[2] < t[r]) r = 2;
      t = Eigen::Vector3i(t[r], t[(r + 1) % 3], t[(r + 2) % 3]);
    }
    std::sort(tris.begin(), tris.end(), [](const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
      return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
    });
    tris.erase(std::unique(tris.begin(), tris.end()), tris.end());
    if (static_cast<int>(tris.size()) > max_triangles) continue;
    // Keep only the vertices still used.
    std::vector<int> remap(out.vertices.size(), -1);
    TriangleMesh compact;
    for (auto& t : tris) {
      for (int i = 0; i < 3; ++i) {
        if (remap[t[i]] < 0) {
          remap[t[i]] = static_cast<int>(compact.vertices.size());
          compact.vertices.push_back(out.vertices[t[i]]);
        }
        t[i] = remap[t[i]];
      }
      compact.triangles.push_back(t);
    }
    return compact;
  }
  throw std::runtime_error("decimateMesh: could not reach " + std::to_string(max_triangles) +
                           " triangles from " + std::to_string(mesh.numTriangles()));
}

}  // namespace proprio
