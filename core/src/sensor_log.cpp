#include "proprio/core/sensor_log.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <map>
#include <ostream>
#include <sstream>

namespace proprio {

namespace {

const char* const kWrenchSuffix[6] = {"_fx", "_fy", "_fz", "_tx", "_ty", "_tz"};
const char* const kImuColumns[10] = {"imu_qw", "imu_qx", "imu_qy", "imu_qz", "imu_wx",
                                     "imu_wy", "imu_wz", "imu_ax", "imu_ay", "imu_az"};

void put(std::ostream& out, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  out << ',' << buf;
}

bool startsWith(const std::string& s, const std::string& p) {
  return s.size() > p.size() && s.compare(0, p.size(), p) == 0;
}

bool endsWith(const std::string& s, const std::string& p) {
  return s.size() > p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  for (auto& s : out) {
    const auto b = s.find_first_not_of(" \t");
    const auto e = s.find_last_not_of(" \t");
    s = b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  }
  return out;
}

}  // namespace

SensorLogWriter::SensorLogWriter(std::ostream& out, const SensorLayout& layout)
    : out_(out), layout_(layout) {
  out_ << "# proprio sensor log v1\n";
  for (const auto& fs : layout_.force_sensors)
    out_ << "# force_sensor " << fs.name << ' ' << fs.frame << '\n';
  out_ << "# imu_frame " << layout_.imu_frame << '\n';
  out_ << 't';
  for (const auto& j : layout_.joints) out_ << ",q_" << j << ",dq_" << j << ",tau_" << j;
  for (const auto& fs : layout_.force_sensors)
    for (const char* s : kWrenchSuffix) out_ << ',' << fs.name << s;
  for (const char* c : kImuColumns) out_ << ',' << c;
  out_ << '\n';
}

void SensorLogWriter::write(const SensorFrame& f) {
  const auto n = static_cast<Eigen::Index>(layout_.joints.size());
  if (f.q.size() != n || f.dq.size() != n || f.tau.size() != n ||
      f.wrenches.size() != layout_.force_sensors.size())
    throw std::invalid_argument("SensorLogWriter::write: expected " + std::to_string(n) +
                                " joints and " + std::to_string(layout_.force_sensors.size()) +
                                " force sensors, got " + std::to_string(f.q.size()) + " and " +
                                std::to_string(f.wrenches.size()));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", f.t);
  out_ << buf;
  for (Eigen::Index i = 0; i < n; ++i) {
    put(out_, f.q[i]);
    put(out_, f.dq[i]);
    put(out_, f.tau[i]);
  }
  for (const auto& w : f.wrenches) {
    for (int i = 0; i < 3; ++i) put(out_, w.f_S[i]);
    for (int i = 0; i < 3; ++i) put(out_, w.tau_S[i]);
  }
  const auto& q = f.imu.q_WI;
  put(out_, q.w());
  put(out_, q.x());
  put(out_, q.y());
  put(out_, q.z());
  for (int i = 0; i < 3; ++i) put(out_, f.imu.w_WI_I[i]);
  for (int i = 0; i < 3; ++i) put(out_, f.imu.a_I[i]);
  out_ << '\n';
}

void writeSensorLog(std::ostream& out, const SensorLayout& layout,
                    const std::vector<SensorFrame>& frames) {
  SensorLogWriter w(out, layout);
  for (const auto& f : frames) w.write(f);
}

void writeSensorLog(const std::string& path, const SensorLayout& layout,
                    const std::vector<SensorFrame>& frames) {
  std::ofstream out(path);
  if (!out) throw SensorLogError(path + ": cannot open the file for writing");
  writeSensorLog(out, layout, frames);
  out.flush();
  if (!out) throw SensorLogError(path + ": writing failed");
}

SensorLog readSensorLog(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SensorLogError(path + ": cannot open the file for reading");
  return readSensorLog(in, path);
}

SensorLog readSensorLog(std::istream& in, const std::string& source) {
  SensorLog log;
  std::map<std::string, std::string> sensor_frames;
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  int header_line = 0;
  const auto fail = [&](int ln, int col, const std::string& what) -> SensorLogError {
    return SensorLogError(source + ":" + std::to_string(ln) +
                          (col > 0 ? ":" + std::to_string(col) : std::string()) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line[0] == '#') {
      std::istringstream ss(line.substr(1));
      std::string key, a, b;
      ss >> key >> a >> b;
      if (key == "force_sensor" && !a.empty()) sensor_frames[a] = b.empty() ? a : b;
      if (key == "imu_frame") log.layout.imu_frame = a;
      continue;
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    header = split(line);
    header_line = line_no;
    break;
  }
  if (header.empty())
    throw fail(std::max(line_no, 1), 0,
               line_no == 0 ? "the log is empty (expected a header line of column names)"
                            : "no header line (expected column names)");

  // Classify columns.
  std::map<std::string, int> col;
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i].empty()) throw fail(header_line, static_cast<int>(i) + 1, "empty column name");
    if (!col.emplace(header[i], static_cast<int>(i)).second)
      throw fail(header_line, static_cast<int>(i) + 1, "duplicated column '" + header[i] + "'");
  }
  const auto find = [&](const std::string& name) {
    auto it = col.find(name);
    return it == col.end() ? -1 : it->second;
  };
  if (find("t") < 0) throw fail(header_line, 0, "missing column 't'");
  std::vector<bool> used(header.size(), false);
  used[find("t")] = true;
  for (size_t i = 0; i < header.size(); ++i) {
    const std::string& h = header[i];
    for (const char* prefix : {"q_", "dq_", "tau_"}) {
      if (!startsWith(h, prefix)) continue;
      const std::string j = h.substr(std::string(prefix).size());
      if (find("q_" + j) < 0 || find("dq_" + j) < 0 || find("tau_" + j) < 0) continue;
      bool known = false;
      for (const auto& k : log.layout.joints) known = known || k == j;
      if (!known) log.layout.joints.push_back(j);
      used[i] = true;
    }
  }
  for (const char* c : kImuColumns) {
    const int k = find(c);
    if (k < 0) throw fail(header_line, 0, std::string("missing column '") + c + "'");
    used[k] = true;
  }
  for (size_t i = 0; i < header.size(); ++i) {
    if (used[i] || !endsWith(header[i], "_fx")) continue;
    const std::string s = header[i].substr(0, header[i].size() - 3);
    for (const char* suffix : kWrenchSuffix) {
      const int k = find(s + suffix);
      if (k < 0)
        throw fail(header_line, 0,
                   "force/torque sensor '" + s + "' has no column '" + s + suffix + "'");
      used[k] = true;
    }
    auto it = sensor_frames.find(s);
    log.layout.force_sensors.push_back({s, it == sensor_frames.end() ? s : it->second});
  }
  for (size_t i = 0; i < header.size(); ++i) {
    if (used[i]) continue;
    const std::string& h = header[i];
    for (const char* prefix : {"q_", "dq_", "tau_"})
      if (startsWith(h, prefix))
        throw fail(header_line, static_cast<int>(i) + 1,
                   "joint column '" + h + "' needs all of q_, dq_ and tau_ for its joint");
    log.ignored_columns.push_back(h);
  }

  // Column index of every field of a frame.
  const size_t nj = log.layout.joints.size(), ns = log.layout.force_sensors.size();
  std::vector<int> cq(nj), cdq(nj), ctau(nj), cw(6 * ns), cimu(10);
  for (size_t j = 0; j < nj; ++j) {
    cq[j] = find("q_" + log.layout.joints[j]);
    cdq[j] = find("dq_" + log.layout.joints[j]);
    ctau[j] = find("tau_" + log.layout.joints[j]);
  }
  for (size_t s = 0; s < ns; ++s)
    for (int k = 0; k < 6; ++k)
      cw[6 * s + k] = find(log.layout.force_sensors[s].name + kWrenchSuffix[k]);
  for (int k = 0; k < 10; ++k) cimu[k] = find(kImuColumns[k]);
  const int ct = find("t");

  std::vector<double> v(header.size());
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    const std::vector<std::string> fields = split(line);
    int bad_column = 0;
    std::string what;
    for (size_t i = 0; i < fields.size() && i < header.size() && bad_column == 0; ++i) {
      const char* s = fields[i].c_str();
      char* end = nullptr;
      errno = 0;
      v[i] = std::strtod(s, &end);
      if (fields[i].empty() || *end != '\0') {
        bad_column = static_cast<int>(i) + 1;
        what = "column '" + header[i] + "': expected a number, got '" + fields[i] + "'";
      }
    }
    if (bad_column == 0 && fields.size() != header.size()) {
      bad_column = static_cast<int>(std::min(fields.size(), header.size())) + 1;
      what = "expected " + std::to_string(header.size()) + " fields, got " +
             std::to_string(fields.size());
    }
    if (bad_column > 0) {
      // The last line may be cut short (the logger stopped mid-write): keep what came before.
      std::string rest;
      bool last = true;
      while (last && std::getline(in, rest))
        last = rest.find_first_not_of(" \t\r") == std::string::npos;
      // Cut short: the last line, with nothing wrong before its last field.
      const bool cut =
          last && fields.size() <= header.size() && bad_column >= static_cast<int>(fields.size());
      if (!cut) throw fail(line_no, fields.size() != header.size() ? 0 : bad_column, what);
      log.truncated_line = line_no;
      log.truncated_column = bad_column;
      log.truncated_message =
          fail(line_no, bad_column, "last line cut short (" + what + "), not used").what();
      break;
    }
    SensorFrame f;
    f.resize(log.layout);
    f.t = v[ct];
    for (size_t j = 0; j < nj; ++j) {
      f.q[j] = v[cq[j]];
      f.dq[j] = v[cdq[j]];
      f.tau[j] = v[ctau[j]];
    }
    for (size_t s = 0; s < ns; ++s) {
      for (int k = 0; k < 3; ++k) f.wrenches[s].f_S[k] = v[cw[6 * s + k]];
      for (int k = 0; k < 3; ++k) f.wrenches[s].tau_S[k] = v[cw[6 * s + 3 + k]];
    }
    f.imu.q_WI = Eigen::Quaterniond(v[cimu[0]], v[cimu[1]], v[cimu[2]], v[cimu[3]]);
    for (int k = 0; k < 3; ++k) f.imu.w_WI_I[k] = v[cimu[4 + k]];
    for (int k = 0; k < 3; ++k) f.imu.a_I[k] = v[cimu[7 + k]];
    log.frames.push_back(std::move(f));
    log.lines.push_back(line_no);
  }
  return log;
}

}  // namespace proprio
