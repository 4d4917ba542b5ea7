#include "format.h"

#include <cmath>
#include <cstdio>

namespace proprio::detail {

std::string svgNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

std::string svgLabel(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

double tickStep(double raw) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  return step;
}

std::string svgEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '&') {
      out += "&amp;";
    } else {
      out += c;
    }
  }
  return out;
}

std::string svgOpen(double width, double height, double title_x, const std::string& title) {
  return "<svg xmlns='http://www.w3.org/2000/svg' width='" + svgNumber(width) + "' height='" +
         svgNumber(height) + "' font-family='sans-serif' font-size='12'>\n" +
         "<rect width='100%' height='100%' fill='white'/>\n" + "<text x='" + svgNumber(title_x) +
         "' y='22' text-anchor='middle' font-size='15'>" + svgEscape(title) + "</text>\n";
}

std::string fixedCell(double v, double scale, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v * scale);
  return buf;
}

}  // namespace proprio::detail
