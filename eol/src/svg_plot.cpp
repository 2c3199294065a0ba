#include "anglegw/eol/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace anglegw::eol::svg {

namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf"};

std::string num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f", v);
  return buffer;
}

std::string tick_label(double v, double step) {
  char buffer[32];
  if (std::fabs(v) < step * 1e-6) return "0";
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  if (std::fabs(v) >= 1e6 || (std::fabs(v) > 0 && std::fabs(v) < 1e-4)) std::snprintf(buffer, sizeof buffer, "%.3g", v);
  else std::snprintf(buffer, sizeof buffer, "%.*f", std::clamp(decimals, 0, 8), v);
  return buffer;
}

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  void finish(bool pad) {
    if (!(lo <= hi)) lo = 0.0, hi = 1.0;
    if (hi - lo < 1e-12 * std::max(1.0, std::fabs(hi))) {
      const double d = std::max(std::fabs(lo) * 0.1, 1e-9);
      lo -= d;
      hi += d;
    } else if (pad) {
      const double d = 0.04 * (hi - lo);
      lo -= d;
      hi += d;
    }
  }
};

}  // namespace

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double raw = (hi - lo) / std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double v = first; v <= hi + step * 1e-9 && ticks.size() < 100; v += step) ticks.push_back(v);
  return ticks;
}

std::string render(const Plot& plot) {
  const double w = plot.width, h = plot.height;
  const double left = 78, right = 20, top = plot.title.empty() ? 20 : 42, bottom = 56;
  double pw = w - left - right, ph = h - top - bottom;

  // Log axis: everything below in decades (log10), the tick labels back in linear units.
  const auto ty = [&](double y) { return plot.log_y ? std::log10(std::max(y, 1e-12)) : y; };
  Range xr, yr;
  for (const Series& s : plot.series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      xr.add(s.x[i] + (s.style == Style::kBars ? s.bar_shift : 0.0));
      if (!plot.log_y || s.y[i] > 0.0) yr.add(ty(s.y[i]));
      if (s.style == Style::kBars && !plot.log_y) yr.add(0.0);
    }
  }
  xr.finish(true);
  yr.finish(true);
  if (plot.log_y) {
    yr.lo = std::floor(yr.lo);
    yr.hi = std::ceil(yr.hi);
    if (yr.hi - yr.lo < 1.0) yr.hi = yr.lo + 1.0;
  }
  if (plot.x_range) xr = {plot.x_range->first, plot.x_range->second};
  if (plot.y_range) yr = {ty(plot.y_range->first), ty(plot.y_range->second)};
  double ox = left, oy = top;
  if (plot.equal_aspect) {  // one scale for both axes: widen the narrower range
    const double sx = pw / (xr.hi - xr.lo), sy = ph / (yr.hi - yr.lo);
    if (sx > sy) {
      const double c = 0.5 * (xr.lo + xr.hi), half = 0.5 * pw / sy;
      xr.lo = c - half;
      xr.hi = c + half;
    } else {
      const double c = 0.5 * (yr.lo + yr.hi), half = 0.5 * ph / sx;
      yr.lo = c - half;
      yr.hi = c + half;
    }
  }
  const auto px = [&](double x) { return ox + (x - xr.lo) / (xr.hi - xr.lo) * pw; };
  const auto py = [&](double y) { return oy + ph - (y - yr.lo) / (yr.hi - yr.lo) * ph; };

  std::string out;
  out.reserve(64 * 1024);
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + num(w) + "\" height=\"" + num(h) +
         "\" viewBox=\"0 0 " + num(w) + " " + num(h) + "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"13\">\n";
  out += "<title>" + escape(plot.title) + "</title>\n";
  out += "<rect x=\"0\" y=\"0\" width=\"" + num(w) + "\" height=\"" + num(h) + "\" fill=\"#ffffff\"/>\n";
  if (!plot.title.empty())
    out += "<text x=\"" + num(w / 2) + "\" y=\"24\" text-anchor=\"middle\" font-size=\"16\" font-weight=\"bold\">" +
           escape(plot.title) + "</text>\n";
  // Grid and ticks.
  out += "<g stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
  const auto xt = nice_ticks(xr.lo, xr.hi, 7);
  std::vector<double> yt;
  if (plot.log_y) {
    for (double d = yr.lo; d <= yr.hi + 1e-9; d += 1.0) yt.push_back(d);
  } else {
    yt = nice_ticks(yr.lo, yr.hi, 6);
  }
  for (double t : xt) out += "<line x1=\"" + num(px(t)) + "\" y1=\"" + num(oy) + "\" x2=\"" + num(px(t)) + "\" y2=\"" + num(oy + ph) + "\"/>\n";
  for (double t : yt) out += "<line x1=\"" + num(ox) + "\" y1=\"" + num(py(t)) + "\" x2=\"" + num(ox + pw) + "\" y2=\"" + num(py(t)) + "\"/>\n";
  out += "</g>\n";
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
  out += "<g fill=\"#333333\">\n";
  for (double t : xt)
    out += "<text x=\"" + num(px(t)) + "\" y=\"" + num(oy + ph + 18) + "\" text-anchor=\"middle\">" +
           escape(tick_label(t, xstep)) + "</text>\n";
  for (double t : yt)
    out += "<text x=\"" + num(ox - 6) + "\" y=\"" + num(py(t) + 4) + "\" text-anchor=\"end\">" +
           escape(plot.log_y ? tick_label(std::pow(10.0, t), std::pow(10.0, t)) : tick_label(t, ystep)) + "</text>\n";
  out += "</g>\n";
  out += "<rect x=\"" + num(ox) + "\" y=\"" + num(oy) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) +
         "\" fill=\"none\" stroke=\"#333333\" stroke-width=\"1\"/>\n";
  out += "<text x=\"" + num(ox + pw / 2) + "\" y=\"" + num(h - 12) + "\" text-anchor=\"middle\">" + escape(plot.x_label) + "</text>\n";
  out += "<text x=\"18\" y=\"" + num(oy + ph / 2) + "\" text-anchor=\"middle\" transform=\"rotate(-90 18 " +
         num(oy + ph / 2) + ")\">" + escape(plot.y_label) + "</text>\n";
  // Series, clipped to the plot area.
  static int clip_counter = 0;
  const std::string clip = "clip" + std::to_string(++clip_counter);
  out += "<defs><clipPath id=\"" + clip + "\"><rect x=\"" + num(ox) + "\" y=\"" + num(oy) + "\" width=\"" + num(pw) +
         "\" height=\"" + num(ph) + "\"/></clipPath></defs>\n";
  out += "<g clip-path=\"url(#" + clip + ")\">\n";
  std::size_t colour_index = 0;
  std::vector<std::string> colours;
  for (const Series& s : plot.series) {
    const std::string colour = s.color.empty() ? kPalette[colour_index++ % std::size(kPalette)] : s.color;
    colours.push_back(colour);
    const std::size_t n = std::min(s.x.size(), s.y.size());
    const std::size_t stride = plot.max_points > 0 && n > plot.max_points ? (n + plot.max_points - 1) / plot.max_points : 1;
    if (s.style == Style::kLine) {
      std::string points;
      const auto flush = [&]() {
        if (!points.empty())
          out += "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"" + num(s.width) +
                 "\" stroke-linejoin=\"round\" points=\"" + points + "\"/>\n";
        points.clear();
      };
      for (std::size_t i = 0; i < n; i += stride) {
        if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) {
          flush();
          continue;
        }
        points += num(px(s.x[i])) + "," + num(py(ty(s.y[i]))) + " ";
      }
      flush();
    } else if (s.style == Style::kPoints) {
      out += "<g fill=\"" + colour + "\">\n";
      for (std::size_t i = 0; i < n; i += stride) {
        if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) continue;
        out += "<circle cx=\"" + num(px(s.x[i])) + "\" cy=\"" + num(py(ty(s.y[i]))) + "\" r=\"" + num(s.width) + "\"/>\n";
      }
      out += "</g>\n";
    } else {
      out += "<g fill=\"" + colour + "\">\n";
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.y[i])) continue;
        const double x0 = px(s.x[i] + s.bar_shift - 0.5 * s.width), x1 = px(s.x[i] + s.bar_shift + 0.5 * s.width);
        const double base = plot.log_y ? yr.lo : 0.0, v = plot.log_y ? std::max(ty(s.y[i]), yr.lo) : s.y[i];
        const double y0 = py(std::max(base, v)), y1 = py(std::min(base, v));
        out += "<rect x=\"" + num(x0) + "\" y=\"" + num(y0) + "\" width=\"" + num(std::max(0.5, x1 - x0)) +
               "\" height=\"" + num(std::max(0.5, y1 - y0)) + "\"/>\n";
      }
      out += "</g>\n";
    }
  }
  out += "</g>\n";
  // Legend, top right inside the plot area.
  std::size_t labelled = 0, longest = 0;
  for (const Series& s : plot.series)
    if (!s.label.empty()) ++labelled, longest = std::max(longest, s.label.size());
  if (labelled > 0) {
    const double lw = 30 + 7.2 * static_cast<double>(longest), lh = 8 + 18 * static_cast<double>(labelled);
    const double lx = ox + pw - lw - 6, ly = oy + 6;
    out += "<rect x=\"" + num(lx) + "\" y=\"" + num(ly) + "\" width=\"" + num(lw) + "\" height=\"" + num(lh) +
           "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#999999\"/>\n";
    std::size_t row = 0;
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
      const Series& s = plot.series[i];
      if (s.label.empty()) continue;
      const double y = ly + 16 + 18 * static_cast<double>(row++);
      if (s.style == Style::kLine)
        out += "<line x1=\"" + num(lx + 6) + "\" y1=\"" + num(y - 4) + "\" x2=\"" + num(lx + 22) + "\" y2=\"" +
               num(y - 4) + "\" stroke=\"" + colours[i] + "\" stroke-width=\"2.5\"/>\n";
      else
        out += "<rect x=\"" + num(lx + 8) + "\" y=\"" + num(y - 10) + "\" width=\"12\" height=\"12\" fill=\"" + colours[i] +
               "\"/>\n";
      out += "<text x=\"" + num(lx + 26) + "\" y=\"" + num(y) + "\">" + escape(s.label) + "</text>\n";
    }
  }
  out += "</svg>\n";
  return out;
}

}  // namespace anglegw::eol::svg
