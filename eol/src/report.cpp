// anglegw report: the analysis behind the page (before/after angles, errors, spectrum) and the figures.
#include "anglegw/eol/report.hpp"

#include <algorithm>
#include <cmath>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/ellipse.hpp"
#include "anglegw/eol/svg_plot.hpp"
#include "bench_samples.hpp"

namespace anglegw::eol {

namespace {

using calib::kDegPerRad;
using calib::kRadPerDeg;

// RMS and peak of the errors, accumulated.
struct Stats {
  double ss = 0.0, peak = 0.0;
  std::size_t n = 0;
  void add(double v) {
    if (std::isnan(v)) return;
    ss += v * v;
    peak = std::max(peak, std::fabs(v));
    ++n;
  }
  void into(std::optional<double>& rms, std::optional<double>& pk) const {
    if (n == 0) return;
    rms = std::sqrt(ss / static_cast<double>(n));
    pk = peak;
  }
};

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
  detail::SpectrumBins bins;
  for (std::size_t i = 0; i < angle_deg.size() && i < error.size(); ++i) bins.add(angle_deg[i], error[i]);
  return bins.amplitudes(max_order);
}

void detail::SpectrumBins::add(double angle_deg, double error) {
  if (std::isnan(error) || std::isnan(angle_deg)) return;
  double a = std::fmod(angle_deg, 360.0);
  if (a < 0.0) a += 360.0;
  const auto b = std::min<std::size_t>(359, static_cast<std::size_t>(a));
  sum[b] += error;
  count[b] += 1.0;
}

std::vector<double> detail::SpectrumBins::amplitudes(int max_order) const {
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

  calib::CalibrationSet after_set;
  if (input.store && !input.store->eol.empty()) {
    after_set = input.store->to_set();
    tables.after_source = "calibration store " + input.store_name + " (EOL table; online delta and zero offset not applied)";
  } else if (fitted) {
    for (const auto& s : fitted->sets) after_set.points.push_back({s.temperature_c, s.params});
    tables.after_source = std::string("fitted on this log (") + to_string(fitted->method) + ")";
  } else {
    return unexpected(fitted.error());
  }
  after_set.online.valid = false;
  after_set.zero_offset_deg = 0.0;
  after_set.radius_band = {0.0, 1e9};
  tables.after = after_set;
  calib::CorrectorOptions co;
  co.arctan = calib::ArctanMethod::kStd;
  auto corrector = calib::Corrector::create(after_set, co);
  if (!corrector) return unexpected(Error::bad_data("the calibration cannot be applied: " + corrector.error().message));

  // One pass over the samples in time order: the truth of each (the reference, else the ellipse
  // fitted to the log), errors before and after, their statistics and spectrum; the plots keep every
  // k-th sample only (at most kPlotPoints), so memory does not grow with the log.
  const detail::TimeOrdered ordered(log);
  const std::span<const RawSample> samples = ordered.samples();
  const std::size_t n = samples.size();
  const detail::Pairing pairing = detail::pair(samples, log, options.pairing);
  const bool truth_is_reference = has_reference && pairing.summary.paired > 0;
  if (has_reference) {
    tables.paired = pairing.summary.paired;
    tables.unpaired = pairing.summary.unpaired;
    tables.bench = to_string(pairing.summary.bench);
  }
  std::optional<calib::Corrector> ellipse_truth;
  if (!truth_is_reference) {
    // The ellipses fitted on this log, one per temperature plateau (interpolated between them).
    calib::CalibrationSet set;
    set.radius_band = {0.0, 1e9};
    set.harmonic_correction = false;
    std::string why;
    if (fitted && fitted->method == CalibMethod::kEllipse) {
      for (const auto& s : fitted->sets) set.points.push_back({s.temperature_c, s.params});
    } else {
      std::vector<calib::XY> xy;
      const std::size_t stride = std::max<std::size_t>(1, n / 200000);
      for (std::size_t i = 0; i < n; i += stride)
        if (!samples[i].saturated) xy.push_back({samples[i].x, samples[i].y});
      auto ellipse = calib::fit_ellipse(xy);
      if (ellipse) set.points.push_back({samples[0].temperature_c, ellipse->params});
      else why = ellipse.error().message;
    }
    auto c = set.points.empty() ? Result<calib::Corrector, calib::CalibError>(unexpected(calib::CalibError{}))
                                : calib::Corrector::create(set, co);
    if (c) ellipse_truth.emplace(std::move(c.value()));
    else report.warnings.push_back("no reference and no ellipse could be fitted: no angle error plots (" + why + ")");
  }
  const auto truth_of = [&](std::size_t i) -> double {
    if (truth_is_reference) return pairing.reference_deg[i];
    if (!ellipse_truth) return NAN;
    return ellipse_truth->apply(samples[i].x, samples[i].y, samples[i].temperature_c).angle_deg;
  };
  // Without a reference the zero is arbitrary: the constant (circular mean) is removed, which takes a
  // first pass.
  double mean_before = 0.0, mean_after = 0.0;
  const auto errors_of = [&](std::size_t i, double truth, double& before, double& after, calib::AngleSample& a) {
    a = corrector->apply(samples[i].x, samples[i].y, samples[i].temperature_c);
    before = calib::wrap_deg(std::atan2(samples[i].y, samples[i].x) * kDegPerRad - truth - mean_before);
    after = calib::wrap_deg(a.angle_deg - truth - mean_after);
  };
  if (!truth_is_reference) {
    double sb = 0.0, cb = 0.0, sa = 0.0, ca = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double truth = samples[i].saturated ? NAN : truth_of(i);
      if (std::isnan(truth)) continue;
      double before = 0.0, after = 0.0;
      calib::AngleSample a;
      errors_of(i, truth, before, after, a);
      sb += std::sin(before * kRadPerDeg);
      cb += std::cos(before * kRadPerDeg);
      sa += std::sin(after * kRadPerDeg);
      ca += std::cos(after * kRadPerDeg);
    }
    mean_before = std::atan2(sb, cb) * kDegPerRad;
    mean_after = std::atan2(sa, ca) * kDegPerRad;
  }
  constexpr std::size_t kPlotPoints = 20000;
  const std::size_t stride = std::max<std::size_t>(1, (n + kPlotPoints - 1) / kPlotPoints);
  std::vector<double> raw_x, raw_y, rail_x, rail_y, cal_x, cal_y, angle, e_before, e_after;
  detail::SpectrumBins spectrum_before, spectrum_after;
  Stats before_stats, after_stats;
  for (std::size_t i = 0; i < n; ++i) {
    const RawSample& s = samples[i];
    const bool plotted = i % stride == 0;
    if (s.saturated) {
      if (plotted) {
        rail_x.push_back(s.x);
        rail_y.push_back(s.y);
      }
      continue;
    }
    const double truth = truth_of(i);
    double before = NAN, after = NAN;
    calib::AngleSample a = corrector->apply(s.x, s.y, s.temperature_c);
    if (!std::isnan(truth)) {
      errors_of(i, truth, before, after, a);
      double t = std::fmod(truth, 360.0);
      if (t < 0.0) t += 360.0;
      spectrum_before.add(t, before);
      spectrum_after.add(t, after);
      before_stats.add(before);
      after_stats.add(after);
      if (plotted) {
        angle.push_back(t);
        e_before.push_back(before);
        e_after.push_back(after);
      }
    }
    if (plotted) {
      raw_x.push_back(s.x);
      raw_y.push_back(s.y);
      cal_x.push_back(a.radius * std::cos(a.angle_rad));
      cal_y.push_back(a.radius * std::sin(a.angle_rad));
    }
  }
  before_stats.into(tables.before_rms, tables.before_peak);
  after_stats.into(tables.after_rms, tables.after_peak);
  tables.truth_is_reference = truth_is_reference;
  tables.samples = n;
  tables.saturated = log.saturated;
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
    if (!rail_x.empty()) {
      p.series.push_back(series("at the ADC rails (not used)", rail_x, rail_y, svg::Style::kPoints, 1.6));
      p.series.back().color = "#d62728";
    }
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

    const auto before = spectrum_before.amplitudes(16), after_s = spectrum_after.amplitudes(16);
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
  if (after_set.points.size() >= 2) {
    std::vector<calib::TemperaturePoint> pts = after_set.points;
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
    const std::int64_t t0 = std::min(samples.front().timestamp_ns, log.params.front().timestamp_ns);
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
