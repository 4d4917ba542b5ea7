#include "proprio/experiments/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "metrics_json.h"

namespace proprio {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

double ratio(int num, int den) { return den > 0 ? static_cast<double>(num) / den : kNaN; }

struct Run {
  int begin = 0, end = 0;  // inclusive
};

std::vector<Run> runsOf(const std::vector<bool>& flags) {
  std::vector<Run> runs;
  for (int k = 0; k < static_cast<int>(flags.size()); ++k) {
    if (!flags[k]) continue;
    if (!runs.empty() && runs.back().end == k - 1) {
      runs.back().end = k;
    } else {
      runs.push_back({k, k});
    }
  }
  return runs;
}

/// The active contact with the largest force at a sample (-1 when none).
const ContactTruth* dominant(const TruthFrame& truth) {
  const ContactTruth* best = nullptr;
  for (const auto& c : truth.contacts)
    if (!best || c.f_W.norm() > best->f_W.norm()) best = &c;
  return best;
}

bool onTrueLink(const TruthFrame& truth, int body) {
  for (const auto& c : truth.contacts)
    if (c.body == body) return true;
  return false;
}

}  // namespace

Stat computeStat(std::vector<double> values) {
  Stat s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) {
    s.median = s.p90 = s.p99 = s.max = kNaN;
    return s;
  }
  std::sort(values.begin(), values.end());
  s.median = quantile(values, 0.5);
  s.p90 = quantile(values, 0.9);
  s.p99 = quantile(values, 0.99);
  s.max = values.back();
  return s;
}

Metrics computeMetrics(const RobotModel& robot, const std::vector<Estimate>& estimates,
                       const std::vector<TruthFrame>& truth,
                       const std::vector<std::string>& contact_names, double threshold,
                       double period, int association_margin) {
  Metrics m;
  const int n = static_cast<int>(estimates.size());
  m.samples = n;
  m.threshold = threshold;
  m.period = period;
  m.has_truth = !truth.empty();
  std::vector<double> update;
  std::vector<bool> detected(n);
  for (int k = 0; k < n; ++k) {
    update.push_back(estimates[k].update_seconds);
    detected[k] = estimates[k].detected;
    m.detected_samples += detected[k] ? 1 : 0;
    m.stance_lost_samples += estimates[k].status == EstimateStatus::kStanceLost ? 1 : 0;
  }
  m.update_seconds = computeStat(update);
  if (!m.has_truth) {
    m.start_delay_s = m.end_delay_s = m.force_error = m.point_error = computeStat({});
    m.false_alarm_rate = m.missed_rate = m.isolation_accuracy = m.found_rate = kNaN;
    return m;
  }

  std::vector<bool> inside(n);
  std::vector<Eigen::Vector3d> f_true(n, Eigen::Vector3d::Zero());
  for (int k = 0; k < n; ++k) {
    for (const auto& c : truth[k].contacts) f_true[k] += c.f_W;
    inside[k] = f_true[k].norm() > threshold;
  }

  // Truth windows, each attributed to the contact with the largest force summed over it.
  for (const Run& w : runsOf(inside)) {
    WindowMetrics win;
    win.truth_start = w.begin;
    win.truth_end = w.end;
    win.truth_start_t = estimates[w.begin].t;
    win.truth_end_t = estimates[w.end].t;
    std::map<int, double> weight;
    for (int k = w.begin; k <= w.end; ++k)
      for (const auto& c : truth[k].contacts) weight[c.contact] += c.f_W.norm();
    double best = -1.0;
    for (const auto& [contact, sum] : weight)
      if (sum > best) best = sum, win.contact = contact;
    m.windows.push_back(win);
  }
  // Detection runs to windows: the one overlapped, else the nearest within the margin.
  for (const Run& r : runsOf(detected)) {
    int best = -1;
    int best_distance = std::numeric_limits<int>::max();
    for (size_t i = 0; i < m.windows.size(); ++i) {
      const WindowMetrics& w = m.windows[i];
      const int distance = r.end < w.truth_start   ? w.truth_start - r.end
                           : r.begin > w.truth_end ? r.begin - w.truth_end
                                                   : 0;
      if (distance < best_distance) best_distance = distance, best = static_cast<int>(i);
    }
    if (best < 0 || best_distance > association_margin) continue;
    WindowMetrics& w = m.windows[best];
    w.detect_start = w.detected ? std::min(w.detect_start, r.begin) : r.begin;
    w.detect_end = w.detected ? std::max(w.detect_end, r.end) : r.end;
    w.detected = true;
    ++w.fragments;
  }
  std::vector<double> start_delays, end_delays;
  for (WindowMetrics& w : m.windows) {
    if (!w.detected) continue;
    w.start_delay_samples = w.detect_start - w.truth_start;
    w.end_delay_samples = w.detect_end - w.truth_end;
    w.start_delay_s = w.start_delay_samples * period;
    w.end_delay_s = w.end_delay_samples * period;
    start_delays.push_back(w.start_delay_s);
    end_delays.push_back(w.end_delay_s);
  }
  m.start_delay_s = computeStat(start_delays);
  m.end_delay_s = computeStat(end_delays);

  // Per-sample errors over detected samples inside the windows, overall and per contact.
  struct Acc {
    int samples = 0, correct = 0, found = 0;
    std::vector<double> force, point;
    std::map<int, int> links;
  };
  Acc all;
  std::map<int, Acc> per_contact;
  int false_alarms = 0, missed = 0;
  for (int k = 0; k < n; ++k) {
    if (!inside[k]) {
      ++m.outside_samples;
      false_alarms += detected[k] ? 1 : 0;
      continue;
    }
    ++m.inside_samples;
    if (!detected[k]) {
      ++missed;
      continue;
    }
    const Estimate& e = estimates[k];
    const ContactTruth* dom = dominant(truth[k]);
    Acc& pc = per_contact[dom->contact];
    const bool correct = onTrueLink(truth[k], e.body);
    const double f_err = (e.f_W - f_true[k]).norm();
    for (Acc* a : {&all, &pc}) {
      ++a->samples;
      a->correct += correct ? 1 : 0;
      a->found += e.point_found ? 1 : 0;
      a->force.push_back(f_err);
      ++a->links[e.body];
    }
    if (e.point_found && correct) {
      for (const auto& c : truth[k].contacts) {
        if (c.body != e.body) continue;
        const double p_err = (e.p_BC - c.p_BC).norm();
        all.point.push_back(p_err);
        pc.point.push_back(p_err);
        break;
      }
    }
  }
  m.false_alarm_rate = ratio(false_alarms, m.outside_samples);
  m.missed_rate = ratio(missed, m.inside_samples);
  m.isolation_accuracy = ratio(all.correct, all.samples);
  m.found_rate = ratio(all.found, all.samples);
  m.force_error = computeStat(all.force);
  m.point_error = computeStat(all.point);

  // Every scenario contact gets an entry, also when it was never in a window.
  std::map<int, int> true_body;
  for (const auto& frame : truth)
    for (const auto& c : frame.contacts) true_body.emplace(c.contact, c.body);
  for (int c = 0; c < static_cast<int>(contact_names.size()); ++c) {
    ContactMetrics cm;
    cm.contact = c;
    cm.name = contact_names[c];
    if (auto it = true_body.find(c); it != true_body.end() && it->second >= 0)
      cm.true_link = robot.bodies[it->second].name;
    const Acc& a = per_contact[c];
    cm.samples = a.samples;
    int best = 0;
    for (const auto& [body, count] : a.links)
      if (count > best) {
        best = count;
        cm.link_found = body >= 0 ? robot.bodies[body].name : "";
      }
    cm.link_found_share = ratio(best, a.samples);
    cm.isolation_accuracy = ratio(a.correct, a.samples);
    cm.found_rate = ratio(a.found, a.samples);
    cm.force_error = computeStat(a.force);
    cm.point_error = computeStat(a.point);
    m.contacts.push_back(cm);
  }
  return m;
}

nlohmann::json jsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json toJson(const Stat& s) {
  return {{"count", s.count},
          {"median", jsonNumber(s.median)},
          {"p90", jsonNumber(s.p90)},
          {"p99", jsonNumber(s.p99)},
          {"max", jsonNumber(s.max)}};
}

nlohmann::json toJson(const Metrics& m) {
  nlohmann::json j;
  j["has_truth"] = m.has_truth;
  j["samples"] = m.samples;
  j["detected_samples"] = m.detected_samples;
  j["stance_lost_samples"] = m.stance_lost_samples;
  j["threshold_N"] = m.threshold;
  j["period_s"] = m.period;
  j["update_time_s"] = toJson(m.update_seconds);
  if (!m.has_truth) return j;
  j["inside_samples"] = m.inside_samples;
  j["outside_samples"] = m.outside_samples;
  nlohmann::json windows = nlohmann::json::array();
  for (const auto& w : m.windows) {
    nlohmann::json o{{"contact", w.contact},
                     {"truth_start_t", w.truth_start_t},
                     {"truth_end_t", w.truth_end_t},
                     {"truth_start_sample", w.truth_start},
                     {"truth_end_sample", w.truth_end},
                     {"detected", w.detected}};
    if (w.detected) {
      o["detect_start_sample"] = w.detect_start;
      o["detect_end_sample"] = w.detect_end;
      o["fragments"] = w.fragments;
      o["start_delay_samples"] = w.start_delay_samples;
      o["end_delay_samples"] = w.end_delay_samples;
      o["start_delay_s"] = w.start_delay_s;
      o["end_delay_s"] = w.end_delay_s;
    }
    windows.push_back(o);
  }
  j["windows"] = windows;
  j["detection_delay_s"] = toJson(m.start_delay_s);
  j["release_delay_s"] = toJson(m.end_delay_s);
  j["false_alarm_rate"] = jsonNumber(m.false_alarm_rate);
  j["missed_rate"] = jsonNumber(m.missed_rate);
  j["isolation_accuracy"] = jsonNumber(m.isolation_accuracy);
  j["force_error_N"] = toJson(m.force_error);
  j["found_rate"] = jsonNumber(m.found_rate);
  j["point_error_m"] = toJson(m.point_error);
  nlohmann::json contacts = nlohmann::json::array();
  for (const auto& c : m.contacts)
    contacts.push_back({{"contact", c.contact},
                        {"name", c.name},
                        {"true_link", c.true_link},
                        {"samples", c.samples},
                        {"link_found", c.link_found},
                        {"link_found_share", jsonNumber(c.link_found_share)},
                        {"isolation_accuracy", jsonNumber(c.isolation_accuracy)},
                        {"force_error_N", toJson(c.force_error)},
                        {"found_rate", jsonNumber(c.found_rate)},
                        {"point_error_m", toJson(c.point_error)}});
  j["contacts"] = contacts;
  return j;
}

std::string metricsJsonString(const Metrics& metrics) { return toJson(metrics).dump(2); }

}  // namespace proprio
