// The sweep's figures as SVG text, in the style of plots.cpp: the CDF of the point error, success
// rate against contact count and against force magnitude, and the isolability map (the robot's
// links coloured by their isolation rate, drawn by robotPlotSvg).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "format.h"
#include "proprio/experiments/plots.h"
#include "sweep_internal.h"

namespace proprio::detail {

namespace {

const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                "#9467bd", "#8c564b", "#e377c2", "#17becf"};
const char* const kDashes[] = {"", "6,3", "2,3", "8,3,2,3"};

/// A plot frame: x in [x0, x1], y in [0, 1] as a percentage, a title and a legend.
struct Chart {
  double left = 70, top = 40, w = 560, h = 320;
  double x0 = 0, x1 = 1;
  std::string svg;

  double X(double x) const { return left + (x - x0) / (x1 - x0) * w; }
  double Y(double y) const { return top + h - y * h; }

  Chart(const std::string& title, const std::string& xlabel, const std::string& ylabel, double a,
        double b, const std::vector<double>& xticks)
      : x0(a), x1(b) {
    svg = svgOpen(left + w + 190, top + h + 60, left + w / 2, title);
    svg += "<rect x='" + svgNumber(left) + "' y='" + svgNumber(top) + "' width='" + svgNumber(w) +
           "' height='" + svgNumber(h) + "' fill='none' stroke='#444'/>\n";
    for (int i = 0; i <= 5; ++i) {
      const double y = Y(i / 5.0);
      svg += "<line x1='" + svgNumber(left) + "' y1='" + svgNumber(y) + "' x2='" +
             svgNumber(left + w) + "' y2='" + svgNumber(y) + "' stroke='#ddd'/><text x='" +
             svgNumber(left - 6) + "' y='" + svgNumber(y + 4) + "' text-anchor='end'>" +
             svgLabel(20.0 * i) + "</text>\n";
    }
    for (double t : xticks) {
      const double x = X(t);
      svg += "<line x1='" + svgNumber(x) + "' y1='" + svgNumber(top) + "' x2='" + svgNumber(x) +
             "' y2='" + svgNumber(top + h) + "' stroke='#eee'/><text x='" + svgNumber(x) + "' y='" +
             svgNumber(top + h + 16) + "' text-anchor='middle'>" + svgLabel(t) + "</text>\n";
    }
    svg += "<text x='" + svgNumber(left + w / 2) + "' y='" + svgNumber(top + h + 40) +
           "' text-anchor='middle'>" + xlabel + "</text>\n";
    svg += "<text x='" + svgNumber(left - 45) + "' y='" + svgNumber(top + h / 2) +
           "' text-anchor='middle' transform='rotate(-90 " + svgNumber(left - 45) + " " +
           svgNumber(top + h / 2) + ")'>" + ylabel + "</text>\n";
  }

  void line(const std::vector<std::pair<double, double>>& pts, const std::string& colour,
            const std::string& dash, bool markers) {
    std::string p;
    for (const auto& [x, y] : pts) p += svgNumber(X(x)) + "," + svgNumber(Y(y)) + " ";
    svg += "<polyline fill='none' stroke='" + colour + "' stroke-width='1.8'" +
           (dash.empty() ? "" : " stroke-dasharray='" + dash + "'") + " points='" + p + "'/>\n";
    if (markers)
      for (const auto& [x, y] : pts)
        svg += "<circle cx='" + svgNumber(X(x)) + "' cy='" + svgNumber(Y(y)) + "' r='3' fill='" +
               colour + "'/>\n";
  }

  void legend(int i, const std::string& text, const std::string& colour, const std::string& dash) {
    const double y = top + 10 + 18 * i, x = left + w + 14;
    svg += "<line x1='" + svgNumber(x) + "' y1='" + svgNumber(y) + "' x2='" + svgNumber(x + 24) +
           "' y2='" + svgNumber(y) + "' stroke='" + colour + "' stroke-width='1.8'" +
           (dash.empty() ? "" : " stroke-dasharray='" + dash + "'") + "/><text x='" +
           svgNumber(x + 30) + "' y='" + svgNumber(y + 4) + "'>" + text + "</text>\n";
  }

  std::string done() { return svg + "</svg>\n"; }
};

std::vector<double> ticks(double lo, double hi) {
  const double step = tickStep((hi - lo) / 8.0);
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9; v += step) t.push_back(v);
  return t;
}

size_t indexOf(const std::vector<std::string>& v, const std::string& s) {
  return static_cast<size_t>(std::find(v.begin(), v.end(), s) - v.begin());
}

bool valid(const SweepRow& r) { return r.cause != "invalid_trial"; }

}  // namespace

std::string pointErrorCdfSvg(const std::vector<SweepRow>& rows,
                             const std::vector<std::string>& estimators) {
  std::map<std::pair<int, std::string>, std::vector<double>> errors;
  std::map<std::pair<int, std::string>, int> total;
  std::vector<double> all;
  for (const auto& r : rows) {
    if (!valid(r)) continue;
    ++total[{r.count, r.estimator}];
    if (std::isfinite(r.point_error)) {
      errors[{r.count, r.estimator}].push_back(1e3 * r.point_error);
      all.push_back(1e3 * r.point_error);
    }
  }
  std::sort(all.begin(), all.end());
  double xmax = all.empty() ? 10.0 : all[std::min(all.size() - 1, all.size() * 99 / 100)];
  xmax = std::max(1.0, xmax * 1.1);
  Chart c("Point error, cumulative (share of all contacts; failures never arrive)",
          "point error (mm)", "contacts within (%)", 0.0, xmax, ticks(0.0, xmax));
  int legend = 0;
  std::set<int> counts;
  for (const auto& [key, n] : total) counts.insert(key.first);
  for (int count : counts)
    for (const auto& e : estimators) {
      const auto it = total.find({count, e});
      if (it == total.end()) continue;
      std::vector<double> v = errors[{count, e}];
      std::sort(v.begin(), v.end());
      std::vector<std::pair<double, double>> pts{{0.0, 0.0}};
      const double n = it->second;
      for (size_t i = 0; i < v.size(); ++i) {
        const double x = std::min(v[i], xmax);
        pts.emplace_back(x, i / n);
        pts.emplace_back(x, (i + 1) / n);
      }
      pts.emplace_back(xmax, v.size() / n);
      const std::string colour = kColours[indexOf(estimators, e) % 8];
      const std::string dash = kDashes[(count - 1) % 4];
      c.line(pts, colour, dash, false);
      c.legend(legend++, e + ", " + std::to_string(count) + " contact(s)", colour, dash);
    }
  return c.done();
}

std::string successByCountSvg(const std::vector<SweepRow>& rows,
                              const std::vector<std::string>& estimators) {
  std::map<std::string, std::map<int, std::pair<int, int>>> m;  // estimator -> count -> found/n
  int lo = 1, hi = 1;
  for (const auto& r : rows) {
    if (!valid(r)) continue;
    auto& v = m[r.estimator][r.count];
    ++v.second;
    v.first += r.found;
    hi = std::max(hi, r.count);
  }
  Chart c("Success (point found on the true link) against contact count", "contacts per trial",
          "found (%)", lo - 0.5, hi + 0.5, ticks(lo, hi));
  int legend = 0;
  for (const auto& e : estimators) {
    if (!m.count(e)) continue;
    std::vector<std::pair<double, double>> pts;
    for (const auto& [count, v] : m[e])
      pts.emplace_back(count, static_cast<double>(v.first) / v.second);
    const std::string colour = kColours[indexOf(estimators, e) % 8];
    c.line(pts, colour, "", true);
    c.legend(legend++, e, colour, "");
  }
  return c.done();
}

std::string successByForceSvg(const std::vector<SweepRow>& rows,
                              const std::vector<std::string>& estimators, double f_min,
                              double f_max) {
  const int bins = 8;
  if (!(f_max > f_min)) f_max = f_min + 1.0;
  std::map<std::string, std::vector<std::pair<int, int>>> m;
  for (const auto& r : rows) {
    if (!valid(r) || r.link.empty()) continue;
    auto& v = m[r.estimator];
    v.resize(bins);
    const double f = r.f_W.norm();
    const int b = std::clamp(static_cast<int>((f - f_min) / (f_max - f_min) * bins), 0, bins - 1);
    ++v[b].second;
    v[b].first += r.found;
  }
  Chart c("Success (point found on the true link) against force magnitude", "force (N)",
          "found (%)", f_min, f_max, ticks(f_min, f_max));
  int legend = 0;
  for (const auto& e : estimators) {
    if (!m.count(e)) continue;
    std::vector<std::pair<double, double>> pts;
    for (int b = 0; b < bins; ++b)
      if (m[e][b].second > 0)
        pts.emplace_back(f_min + (b + 0.5) * (f_max - f_min) / bins,
                         static_cast<double>(m[e][b].first) / m[e][b].second);
    const std::string colour = kColours[indexOf(estimators, e) % 8];
    c.line(pts, colour, "", true);
    c.legend(legend++, e, colour, "");
  }
  return c.done();
}

std::string isolabilitySvg(const RobotModel& robot, const std::vector<SweepRow>& rows,
                           const std::string& estimator) {
  const std::map<std::string, double> rates = isolationRates(rows, estimator);
  RobotPlotData d;
  d.title = "Isolability map (" + estimator + "): isolation rate per link";
  d.q = Eigen::VectorXd::Zero(robot.dof());
  d.X_WB.translation().z() = 0.0;
  d.body_fill.assign(robot.bodies.size(), "");
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const auto it = rates.find(robot.bodies[b].name);
    if (it == rates.end()) continue;
    // Red (0 %) through yellow to green (100 %).
    const double rate = it->second;
    const int red = static_cast<int>(std::lround(rate < 0.5 ? 215 : 215 - (rate - 0.5) * 2 * 170));
    const int green = static_cast<int>(std::lround(rate < 0.5 ? 48 + rate * 2 * 160 : 208));
    char buf[16];
    std::snprintf(buf, sizeof(buf), "#%02x%02x40", red, green);
    d.body_fill[b] = buf;
  }
  d.caption = {
      "links coloured by the share of their contacts isolated to them: red 0 %, yellow "
      "50 %, green 100 %;",
      "grey: no contact drawn on the link (zero posture shown)"};
  return robotPlotSvg(robot, d);
}

}  // namespace proprio::detail
