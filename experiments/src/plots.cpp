#include "proprio/experiments/plots.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "format.h"

namespace proprio {

namespace {

using detail::svgEscape;
using detail::svgLabel;
using detail::svgNumber;

std::vector<double> niceTicks(double lo, double hi, int target) {
  const double span = hi - lo;
  if (!(span > 0)) return {lo};
  const double step = detail::tickStep(span / target);
  std::vector<double> ticks;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step)
    ticks.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return ticks;
}

/// A rectangle of the canvas and the data range it shows.
struct Panel {
  double x0, y0, w, h;  // px
  double t0, t1, v0, v1;
  double X(double t) const { return x0 + (t - t0) / (t1 - t0) * w; }
  double Y(double v) const { return y0 + h - (v - v0) / (v1 - v0) * h; }
};

void axes(std::string* svg, const Panel& p, const std::string& ylabel, bool xlabels) {
  *svg += "<rect x='" + svgNumber(p.x0) + "' y='" + svgNumber(p.y0) + "' width='" + svgNumber(p.w) +
          "' height='" + svgNumber(p.h) + "' fill='none' stroke='#444'/>\n";
  for (double v : niceTicks(p.v0, p.v1, 5)) {
    const double y = p.Y(v);
    *svg += "<line x1='" + svgNumber(p.x0) + "' y1='" + svgNumber(y) + "' x2='" +
            svgNumber(p.x0 + p.w) + "' y2='" + svgNumber(y) + "' stroke='#ddd'/><text x='" +
            svgNumber(p.x0 - 6) + "' y='" + svgNumber(y + 4) + "' text-anchor='end'>" +
            svgLabel(v) + "</text>\n";
  }
  for (double t : niceTicks(p.t0, p.t1, 10)) {
    const double x = p.X(t);
    *svg += "<line x1='" + svgNumber(x) + "' y1='" + svgNumber(p.y0) + "' x2='" + svgNumber(x) +
            "' y2='" + svgNumber(p.y0 + p.h) + "' stroke='#eee'/>";
    if (xlabels)
      *svg += "<text x='" + svgNumber(x) + "' y='" + svgNumber(p.y0 + p.h + 16) +
              "' text-anchor='middle'>" + svgLabel(t) + "</text>";
    *svg += "\n";
  }
  *svg += "<text x='" + svgNumber(p.x0 - 48) + "' y='" + svgNumber(p.y0 + p.h / 2) +
          "' text-anchor='middle' transform='rotate(-90 " + svgNumber(p.x0 - 48) + " " +
          svgNumber(p.y0 + p.h / 2) + ")'>" + svgEscape(ylabel) + "</text>\n";
}

/// A polyline of v(t), decimated to the min and max of each pixel column.
void series(std::string* svg, const Panel& p, const std::vector<double>& t,
            const std::vector<double>& v, const std::string& style) {
  if (t.empty()) return;
  std::string pts;
  const int columns = std::max(1, static_cast<int>(p.w));
  const size_t n = t.size();
  auto add = [&](size_t k) { pts += svgNumber(p.X(t[k])) + "," + svgNumber(p.Y(v[k])) + " "; };
  if (n <= static_cast<size_t>(2 * columns)) {
    for (size_t k = 0; k < n; ++k) add(k);
  } else {
    size_t k = 0;
    for (int c = 0; c < columns && k < n; ++c) {
      const double t_end = p.t0 + (c + 1) * (p.t1 - p.t0) / columns;
      size_t lo = k, hi = k, first = k;
      while (k < n && (t[k] <= t_end || c == columns - 1)) {
        if (v[k] < v[lo]) lo = k;
        if (v[k] > v[hi]) hi = k;
        ++k;
      }
      if (k == first) continue;
      add(std::min(lo, hi));
      if (lo != hi) add(std::max(lo, hi));
    }
  }
  *svg += "<polyline fill='none' " + style + " points='" + pts + "'/>\n";
}

/// Runs of equal body index as lane rectangles.
void laneRects(std::string* svg, const Panel& p, const std::vector<double>& t,
               const std::vector<int>& body, const std::map<int, int>& row_of, double row_h,
               double inset, const std::string& fill) {
  const size_t n = t.size();
  const double dt = n > 1 ? (t.back() - t.front()) / static_cast<double>(n - 1) : 0.0;
  size_t k = 0;
  while (k < n) {
    const int b = body[k];
    size_t e = k;
    while (e + 1 < n && body[e + 1] == b) ++e;
    if (b >= 0) {
      const int row = row_of.at(b);
      const double x0 = p.X(t[k]), x1 = p.X(t[e] + dt);
      *svg += "<rect x='" + svgNumber(x0) + "' y='" + svgNumber(p.y0 + row * row_h + inset) +
              "' width='" + svgNumber(std::max(0.5, x1 - x0)) + "' height='" +
              svgNumber(row_h - 2 * inset) + "' fill='" + fill + "'/>\n";
    }
    k = e + 1;
  }
}

/// Andrew's monotone chain: convex hull of 2-D points, counter-clockwise.
std::vector<Eigen::Vector2d> hull2d(std::vector<Eigen::Vector2d> pts) {
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (pts.size() < 3) return pts;
  std::vector<Eigen::Vector2d> h(2 * pts.size());
  size_t k = 0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

}  // namespace

std::string forcePlotSvg(const RobotModel& robot, const ForcePlotData& d) {
  const bool truth = !d.f_true_W.empty();
  const size_t n = d.t.size();
  std::vector<double> norm_est(n), norm_true(truth ? n : 0);
  double vmax = d.threshold, cmin = 0.0, cmax = 0.0;
  for (size_t k = 0; k < n; ++k) {
    norm_est[k] = d.f_est_W[k].norm();
    vmax = std::max(vmax, norm_est[k]);
    cmin = std::min(cmin, d.f_est_W[k].minCoeff());
    cmax = std::max(cmax, d.f_est_W[k].maxCoeff());
    if (truth) {
      norm_true[k] = d.f_true_W[k].norm();
      vmax = std::max(vmax, norm_true[k]);
      cmin = std::min(cmin, d.f_true_W[k].minCoeff());
      cmax = std::max(cmax, d.f_true_W[k].maxCoeff());
    }
  }
  // Lane rows: every link that appears, true links first.
  std::map<int, int> row_of;
  std::vector<int> rows;
  for (const auto* v : {&d.body_true, &d.body_est})
    for (int b : *v)
      if (b >= 0 && !row_of.count(b)) {
        row_of[b] = static_cast<int>(rows.size());
        rows.push_back(b);
      }
  const double row_h = 22.0;
  const double W = 1000, left = 170, right = 20, pw = W - left - right;
  const double t0 = n ? d.t.front() : 0.0, t1 = n > 1 ? d.t.back() : t0 + 1.0;
  const Panel p1{left, 40, pw, 200, t0, t1, 0.0, std::max(1.0, vmax * 1.1)};
  const double cpad = std::max(1.0, 0.1 * (cmax - cmin));
  const Panel p2{left, 270, pw, 170, t0, t1, cmin - cpad, cmax + cpad};
  const Panel p3{left, 470, pw, std::max(row_h, row_h * rows.size()), t0, t1, 0.0, 1.0};
  const double H = p3.y0 + p3.h + 60;

  std::string svg = detail::svgOpen(W, H, W / 2, d.title);
  axes(&svg, p1, "|f| (N)", false);
  if (truth) series(&svg, p1, d.t, norm_true, "stroke='#2ca02c' stroke-width='4' opacity='0.5'");
  series(&svg, p1, d.t, norm_est, "stroke='#1f4e9c' stroke-width='1.3'");
  svg += "<line x1='" + svgNumber(p1.x0) + "' y1='" + svgNumber(p1.Y(d.threshold)) + "' x2='" +
         svgNumber(p1.x0 + p1.w) + "' y2='" + svgNumber(p1.Y(d.threshold)) +
         "' stroke='#d62728' stroke-dasharray='6,4'/>\n";
  svg += "<text x='" + svgNumber(p1.x0 + 8) + "' y='" + svgNumber(p1.y0 + 16) +
         "'><tspan fill='#1f4e9c'>estimated</tspan>" +
         (truth ? "  <tspan fill='#2ca02c'>true</tspan>" : "") +
         "  <tspan fill='#d62728'>threshold " + svgLabel(d.threshold) + " N</tspan></text>\n";

  axes(&svg, p2, "f (N), world", false);
  const char* colors[3] = {"#d62728", "#2ca02c", "#1f77b4"};
  for (int i = 0; i < 3; ++i) {
    std::vector<double> v(n);
    for (size_t k = 0; k < n; ++k) v[k] = d.f_est_W[k][i];
    series(&svg, p2, d.t, v, std::string("stroke='") + colors[i] + "' stroke-width='1.2'");
    if (truth) {
      for (size_t k = 0; k < n; ++k) v[k] = d.f_true_W[k][i];
      series(&svg, p2, d.t, v,
             std::string("stroke='") + colors[i] + "' stroke-width='1' stroke-dasharray='5,3'");
    }
  }
  svg += "<text x='" + svgNumber(p2.x0 + 8) + "' y='" + svgNumber(p2.y0 + 16) +
         "'><tspan fill='#d62728'>fx</tspan> <tspan fill='#2ca02c'>fy</tspan> <tspan "
         "fill='#1f77b4'>fz</tspan>  (estimated solid" +
         std::string(truth ? ", true dashed" : "") + ")</text>\n";

  svg += "<rect x='" + svgNumber(p3.x0) + "' y='" + svgNumber(p3.y0) + "' width='" +
         svgNumber(p3.w) + "' height='" + svgNumber(p3.h) + "' fill='none' stroke='#444'/>\n";
  for (size_t r = 0; r < rows.size(); ++r)
    svg += "<text x='" + svgNumber(p3.x0 - 6) + "' y='" + svgNumber(p3.y0 + (r + 0.5) * row_h + 4) +
           "' text-anchor='end'>" + svgEscape(robot.bodies[rows[r]].name) + "</text>\n";
  if (truth) laneRects(&svg, p3, d.t, d.body_true, row_of, row_h, 1.0, "#b7e4b7");
  laneRects(&svg, p3, d.t, d.body_est, row_of, row_h, 7.0, "#1f4e9c");
  for (double t : niceTicks(t0, t1, 10))
    svg += "<text x='" + svgNumber(p3.X(t)) + "' y='" + svgNumber(p3.y0 + p3.h + 16) +
           "' text-anchor='middle'>" + svgLabel(t) + "</text>\n";
  svg += "<text x='" + svgNumber(p3.x0 + p3.w / 2) + "' y='" + svgNumber(p3.y0 + p3.h + 36) +
         "' text-anchor='middle'>t (s); link lane: isolated (dark)" +
         std::string(truth ? " over true (pale)" : "") + "</text>\n";
  svg += "</svg>\n";
  return svg;
}

std::string multiForcePlotSvg(const RobotModel& robot, const MultiForcePlotData& d) {
  const size_t n = d.t.size();
  const bool truth = !d.count_true.empty();
  const double W = 1000, left = 170, right = 20, pw = W - left - right;
  const double t0 = n ? d.t.front() : 0.0, t1 = n > 1 ? d.t.back() : t0 + 1.0;
  int cmax = 1;
  for (int c : d.count_est) cmax = std::max(cmax, c);
  for (int c : d.count_true) cmax = std::max(cmax, c);
  const Panel pc{left, 40, pw, 90, t0, t1, 0.0, cmax + 0.5};
  const double lane_h = 110, strip_h = 16, gap = 44;
  const double H = pc.y0 + pc.h + gap + d.lanes.size() * (lane_h + strip_h + gap) + 30;
  std::string svg = detail::svgOpen(W, H, W / 2, d.title);
  axes(&svg, pc, "contacts", false);
  auto toDouble = [](const std::vector<int>& v) { return std::vector<double>(v.begin(), v.end()); };
  if (truth)
    series(&svg, pc, d.t, toDouble(d.count_true),
           "stroke='#2ca02c' stroke-width='4' opacity='0.5'");
  series(&svg, pc, d.t, toDouble(d.count_est), "stroke='#1f4e9c' stroke-width='1.3'");
  svg += "<text x='" + svgNumber(pc.x0 + 8) + "' y='" + svgNumber(pc.y0 + 16) +
         "'><tspan fill='#1f4e9c'>estimated count</tspan>" +
         (truth ? "  <tspan fill='#2ca02c'>true count</tspan>" : "") + "</text>\n";
  double y = pc.y0 + pc.h + gap;
  for (const ContactLane& lane : d.lanes) {
    double vmax = d.threshold;
    for (double v : lane.f_est) vmax = std::max(vmax, v);
    for (double v : lane.f_true) vmax = std::max(vmax, v);
    const Panel p{left, y, pw, lane_h, t0, t1, 0.0, std::max(1.0, vmax * 1.1)};
    axes(&svg, p, "|f| (N)", false);
    svg += "<text x='" + svgNumber(p.x0) + "' y='" + svgNumber(p.y0 - 6) + "'>" +
           svgEscape(lane.label) + "</text>\n";
    if (!lane.f_true.empty())
      series(&svg, p, d.t, lane.f_true, "stroke='#2ca02c' stroke-width='4' opacity='0.5'");
    series(&svg, p, d.t, lane.f_est, "stroke='#1f4e9c' stroke-width='1.3'");
    svg += "<line x1='" + svgNumber(p.x0) + "' y1='" + svgNumber(p.Y(d.threshold)) + "' x2='" +
           svgNumber(p.x0 + p.w) + "' y2='" + svgNumber(p.Y(d.threshold)) +
           "' stroke='#d62728' stroke-dasharray='6,4'/>\n";
    // The link strip: one row; every body of the lane gets the row.
    const Panel ps{left, y + lane_h + 2, pw, strip_h, t0, t1, 0.0, 1.0};
    svg += "<rect x='" + svgNumber(ps.x0) + "' y='" + svgNumber(ps.y0) + "' width='" +
           svgNumber(ps.w) + "' height='" + svgNumber(ps.h) + "' fill='none' stroke='#444'/>\n";
    std::map<int, int> row_of;
    std::vector<int> right_est(n, -1), wrong_est(n, -1);
    for (size_t k = 0; k < n; ++k) {
      const int b = lane.body_est[k];
      if (b < 0) continue;
      row_of[b] = 0;
      const bool right_link = lane.body_true.empty() || b == lane.body_true[k];
      (right_link ? right_est : wrong_est)[k] = b;
    }
    for (int b : lane.body_true)
      if (b >= 0) row_of[b] = 0;
    if (!lane.body_true.empty())
      laneRects(&svg, ps, d.t, lane.body_true, row_of, strip_h, 0.0, "#d9efd9");
    laneRects(&svg, ps, d.t, right_est, row_of, strip_h, 4.0, "#2ca02c");
    laneRects(&svg, ps, d.t, wrong_est, row_of, strip_h, 4.0, "#ff7f0e");
    std::string links;
    std::map<int, int> seen;
    for (int b : lane.body_est)
      if (b >= 0) ++seen[b];
    for (const auto& [b, count] : seen)
      links += (links.empty() ? "" : ", ") + robot.bodies[b].name + " " +
               svgLabel(std::round(1000.0 * count / std::max<size_t>(1, n)) / 10.0) + "%";
    svg += "<text x='" + svgNumber(ps.x0 - 6) + "' y='" + svgNumber(ps.y0 + 12) +
           "' text-anchor='end'>link</text><text x='" + svgNumber(ps.x0) + "' y='" +
           svgNumber(ps.y0 + ps.h + 14) + "' fill='#555'>estimated on (share of all samples): " +
           svgEscape(links.empty() ? "-" : links) + "</text>\n";
    y += lane_h + strip_h + gap;
  }
  for (double t : niceTicks(t0, t1, 10))
    svg += "<text x='" + svgNumber(pc.X(t)) + "' y='" + svgNumber(H - 14) +
           "' text-anchor='middle'>" + svgLabel(t) + "</text>\n";
  svg += "<text x='" + svgNumber(W - right) + "' y='" + svgNumber(H - 2) +
         "' text-anchor='end'>t (s); force: estimated (blue)" +
         std::string(truth ? " over true (pale green)" : "") +
         "; link strip: on the true link (green), on another (orange)</text>\n";
  svg += "</svg>\n";
  return svg;
}

std::string robotPlotSvg(const RobotModel& robot, const RobotPlotData& d) {
  const std::vector<Eigen::Isometry3d> X_BBi = robot.bodyPosesInRoot(d.q);
  struct Shape {
    int body;
    std::vector<Eigen::Vector3d> p_W;
    Eigen::Vector3d centre;
  };
  std::vector<Shape> shapes;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const TriangleMesh& m =
        robot.bodies[b].hull_B.empty() ? robot.bodies[b].mesh_B : robot.bodies[b].hull_B;
    if (m.vertices.empty()) continue;
    Shape s{static_cast<int>(b), {}, Eigen::Vector3d::Zero()};
    const Eigen::Isometry3d X_WBi = d.X_WB * X_BBi[b];
    const size_t stride = std::max<size_t>(1, m.vertices.size() / 400);
    for (size_t i = 0; i < m.vertices.size(); i += stride) {
      const Eigen::Vector3d p = X_WBi * m.vertices[i];
      s.p_W.push_back(p);
      s.centre += p;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    s.centre /= static_cast<double>(s.p_W.size());
    shapes.push_back(std::move(s));
  }
  if (shapes.empty()) lo.setConstant(-1.0), hi.setConstant(1.0);
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.25);
  lo -= margin;
  hi += margin;
  // Panels: front (screen right = +y, up = +z; nearer = larger x) and side (right = +x; nearer =
  // smaller y).
  struct View {
    std::string name;
    int axis_x;
    double depth_sign;
    int depth_axis;
  };
  const View views[2] = {{"front (looking along -x)", 1, 1.0, 0},
                         {"side (looking along +y)", 0, -1.0, 1}};
  const double panel_h = 560.0;
  const double scale = panel_h / (hi.z() - lo.z());
  const double w0 = (hi.y() - lo.y()) * scale, w1 = (hi.x() - lo.x()) * scale;
  const double W = w0 + w1 + 60, H = panel_h + 110;
  std::string svg = detail::svgOpen(W, H, W / 2, d.title);
  const std::set<int> est(d.estimated_bodies.begin(), d.estimated_bodies.end());
  const std::set<int> tru(d.true_bodies.begin(), d.true_bodies.end());
  double x_off = 20.0;
  for (int v = 0; v < 2; ++v) {
    const View& view = views[v];
    const double y_off = 40.0;
    const double xmin = view.axis_x == 1 ? lo.y() : lo.x();
    auto sx = [&](const Eigen::Vector3d& p) { return x_off + (p[view.axis_x] - xmin) * scale; };
    auto sy = [&](const Eigen::Vector3d& p) { return y_off + (hi.z() - p.z()) * scale; };
    const double pw = v == 0 ? w0 : w1;
    svg += "<rect x='" + svgNumber(x_off) + "' y='" + svgNumber(y_off) + "' width='" +
           svgNumber(pw) + "' height='" + svgNumber(panel_h) + "' fill='none' stroke='#bbb'/>\n";
    svg += "<text x='" + svgNumber(x_off + pw / 2) + "' y='" + svgNumber(y_off + panel_h + 18) +
           "' text-anchor='middle'>" + view.name + "</text>\n";
    // Floor line z = 0.
    svg += "<line x1='" + svgNumber(x_off) + "' y1='" + svgNumber(y_off + hi.z() * scale) +
           "' x2='" + svgNumber(x_off + pw) + "' y2='" + svgNumber(y_off + hi.z() * scale) +
           "' stroke='#999'/>\n";
    std::vector<const Shape*> order;
    for (const auto& s : shapes) order.push_back(&s);
    std::sort(order.begin(), order.end(), [&](const Shape* a, const Shape* b) {
      return view.depth_sign * a->centre[view.depth_axis] <
             view.depth_sign * b->centre[view.depth_axis];
    });
    for (const Shape* s : order) {
      std::vector<Eigen::Vector2d> pts;
      for (const auto& p : s->p_W) pts.emplace_back(sx(p), sy(p));
      std::string poly;
      for (const auto& p : hull2d(pts)) poly += svgNumber(p.x()) + "," + svgNumber(p.y()) + " ";
      const bool e = est.count(s->body) > 0, t = tru.count(s->body) > 0;
      const size_t b = static_cast<size_t>(s->body);
      const std::string fill = b < d.body_fill.size() && !d.body_fill[b].empty() ? d.body_fill[b]
                               : e                                               ? "#f6b26b"
                                                                                 : "#d9d9d9";
      svg += "<polygon points='" + poly + "' fill='" + fill + "' stroke='" +
             (t ? "#2ca02c" : "#666") + "' stroke-width='" + (t ? "2" : "0.6") +
             "' stroke-linejoin='round'><title>" + svgEscape(robot.bodies[s->body].name) +
             "</title></polygon>\n";
    }
    for (const auto& l : d.lines) {
      const Eigen::Vector3d c = l.point_found ? l.p_WC : l.p_W;
      const Eigen::Vector3d a = c - 0.4 * l.d_W, b = c + 0.4 * l.d_W;
      svg += "<line x1='" + svgNumber(sx(a)) + "' y1='" + svgNumber(sy(a)) + "' x2='" +
             svgNumber(sx(b)) + "' y2='" + svgNumber(sy(b)) +
             "' stroke='#1f4e9c' stroke-width='1' opacity='0.6'/>\n";
      if (l.point_found)
        svg += "<circle cx='" + svgNumber(sx(l.p_WC)) + "' cy='" + svgNumber(sy(l.p_WC)) +
               "' r='3' fill='#d62728'/>\n";
    }
    for (const auto& p : d.true_points_W) {
      const double x = sx(p), y = sy(p);
      svg += "<path d='M" + svgNumber(x - 5) + "," + svgNumber(y - 5) + "L" + svgNumber(x + 5) +
             "," + svgNumber(y + 5) + "M" + svgNumber(x - 5) + "," + svgNumber(y + 5) + "L" +
             svgNumber(x + 5) + "," + svgNumber(y - 5) + "' stroke='#2ca02c' stroke-width='2'/>\n";
    }
    x_off += pw + 20.0;
  }
  if (!d.caption.empty()) {
    for (size_t i = 0; i < d.caption.size() && i < 2; ++i)
      svg += "<text x='20' y='" + svgNumber(H - 30 + 18 * i) + "'>" + svgEscape(d.caption[i]) +
             "</text>\n";
    return svg + "</svg>\n";
  }
  svg += "<text x='20' y='" + svgNumber(H - 30) +
         "'>lines of action (blue), contact points found (red dots), true points (green "
         "crosses);</text>\n<text x='20' y='" +
         svgNumber(H - 12) + "'>isolated link filled orange, true link outlined green</text>\n";
  svg += "</svg>\n";
  return svg;
}

}  // namespace proprio
