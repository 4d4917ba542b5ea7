#pragma once
// Internal to the experiments library: the number formats and the text escape that the figures
// (plots.cpp, sweep_plots.cpp) and the summaries (runner.cpp, sweep_output.cpp) share, so that a
// number is written the same way in every SVG and every table.

#include <string>

namespace proprio::detail {

/// One decimal ("%.1f"): an SVG coordinate or length, px.
std::string svgNumber(double v);

/// The shortest form ("%g"): a tick label or a value in a figure's text.
std::string svgLabel(double v);

/// A figure's tick spacing: the smallest of 1, 2, 5 or 10 times the power of ten at or below raw
/// that is not below raw (raw: the span over the ticks wanted).
double tickStep(double raw);

/// `<`, `>` and `&` as XML entities: text inside an SVG element.
std::string svgEscape(const std::string& s);

/// The opening of a figure: the <svg> element of width x height px (sans-serif, 12 px), a white
/// background and the title (escaped, 15 px) centred at title_x, 22 px from the top.
std::string svgOpen(double width, double height, double title_x, const std::string& title);

/// A summary's cell: v * scale with `digits` decimals, "-" when v is not finite.
std::string fixedCell(double v, double scale, int digits);

}  // namespace proprio::detail
