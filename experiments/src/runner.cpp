#include "proprio/experiments/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "metrics_json.h"
#include "proprio/core/model_error.h"
#include "proprio/core/plant.h"
#include "proprio/core/sensor_log.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/csv.h"
#include "proprio/experiments/plots.h"

namespace proprio {

namespace fs = std::filesystem;

namespace {

const char* kEstimatesHeader =
    "t,detected,fx,fy,fz,link,point_found,px,py,pz,lx,ly,lz,status,line_determined,point_method,"
    "miss_distance\n";
const char* kTruthHeader = "t,contact,link,fx,fy,fz,lx,ly,lz,px,py,pz\n";

void appendVector(std::string* line, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    *line += ',';
    appendNumber(line, v[i]);
  }
}

std::string estimateLine(const RobotModel& robot, const Estimate& e) {
  std::string line;
  appendNumber(&line, e.t);
  line += e.detected ? ",1" : ",0";
  appendVector(&line, e.f_W);
  line += ',';
  if (e.body >= 0) line += robot.bodies[e.body].name;
  line += e.point_found ? ",1" : ",0";
  if (e.point_found) {
    appendVector(&line, e.p_WC);
    appendVector(&line, e.p_BC);
  } else {
    line += ",,,,,,";
  }
  line += ',';
  line += toString(e.status);
  line += e.line_determined ? ",1," : ",0,";
  line += toString(e.point_method);
  line += ',';
  if (e.line_determined && !e.point_found) appendNumber(&line, e.miss_distance);
  line += '\n';
  return line;
}

std::ofstream openOutput(const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path.string());
  return out;
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out = openOutput(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

const char* name(ObserverConfig::Residual v) {
  return v == ObserverConfig::Residual::kMomentum ? "momentum" : "acceleration";
}
const char* name(ObserverConfig::Isolation v) {
  return v == ObserverConfig::Isolation::kRobust ? "robust" : "paper";
}
const char* name(ObserverConfig::Rows v) {
  return v == ObserverConfig::Rows::kAll ? "all" : "chain";
}
const char* name(ObserverConfig::Surface v) {
  return v == ObserverConfig::Surface::kHull      ? "hull"
         : v == ObserverConfig::Surface::kSubtree ? "subtree"
                                                  : "mesh";
}
const char* name(ObserverConfig::Selection v) {
  return v == ObserverConfig::Selection::kPush      ? "push"
         : v == ObserverConfig::Selection::kNearest ? "nearest"
                                                    : "pull";
}

nlohmann::json configJson(const ObserverConfig& c, double threshold) {
  return {{"residual", name(c.residual)},
          {"isolation", name(c.isolation)},
          {"rows", name(c.rows)},
          {"surface", name(c.surface)},
          {"selection", name(c.selection)},
          {"threshold_N", threshold},
          {"release_ratio", c.release_ratio},
          {"debounce", c.debounce},
          {"rate_Hz", c.rate},
          {"filter_cutoff_Hz", c.filter_cutoff},
          {"filter_damping", c.filter_damping},
          {"delay_matching", c.delay_matching},
          {"momentum_gain", c.momentum_gain},
          {"joint_threshold_Nm", c.joint_threshold},
          {"joint_thresholds_Nm", c.joint_thresholds},
          {"joint_friction_Nm", c.joint_friction},
          {"friction_margin", c.friction_margin}};
}

/// The progress line on stderr, rewritten at most every 0.2 s of wall time.
class Progress {
 public:
  Progress(bool enabled, std::string what) : enabled_(enabled), what_(std::move(what)) {}
  void update(int k, int n, double t, const Estimate* e, const RobotModel& robot) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (k + 1 < n && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double wall = std::chrono::duration<double>(now - begin_).count();
    char buf[200];
    std::snprintf(buf, sizeof(buf), "\r%s: t %7.2f s  sample %d/%d  %3.0f%%  %5.1fx real time  %s",
                  what_.c_str(), t, k + 1, n, 100.0 * (k + 1) / n, wall > 0 ? t / wall : 0.0,
                  e && e->detected
                      ? ("contact " + (e->body >= 0 ? robot.bodies[e->body].name : "?")).c_str()
                      : "no contact");
    std::string line = buf;
    if (line.size() < width_) line += std::string(width_ - line.size(), ' ');
    width_ = std::max(width_, line.size());
    std::cerr << line << (k + 1 == n ? "\n" : "") << std::flush;
  }

 private:
  bool enabled_;
  std::string what_;
  size_t width_ = 0;
  std::chrono::steady_clock::time_point begin_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_{};
};

/// One observer variant during a run.
struct Variant {
  std::string name;
  ObserverConfig config;
  std::unique_ptr<Observer> observer;
  std::string file;
  std::ofstream csv;
  std::vector<Estimate> estimates;
  std::vector<Eigen::Isometry3d> X_WB;  // the observer's base pose per sample
};

/// The observers and outputs shared by run and replay.
class Session {
 public:
  Session(const RobotModel& robot, const RobotModel& observer_model, const SensorLayout& layout,
          const std::vector<ScenarioVariant>& variants, double rate, const RunOptions& options)
      : robot_(robot), options_(options), rate_(rate) {
    for (const auto& v : variants) {
      auto var = std::make_unique<Variant>();
      var->name = v.name;
      var->config = toObserverConfig(v.observer, rate);
      var->observer = std::make_unique<Observer>(observer_model, layout, var->config);
      var->file = v.name.empty() ? "estimates.csv" : "estimates_" + v.name + ".csv";
      variants_.push_back(std::move(var));
    }
  }

  /// Creates the folder and opens the per-sample outputs (after all set-up succeeded).
  void open(bool with_truth) {
    if (options_.out_dir.empty()) throw std::invalid_argument("no output folder given (--out)");
    fs::create_directories(options_.out_dir);
    for (auto& v : variants_) {
      v->csv = openOutput(dir() / v->file);
      v->csv << kEstimatesHeader;
    }
    if (with_truth) {
      truth_csv_ = openOutput(dir() / "truth.csv");
      truth_csv_ << kTruthHeader;
    }
  }

  fs::path dir() const { return fs::path(options_.out_dir); }

  const Estimate* process(const SensorFrame& frame, const TruthFrame* truth) {
    q_.push_back(frame.q);
    const Estimate* first = nullptr;
    for (auto& v : variants_) {
      const Estimate& e = v->observer->update(frame);
      v->csv << estimateLine(robot_, e);
      Estimate copy = e;
      copy.residual.resize(0);
      v->estimates.push_back(std::move(copy));
      v->X_WB.push_back(v->observer->basePose());
      if (!first) first = &v->estimates.back();
    }
    if (truth) {
      truth_.push_back(*truth);
      std::string line;
      for (const auto& c : truth->contacts) {
        appendNumber(&line, truth->t);
        line += ',' + std::to_string(c.contact) + ',' + robot_.bodies[c.body].name;
        appendVector(&line, c.f_W);
        appendVector(&line, c.p_BC);
        appendVector(&line, c.p_WC);
        line += '\n';
      }
      truth_csv_ << line;
    }
    return first;
  }

  RunResult finish(const std::string& source, const std::vector<std::string>& contact_names,
                   const std::vector<std::string>& contact_links, const std::string& kind) {
    RunResult result;
    result.out_dir = options_.out_dir;
    result.source = source;
    result.rate = rate_;
    result.contact_names = contact_names;
    for (auto& v : variants_) {
      v->csv.close();
      if (!v->csv) throw std::runtime_error("cannot write " + (dir() / v->file).string());
    }
    if (truth_csv_.is_open()) {
      truth_csv_.close();
      if (!truth_csv_) throw std::runtime_error("cannot write " + (dir() / "truth.csv").string());
    }
    nlohmann::json variants_json = nlohmann::json::array();
    for (auto& v : variants_) {
      VariantResult r;
      r.name = v->name;
      r.estimates_file = v->file;
      r.config = v->config;
      r.threshold = v->observer->threshold();
      r.metrics =
          computeMetrics(robot_, v->estimates, truth_, contact_names, r.threshold, 1.0 / rate_);
      result.samples = r.metrics.samples;
      variants_json.push_back({{"name", r.name},
                               {"estimates", r.estimates_file},
                               {"observer", configJson(r.config, r.threshold)},
                               {"metrics", toJson(r.metrics)}});
      if (options_.plots) writePlots(*v, r.threshold, contact_names);
      result.variants.push_back(std::move(r));
    }
    if (variants_.size() > 1 || !variants_.front()->name.empty()) {
      // The first variant is also the run's primary output.
      const std::string suffix = "_" + variants_.front()->name;
      fs::copy_file(dir() / variants_.front()->file, dir() / "estimates.csv",
                    fs::copy_options::overwrite_existing);
      if (options_.plots)
        for (const char* fig : {"force", "robot"})
          fs::copy_file(dir() / (fig + suffix + ".svg"), dir() / (std::string(fig) + ".svg"),
                        fs::copy_options::overwrite_existing);
    }
    nlohmann::json contacts = nlohmann::json::array();
    for (size_t c = 0; c < contact_names.size(); ++c) {
      nlohmann::json found = nlohmann::json::object();
      for (const auto& r : result.variants)
        found[r.name.empty() ? "default" : r.name] = r.metrics.contacts[c].link_found;
      contacts.push_back({{"contact", c},
                          {"name", contact_names[c]},
                          {"link", contact_links[c]},
                          {"true_link", result.variants.front().metrics.contacts[c].true_link},
                          {"link_found", found}});
    }
    nlohmann::json root{{"kind", kind},
                        {"source", source},
                        {"robot", robot_.name},
                        {"samples", result.samples},
                        {"rate_Hz", rate_},
                        {"contacts", contacts},
                        {"metrics", variants_json.front()["metrics"]},
                        {"variants", variants_json}};
    writeText(dir() / "metrics.json", root.dump(2) + "\n");
    return result;
  }

 private:
  void writePlots(const Variant& v, double threshold, const std::vector<std::string>& names) {
    const std::string suffix = v.name.empty() ? "" : "_" + v.name;
    const std::string title_variant = v.name.empty() ? "" : " (" + v.name + ")";
    const size_t n = v.estimates.size();
    ForcePlotData fd;
    fd.title = "Estimated contact force and isolated link" + title_variant;
    fd.threshold = threshold;
    for (size_t k = 0; k < n; ++k) {
      const Estimate& e = v.estimates[k];
      fd.t.push_back(e.t);
      fd.f_est_W.push_back(e.f_W);
      fd.body_est.push_back(e.detected ? e.body : -1);
      if (truth_.empty()) continue;
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      int body = -1;
      double best = 0.0;
      for (const auto& c : truth_[k].contacts) {
        f += c.f_W;
        if (c.f_W.norm() > best) best = c.f_W.norm(), body = c.body;
      }
      fd.f_true_W.push_back(f);
      fd.body_true.push_back(f.norm() > threshold ? body : -1);
    }
    writeText(dir() / ("force" + suffix + ".svg"), forcePlotSvg(robot_, fd));

    // Robot at the middle of the longest detection run (the middle of the log without one),
    // lines of action at a few samples of every run.
    RobotPlotData rd;
    rd.title = "Lines of action and contact points" + title_variant;
    size_t best_begin = n / 2, best_len = 0;
    std::vector<std::pair<size_t, size_t>> runs;
    for (size_t k = 0; k < n;) {
      if (!v.estimates[k].detected) {
        ++k;
        continue;
      }
      size_t e = k;
      while (e + 1 < n && v.estimates[e + 1].detected) ++e;
      runs.emplace_back(k, e);
      if (e - k + 1 > best_len) best_len = e - k + 1, best_begin = k;
      k = e + 1;
    }
    const size_t pose = n == 0 ? 0 : std::min(n - 1, best_begin + best_len / 2);
    if (n > 0) {
      rd.q = q_[pose];
      rd.X_WB = v.X_WB[pose];
    } else {
      rd.q = Eigen::VectorXd::Zero(robot_.dof());
    }
    std::vector<int> est_bodies;
    for (const auto& [b, e] : runs) {
      const int per_run = 6;
      for (int i = 0; i < per_run; ++i) {
        const size_t k = b + (e - b) * (2 * i + 1) / (2 * per_run);
        const Estimate& est = v.estimates[k];
        if (est.body >= 0) est_bodies.push_back(est.body);
        if (!est.line_determined) continue;
        PlotLine line;
        line.p_W = est.p_WL;
        line.d_W = est.d_W;
        line.point_found = est.point_found;
        line.p_WC = est.p_WC;
        rd.lines.push_back(line);
      }
    }
    rd.estimated_bodies = est_bodies;
    for (size_t c = 0; c < names.size() && !truth_.empty(); ++c) {
      std::vector<size_t> active;
      for (size_t k = 0; k < truth_.size(); ++k)
        for (const auto& tc : truth_[k].contacts)
          if (tc.contact == static_cast<int>(c)) active.push_back(k);
      if (active.empty()) continue;
      for (const auto& tc : truth_[active[active.size() / 2]].contacts)
        if (tc.contact == static_cast<int>(c)) {
          // The true point moves with the link: show it at the plotted posture.
          const std::vector<Eigen::Isometry3d> X_BBi = robot_.bodyPosesInRoot(rd.q);
          rd.true_points_W.push_back(rd.X_WB * X_BBi[tc.body] * tc.p_BC);
          rd.true_bodies.push_back(tc.body);
        }
    }
    writeText(dir() / ("robot" + suffix + ".svg"), robotPlotSvg(robot_, rd));
  }

  const RobotModel& robot_;
  RunOptions options_;
  double rate_;
  std::vector<std::unique_ptr<Variant>> variants_;
  std::ofstream truth_csv_;
  std::vector<TruthFrame> truth_;
  std::vector<Eigen::VectorXd> q_;
};

void printSummary(const RunOptions& options, const RunResult& result) {
  if (!options.summary) return;
  std::ostream& out = options.summary_stream ? *options.summary_stream : std::cout;
  out << summaryTable(result) << std::flush;
}

std::string pct(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", 100.0 * v);
  return buf;
}

std::string fixed(double v, double scale, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v * scale);
  return buf;
}

}  // namespace

RunResult runScenarioFile(const std::string& scenario_path, const RunOptions& options) {
  return runScenario(parseScenarioFile(scenario_path), options);
}

RunResult runScenario(Scenario sc, const RunOptions& options) {
  LoadOptions load;
  load.packages = sc.robot.packages;
  RobotModel robot;
  try {
    robot = loadUrdf(sc.robot.urdf, load);
  } catch (const LoadError& e) {
    throw LoadError(sc.where("robot.urdf") + ": " + e.what());
  }
  validateScenario(&sc, robot);
  const PlantConfig plant_config = toPlantConfig(sc, robot);
  const RobotModel observer_model =
      sc.simulation.model_error > 0.0
          ? perturbModel(robot, sc.simulation.model_error, sc.simulation.seed)
          : robot;
  Plant plant(robot, plant_config);
  Session session(robot, observer_model, plant.layout(), sc.variants, sc.simulation.rate, options);

  session.open(true);
  std::ofstream sensors_out = openOutput(session.dir() / "sensors.csv");
  SensorLogWriter log(sensors_out, plant.layout());
  const int n = static_cast<int>(std::llround(sc.simulation.duration * sc.simulation.rate));
  Progress progress(options.progress, "proprio run");
  SensorFrame frame;
  TruthFrame truth;
  for (int k = 0; k < n; ++k) {
    plant.step(&frame, &truth);
    log.write(frame);
    const Estimate* e = session.process(frame, &truth);
    progress.update(k, n, frame.t, e, robot);
  }
  sensors_out.close();
  if (!sensors_out)
    throw std::runtime_error("cannot write " + (session.dir() / "sensors.csv").string());
  std::vector<std::string> names, links;
  for (const auto& c : sc.contacts) names.push_back(c.name), links.push_back(c.link);
  RunResult result = session.finish(sc.file, names, links, "run");
  printSummary(options, result);
  return result;
}

RunResult replayLog(const ReplayOptions& replay, const RunOptions& options) {
  std::vector<ScenarioVariant> variants{{"", ScenarioObserver{}}};
  if (!replay.scenario.empty()) variants = parseScenarioFile(replay.scenario).variants;
  const SensorLog log = readSensorLog(replay.log);
  if (log.frames.empty()) throw SensorLogError(replay.log + ": the log has no samples");
  double rate = replay.rate;
  if (rate < 0.0 || !std::isfinite(rate))
    throw std::invalid_argument("--rate: expected a positive rate (Hz), got " + formatNumber(rate));
  if (rate == 0.0) {
    if (log.frames.size() < 2)
      throw std::invalid_argument(replay.log + ": one sample only, give the rate (--rate)");
    std::vector<double> dt;
    for (size_t k = 1; k < log.frames.size(); ++k)
      dt.push_back(log.frames[k].t - log.frames[k - 1].t);
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    const double median = dt[dt.size() / 2];
    if (!(median > 0.0))
      throw std::invalid_argument(replay.log + ": time does not increase (median step " +
                                  formatNumber(median) + " s)");
    rate = 1.0 / median;
    if (std::abs(rate - std::round(rate)) < 1e-6 * rate) rate = std::round(rate);
  }
  LoadOptions load;
  load.packages = replay.packages;
  const RobotModel robot = loadUrdf(replay.urdf, load);
  Session session(robot, robot, log.layout, variants, rate, options);
  session.open(false);
  Progress progress(options.progress, "proprio replay");
  const int n = static_cast<int>(log.frames.size());
  for (int k = 0; k < n; ++k) {
    const Estimate* e = session.process(log.frames[k], nullptr);
    progress.update(k, n, log.frames[k].t, e, robot);
  }
  RunResult result = session.finish(replay.log, {}, {}, "replay");
  printSummary(options, result);
  return result;
}

std::string summaryTable(const RunResult& r) {
  std::ostringstream out;
  char buf[400];
  out << "\n"
      << r.source << ": " << r.samples << " samples at " << formatNumber(r.rate) << " Hz -> "
      << r.out_dir << "\n\n";
  std::snprintf(buf, sizeof(buf), "%-10s %8s %12s %12s %7s %7s %7s %13s %7s %13s %13s\n", "variant",
                "windows", "start (smp)", "end (smp)", "FA %", "miss %", "link %", "|df| N med/90",
                "found %", "dp mm med/90", "upd ms med/99");
  out << buf;
  for (const auto& v : r.variants) {
    const Metrics& m = v.metrics;
    int detected = 0, worst_start = 0, worst_end = 0;
    for (const auto& w : m.windows) {
      if (!w.detected) continue;
      ++detected;
      if (std::abs(w.start_delay_samples) > std::abs(worst_start))
        worst_start = w.start_delay_samples;
      if (std::abs(w.end_delay_samples) > std::abs(worst_end)) worst_end = w.end_delay_samples;
    }
    const std::string windows =
        m.has_truth ? std::to_string(detected) + "/" + std::to_string(m.windows.size())
                    : std::to_string(m.detected_samples) + " det";
    std::snprintf(
        buf, sizeof(buf), "%-10s %8s %12s %12s %7s %7s %7s %13s %7s %13s %13s\n",
        v.name.empty() ? "default" : v.name.c_str(), windows.c_str(),
        m.has_truth && detected ? ("worst " + std::to_string(worst_start)).c_str() : "-",
        m.has_truth && detected ? ("worst " + std::to_string(worst_end)).c_str() : "-",
        pct(m.false_alarm_rate).c_str(), pct(m.missed_rate).c_str(),
        pct(m.isolation_accuracy).c_str(),
        (fixed(m.force_error.median, 1, 2) + "/" + fixed(m.force_error.p90, 1, 2)).c_str(),
        pct(m.found_rate).c_str(),
        (fixed(m.point_error.median, 1e3, 1) + "/" + fixed(m.point_error.p90, 1e3, 1)).c_str(),
        (fixed(m.update_seconds.median, 1e3, 2) + "/" + fixed(m.update_seconds.p99, 1e3, 2))
            .c_str());
    out << buf;
  }
  // Samples where the robot was not standing on still soles (no contact estimated), apart.
  for (const auto& v : r.variants)
    if (v.metrics.stance_lost_samples > 0)
      out << (v.name.empty() ? "default" : v.name) << ": " << v.metrics.stance_lost_samples
          << " samples stance lost (robot not standing on still soles; no estimate)\n";
  if (!r.contact_names.empty() && !r.variants.empty() && r.variants.front().metrics.has_truth) {
    out << "\n";
    std::string head = "contact              true link             ";
    for (const auto& v : r.variants) {
      std::snprintf(buf, sizeof(buf), " %-26s", (v.name.empty() ? "found" : v.name).c_str());
      head += buf;
    }
    out << head << "\n";
    for (size_t c = 0; c < r.contact_names.size(); ++c) {
      const ContactMetrics& first = r.variants.front().metrics.contacts[c];
      std::snprintf(buf, sizeof(buf), "%-20s %-22s", r.contact_names[c].c_str(),
                    first.true_link.c_str());
      std::string row = buf;
      for (const auto& v : r.variants) {
        const ContactMetrics& cm = v.metrics.contacts[c];
        const std::string cell = cm.samples ? cm.link_found + " (" + pct(cm.link_found_share) +
                                                  "%, " + fixed(cm.force_error.median, 1, 1) + " N)"
                                            : "-";
        std::snprintf(buf, sizeof(buf), " %-26s", cell.c_str());
        row += buf;
      }
      out << row << "\n";
    }
  }
  return out.str();
}

}  // namespace proprio
