// anglegw report: the HTML page (inline SVG and tables, one file, nothing fetched).
#include <cmath>
#include <cstdio>

#include "anglegw/eol/report.hpp"
#include "anglegw/eol/svg_plot.hpp"

namespace anglegw::eol::detail {

namespace {

std::string f(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}
std::string opt(const std::optional<double>& v, const char* format) { return v ? f(format, *v) : "–"; }
std::string td(const std::string& text) { return "<td>" + svg::escape(text) + "</td>"; }
std::string th(const std::string& text) { return "<th>" + svg::escape(text) + "</th>"; }

}  // namespace

std::string render_html(const ReportTables& t, const std::vector<ReportFigure>& figures) {
  std::string h;
  h.reserve(256 * 1024);
  h += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>anglegw EOL calibration report</title>\n";
  h += "<style>\nbody{font-family:'DejaVu Sans',Arial,sans-serif;margin:24px;color:#222;background:#fff}\n"
       "h1{font-size:24px}h2{font-size:19px;margin-top:28px;border-bottom:1px solid #ccc}\n"
       "table{border-collapse:collapse;margin:8px 0;font-size:14px}td,th{border:1px solid #bbb;padding:4px 8px;"
       "text-align:right}th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}\n"
       ".figs{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0}.note{color:#555;font-size:13px;max-width:980px}\n"
       ".warn{color:#a00}\n</style>\n</head>\n<body>\n";
  h += "<h1>anglegw EOL calibration report</h1>\n";
  h += "<p>Log: <b>" + svg::escape(t.log_name) + "</b>. Calibration shown as “after”: " + svg::escape(t.after_source) +
       ".</p>\n";
  for (const auto& w : t.warnings) h += "<p class=\"warn\">warning: " + svg::escape(w) + "</p>\n";

  h += "<h2>Summary</h2>\n<table>\n<tr>" + th("quantity") + th("value") + "</tr>\n";
  const auto row = [&](const std::string& a, const std::string& b) { h += "<tr>" + td(a) + td(b) + "</tr>\n"; };
  row("valid SENSOR_RAW samples", std::to_string(t.samples));
  if (t.log) {
    row("SENSOR_RAW rejected (E2E / status)", std::to_string(t.log->rejected_e2e) + " / " + std::to_string(t.log->rejected_status));
    row("samples at the ADC rails (saturated, not used)", std::to_string(t.saturated));
    row("REF_ANGLE frames (rejected by E2E)",
        std::to_string(t.log->references.size()) + " (" + std::to_string(t.log->rejected_reference_e2e) + ")");
    row("CALIB_PARAMS snapshots", std::to_string(t.log->params.size()));
  }
  row("bench", t.bench);
  row("paired / unpaired samples", std::to_string(t.paired) + " / " + std::to_string(t.unpaired));
  row("errors measured against", t.truth_is_reference ? "the reference encoder (REF_ANGLE)"
                                                       : "the ellipse fitted to this log (constant removed)");
  row("angle error before: RMS / peak (°)", opt(t.before_rms, "%.4f") + " / " + opt(t.before_peak, "%.4f"));
  row("angle error after: RMS / peak (°)", opt(t.after_rms, "%.4f") + " / " + opt(t.after_peak, "%.4f"));
  if (t.fitted) {
    const auto& p = t.fitted->primary();
    row("noise σ per channel (counts)", f("%.3f", p.noise_sigma));
    row("noise estimated from", p.noise_source);
    row("arc covered (°) / distinct angles", f("%.0f", p.coverage_deg) + " / " + std::to_string(p.distinct_angles));
    row("Cramér–Rao bound on the calibration error, RMS over the arc / a turn (°)",
        f("%.6f", p.crb_rms_deg) + " / " + f("%.6f", p.crb_turn_rms_deg));
  }
  h += "</table>\n<p class=\"note\">The residual (calibrated angle minus reference) includes the noise of every single "
       "sample; the Cramér–Rao bound is the smallest possible RMS error of the calibration itself (over the arc the samples "
       "cover, on noise-free signals) for exactly these samples' angles: it is far smaller than the residual and not comparable with it.</p>\n";

  h += "<h2>Calibration parameters (after)</h2>\n<table>\n<tr>" + th("T (°C)") + th("offset x (counts)") +
       th("offset y (counts)") + th("amplitude x (counts)") + th("amplitude y (counts)") + th("Δφ = φy − φx (°)") +
       th("φy, zero (°)") + th("highest harmonic") + "</tr>\n";
  for (const auto& pt : t.after.points) {
    const auto& p = pt.params;
    h += "<tr>" + td(f("%.2f", pt.temperature_c)) + td(f("%.2f", p.offset_x)) + td(f("%.2f", p.offset_y)) +
         td(f("%.2f", p.amplitude_x)) + td(f("%.2f", p.amplitude_y)) + td(f("%.4f", p.phase_shift_deg())) +
         td(f("%.4f", p.phase_y_deg)) + td(std::to_string(p.highest_harmonic())) + "</tr>\n";
  }
  h += "</table>\n";
  if (t.fitted) {
    h += "<h2>Fitted on this log (" + svg::escape(to_string(t.fitted->method)) + ")</h2>\n<table>\n<tr>" + th("T (°C)") +
         th("samples") + th("offset x") + th("offset y") + th("amplitude x") + th("amplitude y") + th("Δφ (°)") +
         th("zero (°)") + th("residual RMS (°)") + th("residual peak (°)") + th("CRB RMS (°)") + "</tr>\n";
    for (const auto& s : t.fitted->sets) {
      const auto& p = s.params;
      h += "<tr>" + td(f("%.2f", s.temperature_c)) + td(std::to_string(s.samples)) + td(f("%.2f", p.offset_x)) +
           td(f("%.2f", p.offset_y)) + td(f("%.2f", p.amplitude_x)) + td(f("%.2f", p.amplitude_y)) +
           td(f("%.4f", p.phase_shift_deg())) + td(s.has_zero ? f("%.4f", p.phase_y_deg) : "–") +
           td(opt(s.residual_rms_deg, "%.4f")) + td(opt(s.residual_peak_deg, "%.4f")) + td(f("%.6f", s.crb_rms_deg)) +
           "</tr>\n";
    }
    h += "</table>\n";
  }
  if (!t.spectrum_after.empty()) {
    h += "<h2>Angle error by harmonic order (°)</h2>\n<table>\n<tr>" + th("order");
    for (std::size_t k = 1; k <= t.spectrum_after.size(); ++k) h += th(std::to_string(k));
    h += "</tr>\n<tr>" + td("before");
    for (double v : t.spectrum_before) h += td(f("%.4f", v));
    h += "</tr>\n<tr>" + td("after");
    for (double v : t.spectrum_after) h += td(f("%.4f", v));
    h += "</tr>\n</table>\n";
  }
  h += "<h2>Plots</h2>\n<div class=\"figs\">\n";
  for (const auto& fig : figures) h += "<figure id=\"" + svg::escape(fig.name) + "\">\n" + fig.svg + "</figure>\n";
  h += "</div>\n<p class=\"note\">Generated by anglegw report. Plots drawn by anglegw's own small SVG writer "
       "(gateway/src/svg_plot.cpp); nothing in this page is fetched from the network.</p>\n</body>\n</html>\n";
  return h;
}

}  // namespace anglegw::eol::detail
