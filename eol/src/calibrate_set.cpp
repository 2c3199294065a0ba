// anglegw calibrate, one temperature set: the four methods, radius rejection, noise and bound from
// what the model cannot explain, residuals against the reference, and the pairing check.
#include "calibrate_set.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>

#include "anglegw/calib/design.hpp"
#include "anglegw/calib/ellipse.hpp"

namespace anglegw::eol::detail {

namespace {

using calib::kDegPerRad;
using calib::kRadPerDeg;

std::string fmt(const char* format, double a) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, format, a);
  return buffer;
}

std::string calib_message(const calib::CalibError& error) {
  return std::string(calib::to_string(error.status)) + ": " + error.message;
}

// The median of magnitudes without storing them: logarithmic bins from 1e-6 to 1e9 (0.85 % wide).
class MedianOfMagnitudes {
 public:
  void add(double v) {
    v = std::fabs(v);
    if (!std::isfinite(v)) return;
    const double k = std::log10(std::max(v, kLow) / kLow) * kPerDecade;
    ++bins_[std::min(bins_.size() - 1, static_cast<std::size_t>(k))];
    ++n_;
  }
  [[nodiscard]] double median() const {
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < bins_.size(); ++i) {
      seen += bins_[i];
      if (2 * seen >= n_ && n_ > 0) return kLow * std::pow(10.0, (static_cast<double>(i) + 0.5) / kPerDecade);
    }
    return 0.0;
  }

 private:
  static constexpr double kLow = 1e-6;
  static constexpr double kPerDecade = 256.0;
  std::array<std::uint32_t, 15 * 256> bins_{};
  std::uint64_t n_ = 0;
};

// Per-channel σ from second differences in time order: Var(x[i+1] − 2x[i] + x[i−1]) = 6σ² for white
// noise, inflated by motion (so only a lower check of the residuals): the median locates the bulk,
// the RMS within 5 robust σ gives σ without the median's bias on integer codes.
double second_difference_sigma(const BenchSamples& b) {
  const auto& s = b.samples;
  if (s.size() < 5) return 0.0;
  const auto diff = [&](std::size_t i, bool x) {
    return x ? s[i + 1].x - 2.0 * s[i].x + s[i - 1].x : s[i + 1].y - 2.0 * s[i].y + s[i - 1].y;
  };
  MedianOfMagnitudes med;
  for (std::size_t i = 1; i + 1 < s.size(); ++i) {
    med.add(diff(i, true));
    med.add(diff(i, false));
  }
  const double limit = std::max(5.0 * 1.4826 * med.median(), 1.0);
  double ss = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 1; i + 1 < s.size(); ++i) {
    for (bool x : {true, false}) {
      const double v = diff(i, x);
      if (std::fabs(v) > limit) continue;
      ss += v * v;
      ++n;
    }
  }
  return n > 0 ? std::sqrt(ss / static_cast<double>(n) / 6.0) : 0.0;
}

// Pooled scatter of the samples about their position's mean (a stepping table at rest): no model
// enters it. dof = Σ (n_p − 1) per channel.
struct Scatter {
  double sigma = 0.0;
  std::size_t dof = 0;
};
Scatter within_position_sigma(const BenchSamples& b) {
  struct Sums {
    double x0 = 0.0, y0 = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0;
    std::size_t n = 0;
  };
  std::map<std::int32_t, Sums> by;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.position[i] < 0) continue;
    Sums& s = by[b.position[i]];
    if (s.n == 0) {
      s.x0 = b.samples[i].x;  // shifted sums: no cancellation
      s.y0 = b.samples[i].y;
    }
    const double dx = b.samples[i].x - s.x0, dy = b.samples[i].y - s.y0;
    s.sx += dx;
    s.sy += dy;
    s.sxx += dx * dx;
    s.syy += dy * dy;
    ++s.n;
  }
  double ss = 0.0;
  Scatter out;
  for (const auto& [position, s] : by) {
    if (s.n < 2) continue;
    const double n = static_cast<double>(s.n);
    ss += (s.sxx - s.sx * s.sx / n) + (s.syy - s.sy * s.sy / n);
    out.dof += s.n - 1;
  }
  if (out.dof > 0) out.sigma = std::sqrt(std::max(0.0, ss) / (2.0 * static_cast<double>(out.dof)));
  return out;
}

struct Fit {
  calib::SensorParams params;
  double coverage_deg = 360.0;
  std::size_t positions = 0;
  double sigma = 0.0;  // per-channel σ from the fit's residuals (or the ellipse's distances)
  std::vector<std::string> warnings;
};

// Averages the samples at each stepping position (all turns) and checks for N equally spaced
// positions over one turn, naming what is missing.
Result<std::vector<calib::EolSample>, std::string> average_positions(const BenchSamples& b, const SetContext& context) {
  std::map<long long, std::array<double, 4>> sums;  // key: angle in millidegrees -> Σx, Σy, n, angle
  bool any_position = false;
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.position[i] < 0) continue;
    any_position = true;
    double a = std::fmod(b.samples[i].reference_deg, 360.0);
    if (a < 0.0) a += 360.0;
    const long long key = std::llround(a * 1000.0) % 360000;
    auto& s = sums[key];
    s[0] += b.samples[i].x;
    s[1] += b.samples[i].y;
    s[2] += 1.0;
    s[3] = static_cast<double>(key) / 1000.0;
  }
  if (!any_position)
    return unexpected(std::string(
        "dft needs a stepping bench (REF_ANGLE with REF_IN_POSITION = 1 at each of N equally spaced positions); "
        "this log has no in-position reference (continuous table?): use --method nllsq"));
  std::string rails;
  if (!context.saturated_positions.empty()) {
    rails = " (" + std::to_string(context.saturated_positions.size()) + " positions with samples at the ADC rails left out:";
    for (std::size_t k = 0; k < context.saturated_positions.size() && k < 12; ++k)
      rails += fmt(" %.3f°", context.saturated_positions[k]);
    rails += ")";
  }
  std::vector<double> angles;
  for (const auto& [key, s] : sums) angles.push_back(s[3]);
  const std::size_t n = angles.size();
  if (n < 4)
    return unexpected("dft needs at least 4 equally spaced positions (distinct angles) over a full turn; the log has " +
                      std::to_string(n) + rails);
  std::vector<double> steps;
  for (std::size_t i = 0; i < n; ++i) steps.push_back(i + 1 < n ? angles[i + 1] - angles[i] : angles[0] + 360.0 - angles[i]);
  std::vector<double> sorted_steps = steps;
  std::sort(sorted_steps.begin(), sorted_steps.end());
  const double step = sorted_steps[n / 2];  // the usual spacing
  const long long expected = std::llround(360.0 / step);
  const bool regular = std::fabs(static_cast<double>(expected) * step - 360.0) < 0.05 * step;
  if (!regular || static_cast<long long>(n) != expected ||
      std::any_of(steps.begin(), steps.end(), [&](double s) { return std::fabs(s - step) > 0.05; })) {
    std::string missing;
    int listed = 0, count = 0;
    if (regular) {
      for (long long k = 0; k < expected; ++k) {
        const double want = std::fmod(angles[0] + static_cast<double>(k) * step, 360.0);
        const bool found = std::any_of(angles.begin(), angles.end(), [&](double a) {
          return std::fabs(calib::wrap_deg(a - want)) < 0.25 * step;
        });
        if (!found) {
          ++count;
          if (listed++ < 12) missing += (missing.empty() ? "" : ", ") + fmt("%.3f°", want);
        }
      }
    }
    std::string message = "dft needs N equally spaced positions over a full turn: found " + std::to_string(n) +
                          " positions, usual spacing " + fmt("%.4f°", step);
    if (regular && count > 0)
      message += " (" + std::to_string(expected) + " expected); missing " + std::to_string(count) + ": " + missing +
                 (count > listed ? ", ..." : "");
    else
      message += "; the spacing is irregular (positions not on a " + fmt("%.4f°", step) + " grid)";
    return unexpected(message + rails + ". Log a full turn of the stepping bench, or use --method nllsq");
  }
  std::vector<calib::EolSample> out;
  for (const auto& [key, s] : sums) out.push_back({s[3], s[0] / s[2], s[1] / s[2]});
  return out;
}

Result<Fit, std::string> fit_minmax(const BenchSamples& b, double phase_y_deg, const SetContext& context) {
  if (context.saturated > 0)
    return unexpected("minmax needs the peaks of both channels, and " + std::to_string(context.saturated) +
                      " samples were at the ADC rails (left out): use --method ellipse or nllsq");
  double x_min = INFINITY, x_max = -INFINITY, y_min = INFINITY, y_max = -INFINITY;
  for (const calib::EolSample& s : b.samples) {
    x_min = std::min(x_min, s.x);
    x_max = std::max(x_max, s.x);
    y_min = std::min(y_min, s.y);
    y_max = std::max(y_max, s.y);
  }
  Fit fit;
  calib::SensorParams& p = fit.params;
  p.offset_x = 0.5 * (x_max + x_min);
  p.offset_y = 0.5 * (y_max + y_min);
  p.amplitude_x = 0.5 * (x_max - x_min);
  p.amplitude_y = 0.5 * (y_max - y_min);
  if (!(p.amplitude_x > 0.0) || !(p.amplitude_y > 0.0)) return unexpected(std::string("minmax: constant signals"));
  // Δφ from the magnitudes M at the raw normalised angles 45/135/225/315° (offset and amplitude
  // errors cancel to first order there): Δφ = 2·atan2(M45 − M135, M45 + M135). A sample at ψ near
  // ψq is brought to ψq exactly through the polar form of the normalised ellipse,
  // M(ψ)²·(1 − sin Δφ·sin 2ψ) = cos² Δφ, with the Δφ of a first pass (averaging M over the ±2°
  // window instead shrinks a Δφ of 60° by 0.15 %).
  constexpr double kQuadrants[4] = {45.0, 135.0, -135.0, -45.0};
  calib::AngleHistogram raw;
  double sine = 0.0;
  std::array<std::size_t, 4> m_n{};
  for (int pass = 0; pass < 2; ++pass) {
    std::array<double, 4> m_sum{};
    m_n = {};
    for (const calib::EolSample& s : b.samples) {
      const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
      const double psi = std::atan2(y1, x1) * kDegPerRad;
      if (pass == 0) raw.add(psi);
      for (std::size_t q = 0; q < 4; ++q) {
        if (std::fabs(calib::wrap_deg(psi - kQuadrants[q])) > 2.0) continue;
        const double m2 = x1 * x1 + y1 * y1;
        const double to_q = (1.0 - sine * 2.0 * x1 * y1 / m2) / (1.0 - sine * std::sin(2.0 * kQuadrants[q] * kRadPerDeg));
        m_sum[q] += std::sqrt(m2 * to_q);
        ++m_n[q];
      }
    }
    if (m_n[0] == 0 || m_n[1] == 0 || m_n[2] == 0 || m_n[3] == 0) break;
    const auto mean = [&](std::size_t q) { return m_sum[q] / static_cast<double>(m_n[q]); };
    const double m45 = 0.5 * (mean(0) + mean(2)), m135 = 0.5 * (mean(1) + mean(3));
    sine = std::sin(2.0 * std::atan2(m45 - m135, m45 + m135));
  }
  fit.coverage_deg = raw.coverage_deg();
  const std::size_t sectors = raw.distinct_angles(10.0);
  if (sectors < 36 || m_n[0] == 0 || m_n[1] == 0 || m_n[2] == 0 || m_n[3] == 0)
    return unexpected("minmax needs a full turn (all 36 sectors of 10° and samples within ±2° of 45/135/225/315°); "
                      "the samples lie at " + std::to_string(raw.distinct_angles()) + " distinct angles (1° apart) in " +
                      std::to_string(sectors) + " sectors");
  p.phase_y_deg = phase_y_deg;
  p.phase_x_deg = phase_y_deg - std::asin(sine) * kDegPerRad;
  // The method's own error is not what the noise is: σ from an ellipse through the same samples.
  calib::EllipseFitOptions eo;
  eo.max_design_factor = 0.0;
  auto ellipse = calib::fit_ellipse(b.samples, eo);
  fit.sigma = ellipse ? ellipse->noise_sigma : second_difference_sigma(b);
  return fit;
}

Result<Fit, std::string> fit_method(const BenchSamples& b, const CalibrateOptions& options, double phase_y_deg,
                                    const SetContext& context) {
  Fit fit;
  switch (options.method) {
    case CalibMethod::kNllsq: {
      calib::NllsqOptions o;
      int k = options.harmonic_order < 0 ? 5 : options.harmonic_order;
      if (options.harmonic_order < 0) {
        // Keep the fit well determined: 4K + 8 samples, and 2K + 2 distinct angles.
        calib::AngleHistogram h;
        for (const calib::EolSample& s : b.samples) h.add(s.reference_deg);
        const int distinct = static_cast<int>(h.distinct_angles());
        while (k > 1 && (static_cast<int>(b.size()) < 4 * k + 8 || distinct < 2 * k + 2)) --k;
      }
      o.harmonic_order = std::max(1, k);
      auto r = calib::fit_nllsq(b.samples, o);
      if (!r) return unexpected("nllsq: " + calib_message(r.error()));
      fit.params = r->params;
      fit.coverage_deg = r->coverage_deg;
      fit.sigma = r->noise_sigma;
      fit.warnings = r->warnings;
      return fit;
    }
    case CalibMethod::kDft: {
      auto averaged = average_positions(b, context);
      if (!averaged) return unexpected(averaged.error());
      calib::DftOptions o;
      o.harmonic_order = options.harmonic_order;
      auto r = calib::fit_dft(averaged.value(), o);
      if (!r) return unexpected("dft: " + calib_message(r.error()));
      fit.params = r->params;
      fit.positions = averaged->size();
      // The residuals are of position means: per sample σ is √(samples per position) larger.
      fit.sigma = r->noise_sigma * std::sqrt(static_cast<double>(b.size()) / static_cast<double>(averaged->size()));
      fit.warnings = r->warnings;
      return fit;
    }
    case CalibMethod::kEllipse: {
      calib::EllipseFitOptions o;
      o.phase_y_deg = phase_y_deg;
      auto r = calib::fit_ellipse(b.samples, o);
      if (!r) return unexpected("ellipse: " + calib_message(r.error()));
      fit.params = r->params;
      fit.coverage_deg = r->coverage_deg;
      fit.sigma = r->noise_sigma;
      return fit;
    }
    case CalibMethod::kMinMax:
      return fit_minmax(b, phase_y_deg, context);
  }
  return unexpected(std::string("unknown method"));
}

Result<calib::Corrector, std::string> corrector_for(const calib::SensorParams& params, double temperature_c) {
  calib::CalibrationSet set;
  set.points.push_back({temperature_c, params});
  set.radius_band = {0.0, 1e9};
  calib::CorrectorOptions o;
  o.arctan = calib::ArctanMethod::kStd;
  auto c = calib::Corrector::create(set, o);
  if (!c) return unexpected("the fitted parameters cannot be applied: " + calib_message(c.error()));
  return std::move(c.value());
}

// What the residuals of a reference fit say about the pairing: outliers (samples paired with a
// wrong angle: taken while the table moved, or flagged in position too early), or residuals far
// above the sample-to-sample noise (a late or early reference on a table that changes speed).
void check_pairing(const BenchSamples& b, const calib::SensorParams& p, std::vector<std::string>& warnings) {
  if (b.size() < 20) return;
  MedianOfMagnitudes med;
  double ss = 0.0;
  const auto residual = [&](std::size_t i, double& rx, double& ry) {
    const calib::XY m = calib::simulate_xy(p, b.samples[i].reference_deg * kRadPerDeg);
    rx = b.samples[i].x - m.x;
    ry = b.samples[i].y - m.y;
  };
  for (std::size_t i = 0; i < b.size(); ++i) {
    double rx = 0.0, ry = 0.0;
    residual(i, rx, ry);
    med.add(rx);
    med.add(ry);
    ss += rx * rx + ry * ry;
  }
  // Below half an ADC code the residuals of integer codes are not resolved.
  const double robust = std::max(1.4826 * med.median(), 0.5);
  std::size_t outliers = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    double rx = 0.0, ry = 0.0;
    residual(i, rx, ry);
    outliers += (std::fabs(rx) > 6.0 * robust ? 1 : 0) + (std::fabs(ry) > 6.0 * robust ? 1 : 0);
  }
  const double n2 = 2.0 * static_cast<double>(b.size());
  if (static_cast<double>(outliers) > std::max(3.0, 0.002 * n2)) {
    warnings.push_back(fmt("pairing: %.2g %% of the residuals are beyond 6 robust σ", 100.0 * static_cast<double>(outliers) / n2) +
                       fmt(" (σ ≈ %.3g counts): samples were paired with a wrong reference angle (taken while the table "
                           "moved? REF_IN_POSITION = 1 before the table settled?); check the encoder and --pairing-window",
                           robust));
    return;
  }
  const double fit_sigma = std::sqrt(ss / std::max(1.0, n2 - 6.0));
  const double time_sigma = second_difference_sigma(b);
  if (time_sigma > 0.0 && fit_sigma > 1.5 * time_sigma && fit_sigma > 1.0)
    warnings.push_back(fmt("pairing: the residuals (σ %.3g counts)", fit_sigma) +
                       fmt(" are %.1f× the sample-to-sample noise", fit_sigma / time_sigma) +
                       fmt(" (%.3g counts): the reference angles do not match the samples (a late or early reference: "
                           "--ref-latency; a wrong REF_ANGLE scaling?)",
                           time_sigma));
}

}  // namespace

Result<CalibrationSetResult, std::string> fit_set(BenchSamples&& b, const CalibrateOptions& options,
                                                  const SetContext& context) {
  CalibrationSetResult out;
  double t_sum = 0.0;
  out.temperature_min_c = INFINITY;
  out.temperature_max_c = -INFINITY;
  for (float t : b.temperature_c) {
    t_sum += t;
    out.temperature_min_c = std::min(out.temperature_min_c, static_cast<double>(t));
    out.temperature_max_c = std::max(out.temperature_max_c, static_cast<double>(t));
  }
  out.temperature_c = t_sum / static_cast<double>(b.size());
  const double phase_y = options.previous ? options.previous->eol_params_at(out.temperature_c).phase_y_deg : 0.0;

  auto fit = fit_method(b, options, phase_y, context);
  if (!fit) return unexpected(fit.error());
  // Radius rejection against the first fit, then one refit.
  {
    auto corrector = corrector_for(fit->params, out.temperature_c);
    if (!corrector) return unexpected(corrector.error());
    const std::size_t before = b.size();
    b.keep_if([&](std::size_t i) {
      const double r = corrector->apply(b.samples[i].x, b.samples[i].y, out.temperature_c).radius;
      return r >= options.radius_band.min && r <= options.radius_band.max;
    });
    out.rejected_radius = before - b.size();
    if (out.rejected_radius > 0) {
      if (b.size() < 8) return unexpected(std::string("almost every sample is outside the radius band"));
      fit = fit_method(b, options, phase_y, context);
      if (!fit) return unexpected(fit.error());
      out.warnings.push_back(std::to_string(out.rejected_radius) + " samples outside the radius band rejected");
    }
  }
  out.params = fit->params;
  out.positions = fit->positions;
  out.coverage_deg = fit->coverage_deg;
  for (auto& w : fit->warnings) out.warnings.push_back(std::move(w));
  out.samples = b.size();
  out.has_zero = needs_reference(options.method);

  // Noise: the scatter at rest when the bench gives it (no model enters), else the fit's residuals
  // with their degrees of freedom (the ellipse's distances without a reference).
  // Both fallbacks can only overestimate (harmonics the ellipse does not model; motion between
  // samples in time order), so the smaller one is taken.
  const Scatter scatter = within_position_sigma(b);
  const double in_time = second_difference_sigma(b);
  if (scatter.dof >= 10) {
    out.noise_sigma = scatter.sigma;
    out.noise_source = "within-position scatter";
  } else if (in_time > 0.0 && in_time < fit->sigma) {
    out.noise_sigma = in_time;
    out.noise_source = "second differences in time order";
  } else {
    out.noise_sigma = fit->sigma;
    out.noise_source = needs_reference(options.method) ? "fit residuals" : "distances to the fitted ellipse";
  }
  // The bound of exactly these samples' angles, over the arc they cover.
  const double amplitude = std::sqrt(out.params.amplitude_x * out.params.amplitude_y);
  calib::DesignBound unit;
  if (out.has_zero) {
    calib::AngleHistogram h;
    for (const calib::EolSample& s : b.samples) h.add(s.reference_deg);
    out.distinct_angles = h.distinct_angles();
    unit = calib::reference_design_bound(out.params, calib::harmonic_orders_of(out.params), h, 1.0);
  } else {
    const calib::AngleHistogram h = calib::angles_on(b.samples, out.params);
    out.distinct_angles = h.distinct_angles();
    unit = calib::reference_free_design_bound(out.params, h, 1.0);
  }
  (void)amplitude;
  out.crb_rms_deg = unit.arc_rms_rad * out.noise_sigma * kDegPerRad;
  out.crb_turn_rms_deg = unit.turn_rms_rad * out.noise_sigma * kDegPerRad;

  // Residuals: calibrated angle − reference over the paired samples.
  auto corrector = corrector_for(out.params, out.temperature_c);
  if (!corrector) return unexpected(corrector.error());
  double s_sum = 0.0, c_sum = 0.0;
  std::size_t paired = 0;
  const auto error_of = [&](const calib::EolSample& s) {
    return calib::wrap_deg(corrector->apply(s.x, s.y, out.temperature_c).angle_deg - s.reference_deg);
  };
  for (const calib::EolSample& s : b.samples) {
    if (std::isnan(s.reference_deg)) continue;
    const double e = error_of(s);
    s_sum += std::sin(e * kRadPerDeg);
    c_sum += std::cos(e * kRadPerDeg);
    ++paired;
  }
  if (paired > 0) {
    // The zero is not observable without a reference method: remove the mean (circular, errors are small).
    const double constant = out.has_zero ? 0.0 : std::atan2(s_sum, c_sum) * kDegPerRad;
    double ss = 0.0, peak = 0.0;
    for (const calib::EolSample& s : b.samples) {
      if (std::isnan(s.reference_deg)) continue;
      const double d = calib::wrap_deg(error_of(s) - constant);
      ss += d * d;
      peak = std::max(peak, std::fabs(d));
    }
    out.residual_rms_deg = std::sqrt(ss / static_cast<double>(paired));
    out.residual_peak_deg = peak;
  }
  if (out.has_zero) check_pairing(b, out.params, out.warnings);
  return out;
}

}  // namespace anglegw::eol::detail
