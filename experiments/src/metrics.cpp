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

std::vector<std::vector<ContactMatch>> matchContacts(
    const std::vector<mc::MultiEstimate>& estimates, const std::vector<TruthFrame>& truth,
    int num_contacts, double threshold) {
  std::vector<std::vector<ContactMatch>> match(estimates.size(),
                                               std::vector<ContactMatch>(num_contacts));
  for (size_t k = 0; k < estimates.size() && k < truth.size(); ++k) {
    const mc::MultiEstimate& e = estimates[k];
    std::vector<const ContactTruth*> active;
    for (const auto& c : truth[k].contacts)
      if (c.contact >= 0 && c.contact < num_contacts && c.f_W.norm() > threshold)
        active.push_back(&c);
    // The strongest first, so that a weak contact cannot take a strong one's estimate.
    std::sort(active.begin(), active.end(), [](const ContactTruth* a, const ContactTruth* b) {
      return a->f_W.norm() > b->f_W.norm();
    });
    std::vector<bool> taken(e.contacts.size(), false);
    for (bool on_link : {true, false}) {
      for (const ContactTruth* c : active) {
        ContactMatch& m = match[k][c->contact];
        if (m.index >= 0) continue;
        double best = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < e.contacts.size(); ++i) {
          if (taken[i] || (on_link && e.contacts[i].body != c->body)) continue;
          const double d = on_link ? (e.contacts[i].p_BC - c->p_BC).norm()
                                   : (e.contacts[i].p_WC - c->p_WC).norm();
          if (d < best) best = d, m.index = static_cast<int>(i);
        }
        if (m.index < 0) continue;
        taken[m.index] = true;
        m.on_link = on_link;
      }
    }
  }
  return match;
}

mc::MultiEstimate asMultiEstimate(const Estimate& single) {
  mc::MultiEstimate m;
  m.t = single.t;
  m.detected = single.detected;
  m.status = single.detected ? mc::MultiStatus::kSolved : mc::MultiStatus::kNoContact;
  m.update_seconds = single.update_seconds;
  if (single.detected && single.body >= 0) {
    mc::ContactEstimate c;
    c.id = 0;
    c.body = single.body;
    c.f_W = single.f_W;
    c.point_on_mesh = single.point_found;
    c.p_WC = single.p_WC;
    c.p_BC = single.p_BC;
    m.contacts.push_back(c);
    m.count = 1;
  }
  return m;
}

MultiMetrics computeMultiMetrics(const RobotModel& robot,
                                 const std::vector<mc::MultiEstimate>& estimates,
                                 const std::vector<TruthFrame>& truth,
                                 const std::vector<std::string>& contact_names, double threshold) {
  MultiMetrics m;
  const int n = static_cast<int>(estimates.size());
  const int nc = static_cast<int>(contact_names.size());
  m.samples = n;
  m.threshold = threshold;
  m.has_truth = !truth.empty();
  std::vector<double> update, solve, iterations;
  std::map<std::string, int> statuses;
  for (const auto& e : estimates) {
    update.push_back(e.update_seconds);
    if (e.solver_status != mc::SolveStatus::kNotRun) {
      solve.push_back(e.solve_seconds);
      iterations.push_back(e.iterations);
    }
    m.detected_samples += e.detected ? 1 : 0;
    ++statuses[mc::toString(e.status)];
  }
  m.update_seconds = computeStat(update);
  m.solve_seconds = computeStat(solve);
  m.iterations = computeStat(iterations);
  m.statuses.assign(statuses.begin(), statuses.end());
  if (!m.has_truth) {
    m.count_accuracy = kNaN;
    return m;
  }

  // Counts and their changes.
  std::vector<int> true_count(n, 0), est_count(n, 0);
  for (int k = 0; k < n; ++k) {
    for (const auto& c : truth[k].contacts) true_count[k] += c.f_W.norm() > threshold ? 1 : 0;
    est_count[k] = estimates[k].count;
  }
  int equal = 0;
  for (int k = 0; k < n; ++k) equal += true_count[k] == est_count[k] ? 1 : 0;
  m.count_accuracy = ratio(equal, n);
  const int margin = 50;
  for (int k = 1; k < n; ++k) {
    if (true_count[k] == true_count[k - 1]) continue;
    CountChange ch;
    ch.sample = k;
    ch.t = estimates[k].t;
    ch.from = true_count[k - 1];
    ch.to = true_count[k];
    int best = margin + 1;
    for (int j = std::max(1, k - margin); j < std::min(n, k + margin + 1); ++j)
      if (est_count[j] != est_count[j - 1] && est_count[j] == ch.to &&
          std::abs(j - k) < std::abs(best))
        best = j - k;
    ch.followed = std::abs(best) <= margin;
    ch.delay_samples = ch.followed ? best : 0;
    m.count_changes.push_back(ch);
  }

  // Per true contact.
  const std::vector<std::vector<ContactMatch>> match =
      matchContacts(estimates, truth, nc, threshold);
  struct Acc {
    int active = 0, samples = 0, matched = 0, found = 0, identifiable = 0;
    std::vector<double> force, point;
  };
  std::vector<Acc> acc(nc);
  std::vector<int> true_body(nc, -1);
  for (int k = 0; k < n; ++k) {
    const mc::MultiEstimate& e = estimates[k];
    for (const auto& tc : truth[k].contacts) {
      if (tc.contact < 0 || tc.contact >= nc) continue;
      true_body[tc.contact] = tc.body;
      if (!(tc.f_W.norm() > threshold)) continue;
      Acc& a = acc[tc.contact];
      ++a.active;
      if (!e.detected) continue;
      ++a.samples;
      const ContactMatch& m = match[k][tc.contact];
      if (m.index < 0) {
        a.force.push_back(tc.f_W.norm());
        continue;
      }
      const mc::ContactEstimate& ec = e.contacts[m.index];
      a.force.push_back((ec.f_W - tc.f_W).norm());
      if (!m.on_link) continue;
      ++a.matched;
      a.identifiable += ec.identifiable ? 1 : 0;
      if (ec.point_on_mesh) {
        ++a.found;
        a.point.push_back((ec.p_BC - tc.p_BC).norm());
      }
    }
  }
  for (int c = 0; c < nc; ++c) {
    const Acc& a = acc[c];
    MultiContactMetrics cm;
    cm.contact = c;
    cm.name = contact_names[c];
    if (true_body[c] >= 0) cm.true_link = robot.bodies[true_body[c]].name;
    cm.active_samples = a.active;
    cm.samples = a.samples;
    cm.link_accuracy = ratio(a.matched, a.samples);
    cm.force_error = computeStat(a.force);
    cm.found_rate = ratio(a.found, a.samples);
    cm.point_error = computeStat(a.point);
    cm.identifiable_rate = ratio(a.identifiable, a.matched);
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

nlohmann::json toJson(const MultiMetrics& m) {
  nlohmann::json j;
  j["has_truth"] = m.has_truth;
  j["samples"] = m.samples;
  j["detected_samples"] = m.detected_samples;
  j["threshold_N"] = m.threshold;
  j["update_time_s"] = toJson(m.update_seconds);
  j["solve_time_s"] = toJson(m.solve_seconds);
  j["iterations"] = toJson(m.iterations);
  nlohmann::json statuses = nlohmann::json::object();
  for (const auto& [name, count] : m.statuses) statuses[name] = count;
  j["statuses"] = statuses;
  if (!m.has_truth) return j;
  j["count_accuracy"] = jsonNumber(m.count_accuracy);
  nlohmann::json changes = nlohmann::json::array();
  for (const auto& c : m.count_changes) {
    nlohmann::json o{
        {"sample", c.sample}, {"t", c.t}, {"from", c.from}, {"to", c.to}, {"followed", c.followed}};
    if (c.followed) o["delay_samples"] = c.delay_samples;
    changes.push_back(o);
  }
  j["count_changes"] = changes;
  nlohmann::json contacts = nlohmann::json::array();
  for (const auto& c : m.contacts)
    contacts.push_back({{"contact", c.contact},
                        {"name", c.name},
                        {"true_link", c.true_link},
                        {"active_samples", c.active_samples},
                        {"samples", c.samples},
                        {"link_accuracy", jsonNumber(c.link_accuracy)},
                        {"force_error_N", toJson(c.force_error)},
                        {"found_rate", jsonNumber(c.found_rate)},
                        {"point_error_m", toJson(c.point_error)},
                        {"identifiable_rate", jsonNumber(c.identifiable_rate)}});
  j["contacts"] = contacts;
  return j;
}

std::string metricsJsonString(const Metrics& metrics) { return toJson(metrics).dump(2); }

}  // namespace proprio
