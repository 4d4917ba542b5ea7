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

#include "format.h"
#include "metrics_json.h"
#include "proprio/core/model_error.h"
#include "proprio/core/plant.h"
#include "proprio/core/sensor_log.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/csv.h"
#include "proprio/experiments/plots.h"
#include "proprio/experiments/view.h"
#include "proprio/solvers/registry.h"

namespace proprio {

namespace fs = std::filesystem;

namespace {

using detail::fixedCell;

const char* kEstimatesHeader =
    "t,detected,fx,fy,fz,link,point_found,px,py,pz,lx,ly,lz,status,line_determined,point_method,"
    "miss_distance\n";
const char* kTruthHeader = "t,contact,link,fx,fy,fz,lx,ly,lz,px,py,pz\n";
const char* kMultiHeader =
    "t,contact_id,detected,count,link,fx,fy,fz,point_found,px,py,pz,lx,ly,lz,identifiable,status\n";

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

/// One row per contact, or one row with count 0 (and empty contact fields) when there is none.
std::string multiLines(const RobotModel& robot, const mc::MultiEstimate& e) {
  std::string lines;
  auto head = [&](int id) {
    appendNumber(&lines, e.t);
    lines += ',';
    if (id >= 0) lines += std::to_string(id);
    lines += e.detected ? ",1," : ",0,";
    lines += std::to_string(e.count);
    lines += ',';
  };
  for (int i = 0; i < e.count; ++i) {
    const mc::ContactEstimate& c = e.contacts[i];
    head(c.id);
    if (c.body >= 0) lines += robot.bodies[c.body].name;
    appendVector(&lines, c.f_W);
    lines += c.point_on_mesh ? ",1" : ",0";
    if (c.point_on_mesh) {
      appendVector(&lines, c.p_WC);
      appendVector(&lines, c.p_BC);
    } else {
      lines += ",,,,,,";
    }
    lines += c.identifiable ? ",1," : ",0,";
    lines += mc::toString(e.status);
    lines += '\n';
  }
  if (e.count == 0) {
    head(-1);
    lines += ",,,,,,,,,,,,";  // link .. identifiable empty
    lines += mc::toString(e.status);
    lines += '\n';
  }
  return lines;
}

const char* name(mc::MultiContactConfig::Direction d) {
  return d == mc::MultiContactConfig::Direction::kPull     ? "pull"
         : d == mc::MultiContactConfig::Direction::kEither ? "either"
                                                           : "push";
}

nlohmann::json multiConfigJson(const std::string& solver, const mc::MultiContactConfig& c) {
  return {{"solver", solver},
          {"max_contacts", c.max_contacts},
          {"direction", name(c.direction)},
          {"friction_cone", c.friction_cone},
          {"mu", c.mu},
          {"regularization", c.regularization},
          {"rank_tolerance", c.rank_tolerance},
          {"max_iterations", c.solver.max_iterations},
          {"tolerance", c.solver.tolerance},
          {"time_budget_ms", c.solver.time_budget_ms},
          {"solver_options", c.solver.extra}};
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
          {"model_at_midpoint", c.model_at_midpoint},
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

/// Which estimators a session runs; the multi-contact one reads the first variant's observer.
struct Estimators {
  bool single = true;
  bool multi = false;
  std::string solver;
  mc::MultiContactConfig config;
};

Estimators estimatorsOf(const Scenario& sc) {
  Estimators e;
  e.single = sc.estimators.single;
  e.multi = sc.estimators.multi;
  e.solver = sc.multicontact.solver;
  e.config = toMultiContactConfig(sc);
  return e;
}

/// The multi-contact estimator during a run.
struct MultiRun {
  std::string solver;
  mc::MultiContactConfig config;
  std::unique_ptr<mc::MultiContactEstimator> estimator;
  std::ofstream csv;
  std::vector<mc::MultiEstimate> estimates;
};

/// The observers and outputs shared by run and replay.
class Session {
 public:
  Session(const RobotModel& robot, const RobotModel& observer_model, const SensorLayout& layout,
          const std::vector<ScenarioVariant>& variants, double rate, const RunOptions& options,
          const Estimators& estimators, const ScenarioSensors& sensors)
      : robot_(robot), options_(options), rate_(rate), single_(estimators.single) {
    if (options_.view) findThreeJs();  // fails before anything is simulated or written
    for (const auto& v : variants) {
      auto var = std::make_unique<Variant>();
      var->name = v.name;
      var->config = toObserverConfig(v.observer, rate);
      // The force/torque sensors' ranges (sensors.noise): the observers flag readings at them.
      const auto range = [&](const char* key) {
        const auto it = sensors.noise_overrides.find(key);
        return it == sensors.noise_overrides.end() ? 0.0 : it->second;
      };
      var->config.ft_force_range = range("ft_force_range");
      var->config.ft_torque_range = range("ft_torque_range");
      var->observer = std::make_unique<Observer>(observer_model, layout, var->config);
      var->file = v.name.empty() ? "estimates.csv" : "estimates_" + v.name + ".csv";
      variants_.push_back(std::move(var));
    }
    if (estimators.multi) {
      multi_ = std::make_unique<MultiRun>();
      multi_->solver = estimators.solver;
      multi_->config = estimators.config;
      multi_->estimator = std::make_unique<mc::MultiContactEstimator>(
          *variants_.front()->observer, estimators.config, solvers::makeSolver(estimators.solver));
    }
  }

  /// Creates the folder and opens the per-sample outputs (after all set-up succeeded).
  void open(bool with_truth) {
    if (options_.out_dir.empty()) throw std::invalid_argument("no output folder given (--out)");
    fs::create_directories(options_.out_dir);
    if (single_)
      for (auto& v : variants_) {
        v->csv = openOutput(dir() / v->file);
        v->csv << kEstimatesHeader;
      }
    if (multi_) {
      multi_->csv = openOutput(dir() / kMultiFile);
      multi_->csv << kMultiHeader;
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
      if (single_) v->csv << estimateLine(robot_, e);
      if (multi_ && v == variants_.front()) {
        // The same residual, computed once by the observer, goes on to the multi-contact one.
        const mc::MultiEstimate& m = multi_->estimator->update(e);
        multi_->csv << multiLines(robot_, m);
        multi_->estimates.push_back(m);
      }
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
                   const std::vector<std::string>& contact_links, const std::string& kind,
                   const StreamEvents& events) {
    RunResult result;
    result.events = events;
    result.out_dir = options_.out_dir;
    result.source = source;
    result.rate = rate_;
    result.contact_names = contact_names;
    if (single_)
      for (auto& v : variants_) {
        v->csv.close();
        if (!v->csv) throw std::runtime_error("cannot write " + (dir() / v->file).string());
      }
    if (multi_) {
      multi_->csv.close();
      if (!multi_->csv) throw std::runtime_error("cannot write " + (dir() / kMultiFile).string());
    }
    if (truth_csv_.is_open()) {
      truth_csv_.close();
      if (!truth_csv_) throw std::runtime_error("cannot write " + (dir() / "truth.csv").string());
    }
    result.single = single_;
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
      if (options_.plots && single_) writePlots(*v, r.threshold, contact_names);
      result.variants.push_back(std::move(r));
    }
    if (single_ && (variants_.size() > 1 || !variants_.front()->name.empty())) {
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
                        {"stream_events",
                         {{"invalid_value", events.invalid_value},
                          {"repeated_time", events.repeated_time},
                          {"backward_time", events.backward_time},
                          {"gap", events.gap},
                          {"saturated", events.saturated},
                          {"restarts", events.restarts},
                          {"truncated_lines", events.truncated_lines},
                          {"first", events.first}}}};
    if (single_) {
      root["contacts"] = contacts;
      root["metrics"] = variants_json.front()["metrics"];
      root["variants"] = variants_json;
    }
    if (multi_) {
      MultiResult mr;
      mr.solver = multi_->solver;
      mr.estimates_file = kMultiFile;
      mr.variant = variants_.front()->name;
      mr.config = multi_->config;
      const double threshold = variants_.front()->observer->threshold();
      mr.metrics = computeMultiMetrics(robot_, multi_->estimates, truth_, contact_names, threshold);
      std::vector<mc::MultiEstimate> single;
      single.reserve(variants_.front()->estimates.size());
      for (const auto& e : variants_.front()->estimates) single.push_back(asMultiEstimate(e));
      mr.single_metrics = computeMultiMetrics(robot_, single, truth_, contact_names, threshold);
      root["multi"] = {{"estimates", mr.estimates_file},
                       {"observer_variant", mr.variant},
                       {"config", multiConfigJson(mr.solver, mr.config)},
                       {"metrics", toJson(mr.metrics)},
                       {"single_as_multi", toJson(mr.single_metrics)}};
      if (options_.plots) writeMultiPlots(threshold, contact_names);
      result.multi = std::move(mr);
    }
    writeText(dir() / "metrics.json", root.dump(2) + "\n");
    if (options_.view && result.samples > 0) writeViewPage(source, kind, &result);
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

  /// view.html: the robot at the true base pose (the observer's in a replay), the true contacts,
  /// one track per observer variant (when the single observer is an estimator of the run) and one
  /// for the multi-contact estimator.
  void writeViewPage(const std::string& source, const std::string& kind, RunResult* result) {
    const auto begin = std::chrono::steady_clock::now();
    ViewData d;
    d.kind = kind;
    d.title = robot_.name + ": " + fs::path(source).filename().string();
    const Variant& first = *variants_.front();
    // A sample whose time stamp does not increase (repeated or backwards in a log: the observer
    // dropped it and held its estimate) is not a frame of the page.
    std::vector<size_t> keep;
    for (size_t k = 0; k < first.estimates.size(); ++k)
      if (keep.empty() || first.estimates[k].t > first.estimates[keep.back()].t) keep.push_back(k);
    for (const size_t k : keep) {
      d.t.push_back(first.estimates[k].t);
      d.q.push_back(q_[k]);
      d.X_WB.push_back(truth_.empty() ? first.X_WB[k] : truth_[k].X_WB);
      if (!truth_.empty()) d.truth.push_back(viewTruth(truth_[k]));
    }
    for (size_t i = 0; i < variants_.size() && single_; ++i) {
      ViewTrack track;
      track.name = variants_[i]->name.empty() ? "observer" : variants_[i]->name;
      track.threshold = result->variants[i].threshold;
      for (const size_t k : keep) track.samples.push_back(viewSample(variants_[i]->estimates[k]));
      d.tracks.push_back(std::move(track));
    }
    if (multi_) {
      ViewTrack track;
      track.name = "multi (" + multi_->solver + ")";
      track.colour = "#d62728";
      track.threshold = variants_.front()->observer->threshold();
      for (const size_t k : keep) track.samples.push_back(viewSample(multi_->estimates[k]));
      d.tracks.push_back(std::move(track));
    }
    result->view_file = (dir() / "view.html").string();
    result->view_bytes = writeView(result->view_file, robot_, d).bytes;
    result->view_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  }

  /// force_multi.svg (one lane per true contact, or per tracked id without truth) and
  /// robot_multi.svg (the middle of the longest run at the largest count).
  void writeMultiPlots(double threshold, const std::vector<std::string>& names) {
    const std::vector<mc::MultiEstimate>& est = multi_->estimates;
    const size_t n = est.size();
    const bool truth = !truth_.empty();
    MultiForcePlotData fd;
    fd.title = "Multi-contact estimate (" + multi_->solver + "), one lane per contact";
    fd.threshold = threshold;
    for (const auto& e : est) {
      fd.t.push_back(e.t);
      fd.count_est.push_back(e.count);
    }
    if (truth) {
      const int nc = static_cast<int>(names.size());
      const auto match = matchContacts(est, truth_, nc, threshold);
      fd.lanes.resize(nc);
      for (int c = 0; c < nc; ++c) fd.lanes[c].label = names[c];
      for (size_t k = 0; k < n; ++k) {
        int count = 0;
        for (int c = 0; c < nc; ++c) {
          ContactLane& lane = fd.lanes[c];
          const ContactMatch& m = match[k][c];
          lane.f_est.push_back(m.index >= 0 ? est[k].contacts[m.index].f_W.norm() : 0.0);
          lane.body_est.push_back(m.index >= 0 ? est[k].contacts[m.index].body : -1);
          double f = 0.0;
          int body = -1;
          for (const auto& tc : truth_[k].contacts)
            if (tc.contact == c) f = tc.f_W.norm(), body = tc.body;
          lane.f_true.push_back(f);
          lane.body_true.push_back(f > threshold ? body : -1);
          count += f > threshold ? 1 : 0;
        }
        fd.count_true.push_back(count);
      }
      for (int c = 0; c < nc; ++c)
        if (!fd.lanes[c].body_true.empty()) {
          for (int b : fd.lanes[c].body_true)
            if (b >= 0) {
              fd.lanes[c].label += " (true link " + robot_.bodies[b].name + ")";
              break;
            }
        }
    } else {
      // Without truth: a lane per tracked id, the first eight to appear.
      std::vector<int> ids;
      for (const auto& e : est)
        for (int i = 0; i < e.count; ++i)
          if (std::find(ids.begin(), ids.end(), e.contacts[i].id) == ids.end() && ids.size() < 8)
            ids.push_back(e.contacts[i].id);
      for (int id : ids) {
        ContactLane lane;
        lane.label = "contact id " + std::to_string(id);
        for (const auto& e : est) {
          double f = 0.0;
          int body = -1;
          for (int i = 0; i < e.count; ++i)
            if (e.contacts[i].id == id) f = e.contacts[i].f_W.norm(), body = e.contacts[i].body;
          lane.f_est.push_back(f);
          lane.body_est.push_back(body);
        }
        fd.lanes.push_back(std::move(lane));
      }
    }
    writeText(dir() / "force_multi.svg", multiForcePlotSvg(robot_, fd));

    // The robot at the middle of the longest run of samples at the largest count.
    int best_count = 0;
    for (const auto& e : est) best_count = std::max(best_count, e.count);
    size_t best_begin = n / 2, best_len = 0;
    for (size_t k = 0; k < n;) {
      if (best_count == 0 || est[k].count != best_count) {
        ++k;
        continue;
      }
      size_t e = k;
      while (e + 1 < n && est[e + 1].count == best_count) ++e;
      if (e - k + 1 > best_len) best_len = e - k + 1, best_begin = k;
      k = e + 1;
    }
    RobotPlotData rd;
    rd.title = "Multi-contact: forces and points at t = " +
               (n ? formatNumber(est[std::min(n - 1, best_begin + best_len / 2)].t) : "0") + " s";
    if (n == 0) {
      rd.q = Eigen::VectorXd::Zero(robot_.dof());
    } else {
      const size_t k = std::min(n - 1, best_begin + best_len / 2);
      rd.q = q_[k];
      rd.X_WB = variants_.front()->X_WB[k];
      for (int i = 0; i < est[k].count; ++i) {
        const mc::ContactEstimate& c = est[k].contacts[i];
        rd.estimated_bodies.push_back(c.body);
        if (c.f_W.norm() <= 0.0) continue;
        PlotLine line;
        line.p_W = c.p_WC;
        line.d_W = c.f_W.normalized();
        line.point_found = c.point_on_mesh;
        line.p_WC = c.p_WC;
        rd.lines.push_back(line);
      }
      if (truth) {
        const std::vector<Eigen::Isometry3d> X_BBi = robot_.bodyPosesInRoot(rd.q);
        for (const auto& tc : truth_[k].contacts) {
          rd.true_points_W.push_back(rd.X_WB * X_BBi[tc.body] * tc.p_BC);
          rd.true_bodies.push_back(tc.body);
        }
      }
    }
    writeText(dir() / "robot_multi.svg", robotPlotSvg(robot_, rd));
  }

  static constexpr const char* kMultiFile = "estimates_multi.csv";

  const RobotModel& robot_;
  RunOptions options_;
  double rate_;
  bool single_;
  std::unique_ptr<MultiRun> multi_;
  std::vector<std::unique_ptr<Variant>> variants_;
  std::ofstream truth_csv_;
  std::vector<TruthFrame> truth_;
  std::vector<Eigen::VectorXd> q_;
};

/// Counts the stream events of one sample (the first variant's estimate: the faults are the
/// stream's); under --strict the first one throws, naming the log line and the column.
void noteEvents(const Estimate& e, const SensorLayout& layout, const std::string& file, int line,
                double previous_t, double rate, bool strict, StreamEvents* ev) {
  if (e.faults == 0) return;
  const auto has = [&](InputFault f) { return (e.faults & faultBit(f)) != 0; };
  ev->invalid_value += has(InputFault::kInvalidValue);
  ev->repeated_time += has(InputFault::kRepeatedTime);
  ev->backward_time += has(InputFault::kBackwardTime);
  ev->gap += has(InputFault::kGap);
  ev->saturated += has(InputFault::kSaturated);
  ev->restarts += e.restarted;
  if (!ev->first.empty()) return;
  std::string what;
  switch (e.fault) {
    case InputFault::kInvalidValue:
      what = "not a finite number (or not a unit quaternion); held at its last valid value";
      break;
    case InputFault::kRepeatedTime:
      what = "time stamp " + formatNumber(e.t) + " s repeats the previous one; sample dropped";
      break;
    case InputFault::kBackwardTime:
      what = "time stamp " + formatNumber(e.t) + " s is before the previous one (" +
             formatNumber(previous_t) + " s)" +
             (e.restarted ? "; filters restarted" : "; sample dropped");
      break;
    case InputFault::kGap:
      what = "time step " + formatNumber(e.t - previous_t) + " s, expected " +
             formatNumber(1.0 / rate) + " s (missing samples" +
             (e.restarted ? "; filters restarted)" : "; bridged)");
      break;
    case InputFault::kSaturated:
      what = "reading at its range (saturated); not used for isolation";
      break;
    case InputFault::kNone:
      break;
  }
  ev->first = file + ":" + std::to_string(line) + ": column '" +
              sensorChannelName(layout, e.fault_channel) + "': " + what;
  if (strict) throw std::runtime_error(ev->first + " (--strict)");
}

void printSummary(const RunOptions& options, const RunResult& result) {
  if (!options.summary) return;
  std::ostream& out = options.summary_stream ? *options.summary_stream : std::cout;
  out << summaryTable(result);
  if (!result.view_file.empty()) {
    char buf[200];
    std::snprintf(buf, sizeof(buf), "\nview.html: %.1f MB, written in %.2f s\n",
                  result.view_bytes / 1e6, result.view_seconds);
    out << buf;
  }
  out << std::flush;
}

std::string pct(double v) { return fixedCell(v, 100.0, 1); }

/// The multi-contact part of the summary: counts, times, then per contact single and multi.
std::string multiSummary(const RunResult& r) {
  const MultiResult& mr = *r.multi;
  const MultiMetrics& m = mr.metrics;
  std::ostringstream out;
  char buf[400];
  int followed = 0, worst = 0;
  for (const auto& c : m.count_changes) {
    if (!c.followed) continue;
    ++followed;
    if (std::abs(c.delay_samples) > std::abs(worst)) worst = c.delay_samples;
  }
  out << "\nmulti-contact (solver " << mr.solver << ", on observer '"
      << (mr.variant.empty() ? "default" : mr.variant) << "'): " << m.detected_samples
      << " detected samples";
  if (m.has_truth)
    out << ", count right " << pct(m.count_accuracy) << " %, count changes followed " << followed
        << "/" << m.count_changes.size() << " (worst " << worst << " smp)";
  out << "\n  solve ms med/99 " << fixedCell(m.solve_seconds.median, 1e3, 2) << "/"
      << fixedCell(m.solve_seconds.p99, 1e3, 2) << ", update ms med/99 "
      << fixedCell(m.update_seconds.median, 1e3, 2) << "/"
      << fixedCell(m.update_seconds.p99, 1e3, 2) << ", iterations med "
      << fixedCell(m.iterations.median, 1, 0) << "; statuses:";
  for (const auto& [name, count] : m.statuses) out << " " << name << " " << count;
  out << "\n";
  if (!m.has_truth || r.contact_names.empty()) return out.str();
  std::snprintf(buf, sizeof(buf), "\n%-20s %-22s | %-31s | %-31s\n", "contact", "true link",
                "single: link%  |df|N  found%  dp mm", "multi:  link%  |df|N  found%  dp mm");
  out << buf;
  for (size_t c = 0; c < r.contact_names.size(); ++c) {
    std::string cells[2];
    const MultiMetrics* both[2] = {&mr.single_metrics, &m};
    for (int i = 0; i < 2; ++i) {
      const MultiContactMetrics& cm = both[i]->contacts[c];
      std::snprintf(buf, sizeof(buf), "%13s %6s %7s %6s", pct(cm.link_accuracy).c_str(),
                    fixedCell(cm.force_error.median, 1, 2).c_str(), pct(cm.found_rate).c_str(),
                    fixedCell(cm.point_error.median, 1e3, 1).c_str());
      cells[i] = buf;
    }
    std::snprintf(buf, sizeof(buf), "%-20s %-22s | %-31s | %-31s\n", r.contact_names[c].c_str(),
                  m.contacts[c].true_link.c_str(), cells[0].c_str(), cells[1].c_str());
    out << buf;
  }
  out << "(per contact, over detected samples in which its own force exceeds the threshold; "
         "medians)\n";
  return out.str();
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
  Session session(robot, observer_model, plant.layout(), sc.variants, sc.simulation.rate, options,
                  estimatorsOf(sc), sc.sensors);

  session.open(true);
  std::ofstream sensors_out = openOutput(session.dir() / "sensors.csv");
  SensorLogWriter log(sensors_out, plant.layout());
  const int n = static_cast<int>(std::llround(sc.simulation.duration * sc.simulation.rate));
  Progress progress(options.progress, "proprio run");
  SensorFrame frame;
  TruthFrame truth;
  StreamEvents events;
  const std::string log_name = (session.dir() / "sensors.csv").string();
  const int first_line = static_cast<int>(plant.layout().force_sensors.size()) + 4;  // writer's
  double previous_t = 0.0;
  for (int k = 0; k < n; ++k) {
    plant.step(&frame, &truth);
    log.write(frame);
    const Estimate* e = session.process(frame, &truth);
    noteEvents(*e, plant.layout(), log_name, first_line + k, previous_t, sc.simulation.rate,
               options.strict, &events);
    previous_t = frame.t;
    progress.update(k, n, frame.t, e, robot);
  }
  sensors_out.close();
  if (!sensors_out)
    throw std::runtime_error("cannot write " + (session.dir() / "sensors.csv").string());
  std::vector<std::string> names, links;
  for (const auto& c : sc.contacts) names.push_back(c.name), links.push_back(c.link);
  RunResult result = session.finish(sc.file, names, links, "run", events);
  printSummary(options, result);
  return result;
}

RunResult replayLog(const ReplayOptions& replay, const RunOptions& options) {
  std::vector<ScenarioVariant> variants{{"", ScenarioObserver{}}};
  Estimators estimators;
  ScenarioSensors sensors;
  if (!replay.scenario.empty()) {
    const Scenario sc = parseScenarioFile(replay.scenario);
    variants = sc.variants;
    estimators = estimatorsOf(sc);
    sensors = sc.sensors;
  }
  const SensorLog log = readSensorLog(replay.log);
  StreamEvents events;
  if (log.truncated_line > 0) {
    events.truncated_lines = 1;
    events.first = log.truncated_message;
    if (!options.strict) std::cerr << "proprio replay: warning: " << log.truncated_message << "\n";
  }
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
  Session session(robot, robot, log.layout, variants, rate, options, estimators, sensors);
  session.open(false);
  Progress progress(options.progress, "proprio replay");
  const int n = static_cast<int>(log.frames.size());
  StreamEvents cut = events;  // the cut line is reported after the samples before it
  events = StreamEvents{};
  for (int k = 0; k < n; ++k) {
    const Estimate* e = session.process(log.frames[k], nullptr);
    noteEvents(*e, log.layout, replay.log, log.lines[k], k > 0 ? log.frames[k - 1].t : 0.0, rate,
               options.strict, &events);
    progress.update(k, n, log.frames[k].t, e, robot);
  }
  if (options.strict && cut.truncated_lines > 0) throw SensorLogError(cut.first + " (--strict)");
  events.truncated_lines = cut.truncated_lines;
  if (events.first.empty()) events.first = cut.first;
  RunResult result = session.finish(replay.log, {}, {}, "replay", events);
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
  if (r.single) out << buf;
  for (const auto& v : r.variants) {
    if (!r.single) break;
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
        (fixedCell(m.force_error.median, 1, 2) + "/" + fixedCell(m.force_error.p90, 1, 2)).c_str(),
        pct(m.found_rate).c_str(),
        (fixedCell(m.point_error.median, 1e3, 1) + "/" + fixedCell(m.point_error.p90, 1e3, 1))
            .c_str(),
        (fixedCell(m.update_seconds.median, 1e3, 2) + "/" + fixedCell(m.update_seconds.p99, 1e3, 2))
            .c_str());
    out << buf;
  }
  {
    const StreamEvents& ev = r.events;
    out << "\nstream events: ";
    if (ev.total() == 0) {
      out << "none\n";
    } else {
      out << ev.invalid_value << " invalid value, " << ev.repeated_time << " repeated time, "
          << ev.backward_time << " backward time, " << ev.gap << " gap, " << ev.saturated
          << " saturated, " << ev.truncated_lines << " cut line (" << ev.restarts
          << " filter restarts); first: " << ev.first << "\n";
    }
  }
  // Samples where the robot was not standing on still soles (no contact estimated), apart.
  for (const auto& v : r.variants)
    if (v.metrics.stance_lost_samples > 0)
      out << (v.name.empty() ? "default" : v.name) << ": " << v.metrics.stance_lost_samples
          << " samples stance lost (robot not standing on still soles; no estimate)\n";
  if (r.single && !r.contact_names.empty() && !r.variants.empty() &&
      r.variants.front().metrics.has_truth) {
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
        const std::string cell = cm.samples
                                     ? cm.link_found + " (" + pct(cm.link_found_share) + "%, " +
                                           fixedCell(cm.force_error.median, 1, 1) + " N)"
                                     : "-";
        std::snprintf(buf, sizeof(buf), " %-26s", cell.c_str());
        row += buf;
      }
      out << row << "\n";
    }
  }
  if (r.multi) out << multiSummary(r);
  return out.str();
}

}  // namespace proprio
