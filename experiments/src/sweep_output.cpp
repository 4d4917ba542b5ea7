// A sweep's output folder: results.csv, timing.csv, summary.md, summary.json, sweep.json and the
// figures; reading it back and merging shards (`proprio sweep-merge`).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "format.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/csv.h"
#include "proprio/experiments/plots.h"
#include "proprio/experiments/sweep.h"
#include "proprio/experiments/view.h"
#include "sweep_internal.h"

namespace proprio::detail {

namespace fs = std::filesystem;

const char* const kSweepResultsHeader =
    "trial,robot,mode,count,contact,posture,link,px,py,pz,fx,fy,fz,estimator,est_link,"
    "force_error,point_error,isolated,found,identifiable,cause,iterations,plant_tilt_deg,"
    "plant_lift_mm,plant_slip_mm,note\n";
const char* const kSweepTimingHeader = "trial,estimator,seconds\n";
constexpr size_t kResultsColumns = 26;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void field(std::string* line, double v) {
  *line += ',';
  if (std::isfinite(v)) appendNumber(line, v);
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

/// Nearest-rank percentile (p in [0, 1]) of a sorted vector; NaN when empty.
double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const size_t k = static_cast<size_t>(std::ceil(p * sorted.size()));
  return sorted[std::min(sorted.size() - 1, k == 0 ? 0 : k - 1)];
}

const std::vector<std::string>& failureCauses() {
  static const std::vector<std::string> causes{"not_detected",     "wrong_link",  "line_missed",
                                               "not_identifiable", "stance_lost", "error"};
  return causes;
}

/// The plant's truth against the stance-lost verdict (dynamic mode): the robot really moved on its
/// feet when over the hold its base tilted more than kPlantTiltBoundDeg from the run's start, or a
/// sole point lifted or slipped more than kPlantSoleBoundMm (issue 8's bound for a push the robot
/// holds).
constexpr double kPlantTiltBoundDeg = 2.0;
constexpr double kPlantSoleBoundMm = 2.0;

bool hasPlantTruth(const SweepRow& r) { return std::isfinite(r.plant_tilt_deg); }

bool plantMoved(const SweepRow& r) {
  return r.plant_tilt_deg > kPlantTiltBoundDeg || r.plant_lift_mm > kPlantSoleBoundMm ||
         r.plant_slip_mm > kPlantSoleBoundMm;
}

/// Per contact count and estimator.
struct Group {
  int contacts = 0, isolated = 0, found = 0;
  std::vector<double> force, point, time;
  std::map<std::string, int> causes;
  /// Rows with the plant's truth (dynamic); of those: stance lost while the plant moved, stance
  /// lost while it stood still (a false verdict), and the plant moved without a stance-lost row.
  int with_plant = 0, lost_moved = 0, lost_still = 0, moved_not_lost = 0;
};

struct Summary {
  std::map<std::pair<int, std::string>, Group> groups;
  int invalid_trials = 0;
  std::set<int> trials;
};

Summary summarize(const std::vector<SweepRow>& rows, const std::vector<SweepTiming>& timing) {
  Summary s;
  std::map<int, int> count_of;
  std::set<std::pair<int, std::string>> invalid;
  for (const auto& r : rows) {
    s.trials.insert(r.trial);
    if (r.cause == "invalid_trial") {
      invalid.insert({r.trial, ""});
      continue;
    }
    count_of[r.trial] = r.count;
    Group& g = s.groups[{r.count, r.estimator}];
    ++g.contacts;
    g.isolated += r.isolated;
    g.found += r.found;
    if (std::isfinite(r.force_error)) g.force.push_back(r.force_error);
    if (std::isfinite(r.point_error)) g.point.push_back(r.point_error);
    if (r.cause != "ok") ++g.causes[r.cause];
    if (hasPlantTruth(r)) {
      ++g.with_plant;
      const bool lost = r.cause == "stance_lost", moved = plantMoved(r);
      g.lost_moved += lost && moved;
      g.lost_still += lost && !moved;
      g.moved_not_lost += moved && !lost;
    }
  }
  s.invalid_trials = static_cast<int>(invalid.size());
  for (const auto& t : timing) {
    const auto it = count_of.find(t.trial);
    if (it == count_of.end()) continue;
    s.groups[{it->second, t.estimator}].time.push_back(t.seconds);
  }
  for (auto& [key, g] : s.groups) {
    std::sort(g.force.begin(), g.force.end());
    std::sort(g.point.begin(), g.point.end());
    std::sort(g.time.begin(), g.time.end());
  }
  return s;
}

std::string pct(int k, int n) {
  return n > 0 ? fixedCell(static_cast<double>(k) / n, 100.0, 1) : "-";
}

std::string summaryMarkdown(const SweepMeta& meta, const Summary& s,
                            const std::vector<std::string>& estimators) {
  std::ostringstream out;
  out << "# Sweep " << fs::path(meta.file).filename().string() << "\n\n";
  if (!meta.description.empty()) out << meta.description << "\n\n";
  out << "Robot `" << meta.robot_name << "`, " << meta.mode << " mode, " << s.trials.size()
      << " of " << meta.trials << " trials" << (meta.complete ? "" : " (PARTIAL)");
  if (s.invalid_trials) out << ", " << s.invalid_trials << " invalid (no valid draw)";
  out << ".\n\n";
  out << "| contacts | estimator | rows | isolated % | found % | force err N (median / p90) | "
         "point err mm (median / p90) | time ms (median / p99) | not detected | wrong link | "
         "line missed | not identifiable | stance lost | error |\n";
  out << "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  std::set<int> counts;
  for (const auto& [key, g] : s.groups) counts.insert(key.first);
  for (int c : counts)
    for (const auto& e : estimators) {
      const auto it = s.groups.find({c, e});
      if (it == s.groups.end()) continue;
      const Group& g = it->second;
      out << "| " << c << " | " << e << " | " << g.contacts << " | " << pct(g.isolated, g.contacts)
          << " | " << pct(g.found, g.contacts) << " | " << fixedCell(percentile(g.force, 0.5), 1, 2)
          << " / " << fixedCell(percentile(g.force, 0.9), 1, 2) << " | "
          << fixedCell(percentile(g.point, 0.5), 1e3, 1) << " / "
          << fixedCell(percentile(g.point, 0.9), 1e3, 1) << " | "
          << fixedCell(percentile(g.time, 0.5), 1e3, 3) << " / "
          << fixedCell(percentile(g.time, 0.99), 1e3, 3);
      for (const auto& cause : failureCauses()) {
        const auto k = g.causes.find(cause);
        out << " | " << (k == g.causes.end() ? 0 : k->second);
      }
      out << " |\n";
    }
  bool plant = false;
  for (const auto& [key, g] : s.groups) plant |= g.with_plant > 0;
  if (!plant) return out.str();
  out << "\nStance lost against the plant's truth: the robot really moved on its feet when over "
         "the "
         "hold its base tilted more than "
      << kPlantTiltBoundDeg << " deg or a sole point lifted or slipped more than "
      << kPlantSoleBoundMm
      << " mm (results.csv: plant_tilt_deg, plant_lift_mm, plant_slip_mm); a stance-lost verdict "
         "while it stood still is a false verdict.\n\n";
  out << "| contacts | estimator | rows | stance lost | plant moved | plant stood still (false "
         "verdict) | plant moved, no stance lost |\n";
  out << "|---:|---|---:|---:|---:|---:|---:|\n";
  for (int c : counts)
    for (const auto& e : estimators) {
      const auto it = s.groups.find({c, e});
      if (it == s.groups.end() || it->second.with_plant == 0) continue;
      const Group& g = it->second;
      out << "| " << c << " | " << e << " | " << g.with_plant << " | "
          << g.lost_moved + g.lost_still << " | " << g.lost_moved << " | " << g.lost_still << " | "
          << g.moved_not_lost << " |\n";
    }
  return out.str();
}

nlohmann::json orNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json summaryJson(const SweepMeta& meta, const Summary& s,
                           const std::vector<SweepRow>& rows) {
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& [key, g] : s.groups) {
    nlohmann::json failures = nlohmann::json::object();
    for (const auto& cause : failureCauses()) {
      const auto k = g.causes.find(cause);
      failures[cause] = k == g.causes.end() ? 0 : k->second;
    }
    groups.push_back(
        {{"contacts_per_trial", key.first},
         {"estimator", key.second},
         {"rows", g.contacts},
         {"isolation_rate", g.contacts ? static_cast<double>(g.isolated) / g.contacts : 0.0},
         {"found_rate", g.contacts ? static_cast<double>(g.found) / g.contacts : 0.0},
         {"force_error_N",
          {{"median", orNull(percentile(g.force, 0.5))},
           {"p90", orNull(percentile(g.force, 0.9))}}},
         {"point_error_m",
          {{"median", orNull(percentile(g.point, 0.5))},
           {"p90", orNull(percentile(g.point, 0.9))}}},
         {"time_s",
          {{"median", orNull(percentile(g.time, 0.5))}, {"p99", orNull(percentile(g.time, 0.99))}}},
         {"failures", failures}});
    if (g.with_plant > 0)
      groups.back()["stance_lost_vs_plant"] = {{"rows", g.with_plant},
                                               {"plant_moved", g.lost_moved},
                                               {"plant_still", g.lost_still},
                                               {"plant_moved_not_lost", g.moved_not_lost}};
  }
  // Isolation rate per true link and estimator (the isolability map's data).
  std::map<std::string, std::map<std::string, std::pair<int, int>>> links;
  for (const auto& r : rows) {
    if (r.cause == "invalid_trial") continue;
    auto& v = links[r.estimator][r.link];
    ++v.first;
    v.second += r.isolated;
  }
  nlohmann::json link_json = nlohmann::json::object();
  for (const auto& [e, m] : links)
    for (const auto& [l, v] : m)
      link_json[e][l] = {{"rows", v.first},
                         {"isolation_rate", static_cast<double>(v.second) / v.first}};
  return {{"sweep", fs::path(meta.file).filename().string()},
          {"robot", meta.robot_name},
          {"mode", meta.mode},
          {"trials", meta.trials},
          {"trials_done", s.trials.size()},
          {"complete", meta.complete},
          {"invalid_trials", s.invalid_trials},
          {"plant_bounds", {{"tilt_deg", kPlantTiltBoundDeg}, {"sole_mm", kPlantSoleBoundMm}}},
          {"groups", groups},
          {"links", link_json}};
}

nlohmann::json metaJson(const SweepMeta& m) {
  nlohmann::json packages = nlohmann::json::object();
  for (const auto& [k, v] : m.packages) packages[k] = v;
  nlohmann::json done = nlohmann::json::array();
  for (const auto& [a, b] : m.done) done.push_back({a, b});
  return {{"file", m.file},
          {"hash", m.hash},
          {"robot", m.robot_name},
          {"urdf", m.urdf},
          {"packages", packages},
          {"mode", m.mode},
          {"description", m.description},
          {"estimators", m.estimators},
          {"trials", m.trials},
          {"shard", {m.shard.index, m.shard.count}},
          {"first", m.first},
          {"last", m.last},
          {"done", done},
          {"complete", m.complete},
          {"force_min_N", m.force_min},
          {"force_max_N", m.force_max},
          {"wall_seconds", m.wall_seconds},
          {"cpu_seconds", m.cpu_seconds},
          {"jobs", m.jobs}};
}

}  // namespace

std::map<std::string, double> isolationRates(const std::vector<SweepRow>& rows,
                                             const std::string& estimator) {
  std::map<std::string, std::pair<int, int>> n;
  for (const auto& r : rows)
    if (r.cause != "invalid_trial" && r.estimator == estimator && !r.link.empty()) {
      ++n[r.link].second;
      n[r.link].first += r.isolated;
    }
  std::map<std::string, double> rate;
  for (const auto& [link, v] : n) rate[link] = static_cast<double>(v.first) / v.second;
  return rate;
}

std::string SweepRow::csvLine() const {
  std::string l = std::to_string(trial) + ',' + robot + ',' + mode + ',' + std::to_string(count) +
                  ',' + std::to_string(contact) + ',' + posture + ',' + link;
  for (int i = 0; i < 3; ++i) field(&l, link.empty() ? kNaN : p_L[i]);
  for (int i = 0; i < 3; ++i) field(&l, link.empty() ? kNaN : f_W[i]);
  l += ',' + estimator + ',' + est_link;
  field(&l, force_error);
  field(&l, point_error);
  l += isolated ? ",1" : ",0";
  l += found ? ",1" : ",0";
  l += identifiable ? ",1," : ",0,";
  l += cause + ',' + std::to_string(iterations);
  field(&l, plant_tilt_deg);
  field(&l, plant_lift_mm);
  field(&l, plant_slip_mm);
  l += ',' + note + '\n';
  return l;
}

std::string SweepTiming::csvLine() const {
  std::string l = std::to_string(trial) + ',' + estimator;
  field(&l, seconds);
  return l + '\n';
}

std::string hashText(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ULL;
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string writeSweepOutputs(const std::string& dir, const SweepMeta& meta,
                              const std::vector<SweepRow>& rows,
                              const std::vector<SweepTiming>& timing, const RobotModel& robot,
                              bool plots) {
  fs::create_directories(dir);
  std::string results = kSweepResultsHeader;
  for (const auto& r : rows) results += r.csvLine();
  std::string times = kSweepTimingHeader;
  for (const auto& t : timing) times += t.csvLine();
  const Summary s = summarize(rows, timing);
  const std::string md = summaryMarkdown(meta, s, meta.estimators);
  writeText(fs::path(dir) / "results.csv", results);
  writeText(fs::path(dir) / "timing.csv", times);
  writeText(fs::path(dir) / "summary.md", md);
  writeText(fs::path(dir) / "summary.json", summaryJson(meta, s, rows).dump(2) + "\n");
  writeText(fs::path(dir) / "sweep.json", metaJson(meta).dump(2) + "\n");
  if (plots) {
    writeText(fs::path(dir) / "point_error_cdf.svg", pointErrorCdfSvg(rows, meta.estimators));
    writeText(fs::path(dir) / "success_by_count.svg", successByCountSvg(rows, meta.estimators));
    writeText(fs::path(dir) / "success_by_force.svg",
              successByForceSvg(rows, meta.estimators, meta.force_min, meta.force_max));
    for (const auto& e : meta.estimators) {
      writeText(fs::path(dir) / ("isolability_" + e + ".svg"), isolabilitySvg(robot, rows, e));
      // The same map in 3-D (view.html's page). Without three.js the sweep's results stand; the
      // page is left out with a note.
      IsolabilityMapData map;
      map.title = "Isolability map (" + e + ")";
      map.rate = isolationRates(rows, e);
      map.table = md;
      try {
        writeIsolabilityMap((fs::path(dir) / ("isolability_" + e + ".html")).string(), robot, map);
      } catch (const std::runtime_error& ex) {
        std::cerr << "proprio sweep: isolability_" << e << ".html not written: " << ex.what()
                  << "\n";
      }
    }
  }
  return md;
}

void readSweepOutputs(const std::string& dir, SweepMeta* meta, std::vector<SweepRow>* rows,
                      std::vector<SweepTiming>* timing) {
  const fs::path d(dir);
  const fs::path meta_path = d / "sweep.json";
  std::ifstream in(meta_path);
  if (!in) throw SweepError(meta_path.string() + ": cannot read (is " + dir + " a sweep folder?)");
  nlohmann::json j;
  try {
    in >> j;
    meta->file = j.at("file");
    meta->hash = j.at("hash");
    meta->robot_name = j.at("robot");
    meta->urdf = j.at("urdf");
    for (const auto& [k, v] : j.at("packages").items()) meta->packages.emplace_back(k, v);
    meta->mode = j.at("mode");
    meta->description = j.at("description");
    meta->estimators = j.at("estimators").get<std::vector<std::string>>();
    meta->trials = j.at("trials");
    meta->shard = {j.at("shard")[0], j.at("shard")[1]};
    meta->first = j.at("first");
    meta->last = j.at("last");
    for (const auto& r : j.at("done")) meta->done.emplace_back(r[0], r[1]);
    meta->complete = j.at("complete");
    meta->force_min = j.at("force_min_N");
    meta->force_max = j.at("force_max_N");
    meta->wall_seconds = j.at("wall_seconds");
    meta->cpu_seconds = j.at("cpu_seconds");
    meta->jobs = j.at("jobs");
  } catch (const nlohmann::json::exception& e) {
    throw SweepError(meta_path.string() + ": not a sweep record: " + e.what());
  }
  const auto table = [&](const char* name) {
    try {
      return readCsv((d / name).string());
    } catch (const std::exception& e) {
      throw SweepError(e.what());
    }
  };
  const CsvTable results = table("results.csv");
  const auto num = [](const std::string& s) { return s.empty() ? kNaN : std::stod(s); };
  for (size_t i = 0; i < results.rows.size(); ++i) {
    const auto& f = results.rows[i];
    if (f.size() != kResultsColumns)
      throw SweepError((d / "results.csv").string() + ": row " + std::to_string(i + 2) + " has " +
                       std::to_string(f.size()) + " fields, expected " +
                       std::to_string(kResultsColumns));
    SweepRow r;
    try {
      r.trial = std::stoi(f[0]);
      r.robot = f[1];
      r.mode = f[2];
      r.count = std::stoi(f[3]);
      r.contact = std::stoi(f[4]);
      r.posture = f[5];
      r.link = f[6];
      for (int k = 0; k < 3; ++k) r.p_L[k] = num(f[7 + k]), r.f_W[k] = num(f[10 + k]);
      r.estimator = f[13];
      r.est_link = f[14];
      r.force_error = num(f[15]);
      r.point_error = num(f[16]);
      r.isolated = f[17] == "1";
      r.found = f[18] == "1";
      r.identifiable = f[19] == "1";
      r.cause = f[20];
      r.iterations = std::stoi(f[21]);
      r.plant_tilt_deg = num(f[22]);
      r.plant_lift_mm = num(f[23]);
      r.plant_slip_mm = num(f[24]);
      r.note = f[25];
    } catch (const std::exception&) {
      throw SweepError((d / "results.csv").string() + ": row " + std::to_string(i + 2) +
                       ": a number field does not read as a number");
    }
    rows->push_back(r);
  }
  const CsvTable times = table("timing.csv");
  for (size_t i = 0; i < times.rows.size(); ++i) {
    const auto& f = times.rows[i];
    if (f.size() != 3) throw SweepError((d / "timing.csv").string() + ": bad row");
    timing->push_back({std::stoi(f[0]), f[1], num(f[2])});
  }
}

}  // namespace proprio::detail

namespace proprio {

SweepResult mergeSweeps(const std::vector<std::string>& dirs, const std::string& out_dir,
                        bool plots, std::ostream* summary_stream) {
  if (dirs.empty()) throw SweepError("sweep-merge: no shard folders given");
  if (out_dir.empty()) throw SweepError("sweep-merge: no output folder given (--out)");
  detail::SweepMeta merged;
  std::vector<detail::SweepRow> rows;
  std::vector<detail::SweepTiming> timing;
  std::map<int, std::string> owner;  // trial -> folder
  for (size_t i = 0; i < dirs.size(); ++i) {
    detail::SweepMeta meta;
    std::vector<detail::SweepRow> r;
    std::vector<detail::SweepTiming> t;
    detail::readSweepOutputs(dirs[i], &meta, &r, &t);
    if (i == 0) {
      merged = meta;
      merged.done.clear();
      merged.wall_seconds = merged.cpu_seconds = 0.0;
    } else if (meta.hash != merged.hash) {
      throw SweepError("sweep-merge: " + dirs[i] + " comes from a different sweep (" + meta.file +
                       ", hash " + meta.hash + ") than " + dirs[0] + " (" + merged.file +
                       ", hash " + merged.hash + ")");
    }
    for (const auto& [a, b] : meta.done)
      for (int k = a; k < b; ++k) {
        const auto [it, fresh] = owner.emplace(k, dirs[i]);
        if (!fresh)
          throw SweepError("sweep-merge: trial " + std::to_string(k) + " is in both " + it->second +
                           " and " + dirs[i]);
      }
    merged.wall_seconds += meta.wall_seconds;
    merged.cpu_seconds += meta.cpu_seconds;
    rows.insert(rows.end(), r.begin(), r.end());
    timing.insert(timing.end(), t.begin(), t.end());
  }
  std::stable_sort(
      rows.begin(), rows.end(),
      [](const detail::SweepRow& a, const detail::SweepRow& b) { return a.trial < b.trial; });
  std::stable_sort(
      timing.begin(), timing.end(),
      [](const detail::SweepTiming& a, const detail::SweepTiming& b) { return a.trial < b.trial; });
  for (const auto& [k, dir] : owner) {
    if (!merged.done.empty() && merged.done.back().second == k) {
      ++merged.done.back().second;
    } else {
      merged.done.emplace_back(k, k + 1);
    }
  }
  merged.shard = {0, 1};
  merged.first = 0;
  merged.last = merged.trials;
  merged.complete = static_cast<int>(owner.size()) == merged.trials;
  LoadOptions load;
  for (const auto& [k, v] : merged.packages) load.packages[k] = v;
  const RobotModel robot = loadUrdf(merged.urdf, load);
  SweepResult result;
  result.trials_planned = merged.trials;
  result.trials_done = static_cast<int>(owner.size());
  result.complete = merged.complete;
  result.wall_seconds = merged.wall_seconds;
  result.cpu_seconds = merged.cpu_seconds;
  result.trials_per_second = merged.cpu_seconds > 0 ? result.trials_done / merged.cpu_seconds : 0.0;
  result.summary = detail::writeSweepOutputs(out_dir, merged, rows, timing, robot, plots);
  std::ostream& out = summary_stream ? *summary_stream : std::cout;
  out << result.summary << "\n"
      << (merged.complete ? "" : "PARTIAL: ") << result.trials_done << " of " << merged.trials
      << " trials merged from " << dirs.size() << " folder(s) into " << out_dir << "\n"
      << std::flush;
  return result;
}

}  // namespace proprio
