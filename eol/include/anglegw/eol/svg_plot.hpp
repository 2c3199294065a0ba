#pragma once
// A small SVG plot writer for the EOL report: line, point and bar series on linear axes with "nice"
// ticks, axis labels, a title and a legend; the output is a standalone SVG 1.1 document (no scripts,
// no external fonts or styles) that also works inlined in HTML. Debian offers no C++ plotting
// library without heavy dependencies (a GUI toolkit or a Python runtime), hence this.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace anglegw::eol::svg {

enum class Style : unsigned char { kLine, kPoints, kBars };

struct Series {
  std::string label;
  std::vector<double> x, y;  // same length; a NaN y breaks a line
  Style style = Style::kLine;
  std::string color;         // empty: the palette's next colour
  double width = 1.5;        // line width, point radius or bar width (x units for bars)
  double bar_shift = 0.0;    // bars: x offset (x units), to put groups side by side
};

struct Plot {
  std::string title;
  std::string x_label;  // with the unit, e.g. "reference angle (°)"
  std::string y_label;
  std::vector<Series> series;
  int width = 720;
  int height = 420;
  bool equal_aspect = false;  // same scale on both axes (Lissajous figures)
  bool log_y = false;         // logarithmic y axis (decades); values <= 0 are drawn at the bottom
  std::optional<std::pair<double, double>> x_range, y_range;  // default: from the data, padded
  std::size_t max_points = 4000;  // per series; longer series are decimated evenly
};

// The SVG document of `plot` (with the xmlns; no XML declaration, so it can be inlined).
[[nodiscard]] std::string render(const Plot& plot);
// Ticks covering [lo, hi]: steps of 1, 2 or 5 × 10^k, about `target` of them.
[[nodiscard]] std::vector<double> nice_ticks(double lo, double hi, int target = 6);
// XML text escape (& < > " ').
[[nodiscard]] std::string escape(std::string_view text);

}  // namespace anglegw::eol::svg
