// anglegw report: the analysis behind the page (before/after angles, errors, spectrum) and the figures.
#include "anglegw/eol/report.hpp"

#include <algorithm>
#include <cmath>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/ellipse.hpp"
#include "anglegw/eol/svg_plot.hpp"

namespace anglegw::eol {

namespace {

using calib::kDegPerRad;
using calib::kRadPerDeg;

double circular_mean_deg(const std::vector<double>& values) {
  double s = 0.0, c = 0.0;
  for (double v : values) {
    if (std::isnan(v)) continue;
    s += std::sin(v * kRadPerDeg);
    c += std::cos(v * kRadPerDeg);
  }
  return std::atan2(s, c) * kDegPerRad;
}

void rms_peak(const std::vector<double>& e, std::optional<double>& rms, std::optional<double>& peak) {
  double ss = 0.0, pk = 0.0;
  std::size_t n = 0;
  for (double v : e) {
    if (std::isnan(v)) continue;
    ss += v * v;
    pk = std::max(pk, std::fabs(v));
    ++n;
  }
  if (n == 0) return;
  rms = std::sqrt(ss / static_cast<double>(n));
  peak = pk;
}

svg::Plot base_plot(std::string title, std::string x_label, std::string y_label) {
  svg::Plot p;
  p.title = std::move(title);
  p.x_label = std::move(x_label);
  p.y_label = std::move(y_label);
  return p;
}

svg::Series series(std::string label, std::vector<double> x, std::vector<double> y, svg::Style style, double width) {
  svg::Series s;
  s.label = std::move(label);
  s.x = std::move(x);
  s.y = std::move(y);
  s.style = style;
  s.width = width;
  return s;
}

}  // namespace

std::vector<double> error_spectrum(const std::vector<double>& angle_deg, const std::vector<double>& error,
                                   int max_order) {
  std::vector<double> sum(360, 0.0), count(360, 0.0);
  for (std::size_t i = 0; i < angle_deg.size() && i < error.size(); ++i) {
    if (std::isnan(error[i]) || std::isnan(angle_deg[i])) continue;
    double a = std::fmod(angle_deg[i], 360.0);
    if (a < 0.0) a += 360.0;
    const auto b = std::min<std::size_t>(359, static_cast<std::size_t>(a));
    sum[b] += error[i];
    count[b] += 1.0;
  }
  std::vector<double> amplitude(static_cast<std::size_t>(std::max(0, max_order)), 0.0);
  double bins = 0.0;
  for (double c : count) bins += c > 0.0 ? 1.0 : 0.0;
  if (bins == 0.0) return amplitude;
  for (int k = 1; k <= max_order; ++k) {
    double a = 0.0, b = 0.0;
    for (std::size_t i = 0; i < 360; ++i) {
      if (count[i] == 0.0) continue;
      const double m = sum[i] / count[i], t = (static_cast<double>(i) + 0.5) * kRadPerDeg;
      a += m * std::cos(k * t);
      b += m * std::sin(k * t);
    }
    amplitude[static_cast<std::size_t>(k - 1)] = 2.0 / bins * std::hypot(a, b);
  }
  return amplitude;
}

Result<Report, Error> make_report(const EolLog& log, const ReportInput& input) {
  if (log.samples.empty()) return unexpected(Error::bad_data(std::string("no valid SENSOR_RAW sample in the log")));
  Report report;
  detail::ReportTables tables;
  const bool has_reference = !log.references.empty();

  // The fit on the log itself (the bound, and "after" when no store is given).
  CalibrateOptions options = input.options;
  options.method = has_reference ? CalibMethod::kNllsq : CalibMethod::kEllipse;
  if (input.store && !input.store->eol.empty() && !options.previous) options.previous = input.store->to_set();
  auto fitted = calibrate(log, options);
  if (!fitted && has_reference) {
    report.warnings.push_back("nllsq on this log failed (" + fitted.error().message + "); trying ellipse");
    options.method = CalibMethod::kEllipse;
    fitted = calibrate(log, options);
  }
  if (!fitted) report.warnings.push_back("no calibration could be fitted on this log: " + fitted.error().message);
  else tables.fitted = fitted.value();

  calib::CalibrationSet after;
  if (input.store && !input.store->eol.empty()) {
    after = input.store->to_set();
    tables.after_source = "calibration store " + input.store_name + " (EOL table; online delta and zero offset not applied)";
  } else if (fitted) {
    for (const auto& s : fitted->sets) after.points.push_back({s.temperature_c, s.params});
    tables.after_source = std::string("fitted on this log (") + to_string(fitted->method) + ")";
  } else {
    return unexpected(fitted.error());
  }
  after.online.valid = false;
  after.zero_offset_deg = 0.0;
  after.radius_band = {0.0, 1e9};
  tables.after = after;
  calib::CorrectorOptions co;
  co.arctan = calib::ArctanMethod::kStd;
  auto corrector = calib::Corrector::create(after, co);
  if (!corrector) return unexpected(Error::bad_data("the calibration cannot be applied: " + corrector.error().message));

  std::vector<RawSample> sorted = log.samples;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const RawSample& a, const RawSample& b) { return a.timestamp_ns < b.timestamp_ns; });
  const std::size_t n = sorted.size();
  std::vector<double> truth(n, NAN);
  bool truth_is_reference = false;
  if (has_reference) {
    const PairingResult pairing = pair_samples(sorted, log.references, options.pairing);
    for (const PairedSample& p : pairing.paired) truth[p.sample_index] = p.reference_deg;
    truth_is_reference = !pairing.paired.empty();
    tables.paired = pairing.paired.size();
    tables.unpaired = pairing.unpaired;
    tables.bench = to_string(pairing.bench);
  }
  if (!truth_is_reference) {
    // The ellipses fitted on this log, one per temperature plateau (interpolated between them).
    calib::CalibrationSet set;
    set.radius_band = {0.0, 1e9};
    set.harmonic_correction = false;
    std::string why;
    if (fitted && fitted->method == CalibMethod::kEllipse) {
      for (const auto& s : fitted->sets) set.points.push_back({s.temperature_c, s.params});
    } else {
      std::vector<calib::XY> xy(n);
      for (std::size_t i = 0; i < n; ++i) xy[i] = {sorted[i].x, sorted[i].y};
      auto ellipse = calib::fit_ellipse(xy);
      if (ellipse) set.points.push_back({sorted[0].temperature_c, ellipse->params});
      else why = ellipse.error().message;
    }
    auto c = set.points.empty() ? Result<calib::Corrector, calib::CalibError>(unexpected(calib::CalibError{}))
                                : calib::Corrector::create(set, co);
    if (c) {
      for (std::size_t i = 0; i < n; ++i)
        truth[i] = c->apply(sorted[i].x, sorted[i].y, sorted[i].temperature_c).angle_deg;
    } else {
      report.warnings.push_back("no reference and no ellipse could be fitted: no angle error plots (" + why + ")");
    }
  }

  std::vector<double> raw_x(n), raw_y(n), cal_x(n), cal_y(n), angle(n, NAN), e_before(n, NAN), e_after(n, NAN);
  for (std::size_t i = 0; i < n; ++i) {
    const RawSample& s = sorted[i];
    raw_x[i] = s.x;
    raw_y[i] = s.y;
    const calib::AngleSample a = corrector->apply(s.x, s.y, s.temperature_c);
    cal_x[i] = a.radius * std::cos(a.angle_rad);
    cal_y[i] = a.radius * std::sin(a.angle_rad);
    if (std::isnan(truth[i])) continue;
    double t = std::fmod(truth[i], 360.0);
    angle[i] = t < 0.0 ? t + 360.0 : t;
    e_before[i] = calib::wrap_deg(std::atan2(s.y, s.x) * kDegPerRad - truth[i]);
    e_after[i] = calib::wrap_deg(a.angle_deg - truth[i]);
  }
  if (!truth_is_reference) {  // the zero is arbitrary without a reference: remove the constant
    const double mb = circular_mean_deg(e_before), ma = circular_mean_deg(e_after);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(e_before[i])) continue;
      e_before[i] = calib::wrap_deg(e_before[i] - mb);
      e_after[i] = calib::wrap_deg(e_after[i] - ma);
    }
  }
  rms_peak(e_before, tables.before_rms, tables.before_peak);
  rms_peak(e_after, tables.after_rms, tables.after_peak);
  tables.truth_is_reference = truth_is_reference;
  tables.samples = n;
  tables.log = &log;

  auto add = [&](std::string name, const svg::Plot& plot) {
    report.figures.push_back({std::move(name), plot.title, svg::render(plot)});
  };
  {
    auto p = base_plot("Lissajous before calibration", "x (ADC counts)", "y (ADC counts)");
    p.equal_aspect = true;
    p.width = 520;
    p.height = 480;
    p.series.push_back(series("raw samples", raw_x, raw_y, svg::Style::kPoints, 1.2));
    add("lissajous_before", p);
  }
  {
    auto p = base_plot("Lissajous after calibration", "x (normalised, 1 = amplitude)", "y (normalised)");
    p.equal_aspect = true;
    p.width = 520;
    p.height = 480;
    std::vector<double> cx, cy;
    for (int k = 0; k <= 360; ++k) {
      cx.push_back(std::cos(k * kRadPerDeg));
      cy.push_back(std::sin(k * kRadPerDeg));
    }
    p.series.push_back(series("calibrated samples", cal_x, cal_y, svg::Style::kPoints, 1.2));
    p.series.push_back(series("unit circle", cx, cy, svg::Style::kLine, 1.0));
    p.series.back().color = "#333333";
    add("lissajous_after", p);
  }
  const std::string x_label = truth_is_reference ? "reference angle (°)" : "angle on the fitted ellipse (°)";
  const std::string against = truth_is_reference ? "reference" : "fitted ellipse, constant removed";
  if (tables.before_rms) {
    auto p = base_plot("Angle error before calibration (raw atan2 − " + against + ")", x_label, "angle error (°)");
    p.x_range = {{0.0, 360.0}};
    p.series.push_back(series("", angle, e_before, svg::Style::kPoints, 1.2));
    add("angle_error_before", p);
    auto q = base_plot("Angle error after calibration (calibrated − " + against + ")", x_label, "angle error (°)");
    q.x_range = {{0.0, 360.0}};
    q.series.push_back(series("", angle, e_after, svg::Style::kPoints, 1.2));
    q.series.back().color = "#d62728";
    add("angle_error_after", q);

    const auto before = error_spectrum(angle, e_before), after_s = error_spectrum(angle, e_after);
    std::vector<double> orders;
    for (std::size_t k = 1; k <= before.size(); ++k) orders.push_back(static_cast<double>(k));
    auto s = base_plot("Angle error spectrum by harmonic order", "harmonic order of the angle error (per turn)",
                       "error amplitude (°, log scale)");
    s.log_y = true;
    s.x_range = {{0.3, static_cast<double>(before.size()) + 0.7}};
    s.series.push_back(series("before", orders, before, svg::Style::kBars, 0.38));
    s.series.back().bar_shift = -0.2;
    s.series.push_back(series("after", orders, after_s, svg::Style::kBars, 0.38));
    s.series.back().bar_shift = 0.2;
    add("error_spectrum", s);
    tables.spectrum_before = before;
    tables.spectrum_after = after_s;
  }
  if (after.points.size() >= 2) {
    std::vector<calib::TemperaturePoint> pts = after.points;
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.temperature_c < b.temperature_c; });
    std::vector<double> t, ox, oy, ax, ay, dp;
    for (const auto& pt : pts) {
      t.push_back(pt.temperature_c);
      ox.push_back(pt.params.offset_x);
      oy.push_back(pt.params.offset_y);
      ax.push_back(pt.params.amplitude_x);
      ay.push_back(pt.params.amplitude_y);
      dp.push_back(pt.params.phase_shift_deg());
    }
    auto p = base_plot("Offsets against temperature", "temperature (°C)", "offset (ADC counts)");
    p.series.push_back(series("offset x", t, ox, svg::Style::kLine, 2.0));
    p.series.push_back(series("offset y", t, oy, svg::Style::kLine, 2.0));
    add("temperature_offsets", p);
    auto a = base_plot("Amplitudes against temperature", "temperature (°C)", "amplitude (ADC counts)");
    a.series.push_back(series("amplitude x", t, ax, svg::Style::kLine, 2.0));
    a.series.push_back(series("amplitude y", t, ay, svg::Style::kLine, 2.0));
    add("temperature_amplitudes", a);
    auto d = base_plot("Phase shift Δφ = φy − φx against temperature", "temperature (°C)", "Δφ (°)");
    d.series.push_back(series("Δφ", t, dp, svg::Style::kLine, 2.0));
    add("temperature_phase_shift", d);
  }
  if (!log.params.empty()) {
    const std::int64_t t0 = std::min(sorted.front().timestamp_ns, log.params.front().timestamp_ns);
    std::vector<double> t, ox, oy, ax, ay, dp;
    for (const ParamsSample& s : log.params) {
      t.push_back(static_cast<double>(s.timestamp_ns - t0) * 1e-9);
      ox.push_back(s.offset_x);
      oy.push_back(s.offset_y);
      ax.push_back(s.amplitude_x);
      ay.push_back(s.amplitude_y);
      dp.push_back(s.phase_shift_deg);
    }
    auto p = base_plot("Online offsets over time (CALIB_PARAMS)", "time since the start of the log (s)",
                       "offset (ADC counts)");
    p.series.push_back(series("offset x", t, ox, svg::Style::kLine, 2.0));
    p.series.push_back(series("offset y", t, oy, svg::Style::kLine, 2.0));
    add("online_offsets", p);
    auto a = base_plot("Online amplitudes over time (CALIB_PARAMS)", "time since the start of the log (s)",
                       "amplitude (ADC counts)");
    a.series.push_back(series("amplitude x", t, ax, svg::Style::kLine, 2.0));
    a.series.push_back(series("amplitude y", t, ay, svg::Style::kLine, 2.0));
    add("online_amplitudes", a);
    auto d = base_plot("Online phase shift over time (CALIB_PARAMS)", "time since the start of the log (s)", "Δφ (°)");
    d.series.push_back(series("Δφ", t, dp, svg::Style::kLine, 2.0));
    add("online_phase_shift", d);
  }
  tables.log_name = input.log_name;
  tables.warnings = report.warnings;
  report.html = detail::render_html(tables, report.figures);
  return report;
}

}  // namespace anglegw::eol
