// anglegw calibrate: grouping by temperature, the four methods, radius rejection, residuals, bound.
#include "anglegw/eol/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "anglegw/calib/crb.hpp"
#include "anglegw/calib/ellipse.hpp"
#include "anglegw/calib/eol.hpp"

namespace anglegw::eol {

namespace {

using calib::kDegPerRad;
using calib::kRadPerDeg;

struct Item {
  std::int64_t timestamp_ns = 0;
  double x = 0.0, y = 0.0, temperature_c = 25.0;
  double reference_deg = NAN;  // NaN: unpaired
  int position = -1;
};

std::string fmt(const char* format, double a) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, a);
  return buffer;
}

std::string calib_message(const calib::CalibError& error) {
  return std::string(calib::to_string(error.status)) + ": " + error.message;
}

// Per-channel noise σ from second differences in time order (robust: median absolute deviation), so
// that neither the model nor the harmonics enter it. Var(x[i+1] − 2x[i] + x[i−1]) = 6σ².
double noise_sigma(const std::vector<Item>& items) {
  if (items.size() < 5) return 0.0;
  std::vector<double> d;
  d.reserve(2 * items.size());
  for (std::size_t i = 1; i + 1 < items.size(); ++i) {
    d.push_back(std::fabs(items[i + 1].x - 2.0 * items[i].x + items[i - 1].x));
    d.push_back(std::fabs(items[i + 1].y - 2.0 * items[i].y + items[i - 1].y));
  }
  std::vector<double> sorted = d;
  auto mid = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
  std::nth_element(sorted.begin(), mid, sorted.end());
  // The median locates the bulk (moves and jumps are outliers); the RMS of the differences within
  // 5 robust σ then gives σ without the bias the median has on integer ADC codes.
  const double limit = std::max(5.0 * 1.4826 * *mid, 1.0);
  double ss = 0.0;
  std::size_t n = 0;
  for (double v : d) {
    if (v > limit) continue;
    ss += v * v;
    ++n;
  }
  return n > 0 ? std::sqrt(ss / static_cast<double>(n) / 6.0) : 0.0;
}

struct Fit {
  calib::SensorParams params;
  double coverage_deg = 360.0;
  std::size_t positions = 0;
  std::vector<std::string> warnings;
};

// Averages the samples at each stepping position (all turns) and checks for N equally spaced
// positions over one turn, naming what is missing.
Result<std::vector<calib::EolSample>, std::string> average_positions(const std::vector<Item>& items) {
  std::map<long long, std::array<double, 4>> sums;  // key: angle in millidegrees -> Σx, Σy, n, angle
  bool any_position = false;
  for (const Item& it : items) {
    if (it.position < 0) continue;
    any_position = true;
    double a = std::fmod(it.reference_deg, 360.0);
    if (a < 0.0) a += 360.0;
    const long long key = std::llround(a * 1000.0) % 360000;
    auto& s = sums[key];
    s[0] += it.x;
    s[1] += it.y;
    s[2] += 1.0;
    s[3] = static_cast<double>(key) / 1000.0;
  }
  if (!any_position)
    return unexpected(std::string(
        "dft needs a stepping bench (REF_ANGLE with REF_IN_POSITION = 1 at each of N equally spaced positions); "
        "this log has no in-position reference (continuous table?): use --method nllsq"));
  std::vector<double> angles;
  for (const auto& [key, s] : sums) angles.push_back(s[3]);
  const std::size_t n = angles.size();
  if (n < 4)
    return unexpected("dft needs at least 4 equally spaced positions over a full turn; the log has " +
                      std::to_string(n));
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
    return unexpected(message + ". Log a full turn of the stepping bench, or use --method nllsq");
  }
  std::vector<calib::EolSample> out;
  for (const auto& [key, s] : sums) out.push_back({s[3], s[0] / s[2], s[1] / s[2]});
  return out;
}

// Drops harmonic terms not above `sigmas` standard errors (every estimated harmonic adds noise).
void threshold_harmonics(calib::SensorParams& p, double sigma, std::size_t n, double sigmas) {
  if (n == 0) return;
  const double limit = sigmas * sigma * std::sqrt(2.0 / static_cast<double>(n));
  for (int h = 2; h <= calib::kMaxHarmonicOrder; ++h) {
    auto& t = p.harmonics[static_cast<std::size_t>(h)];
    if (std::max(std::hypot(t.x_cos, t.x_sin), std::hypot(t.y_cos, t.y_sin)) <= limit) t = calib::HarmonicTerm{};
  }
}

Result<Fit, std::string> fit_minmax(const std::vector<Item>& items, double phase_y_deg) {
  double x_min = INFINITY, x_max = -INFINITY, y_min = INFINITY, y_max = -INFINITY;
  for (const Item& it : items) {
    x_min = std::min(x_min, it.x);
    x_max = std::max(x_max, it.x);
    y_min = std::min(y_min, it.y);
    y_max = std::max(y_max, it.y);
  }
  Fit fit;
  calib::SensorParams& p = fit.params;
  p.offset_x = 0.5 * (x_max + x_min);
  p.offset_y = 0.5 * (y_max + y_min);
  p.amplitude_x = 0.5 * (x_max - x_min);
  p.amplitude_y = 0.5 * (y_max - y_min);
  if (!(p.amplitude_x > 0.0) || !(p.amplitude_y > 0.0)) return unexpected(std::string("minmax: constant signals"));
  constexpr double kQuadrants[4] = {45.0, 135.0, -135.0, -45.0};
  std::array<double, 4> m_sum{};
  std::array<std::size_t, 4> m_n{};
  std::uint64_t sectors = 0;
  for (const Item& it : items) {
    const double x1 = (it.x - p.offset_x) / p.amplitude_x, y1 = (it.y - p.offset_y) / p.amplitude_y;
    const double psi = std::atan2(y1, x1) * kDegPerRad;
    sectors |= std::uint64_t{1} << std::clamp(static_cast<int>((psi + 180.0) / 10.0), 0, 35);
    for (std::size_t q = 0; q < 4; ++q) {
      if (std::fabs(calib::wrap_deg(psi - kQuadrants[q])) <= 2.0) {
        m_sum[q] += std::hypot(x1, y1);
        ++m_n[q];
      }
    }
  }
  const int covered = __builtin_popcountll(sectors);
  fit.coverage_deg = 10.0 * covered;
  if (covered < 36 || m_n[0] == 0 || m_n[1] == 0 || m_n[2] == 0 || m_n[3] == 0)
    return unexpected("minmax needs a full turn (all 36 sectors of 10° and samples within ±2° of 45/135/225/315°); "
                      "the samples cover " + fmt("%.0f°", fit.coverage_deg));
  const auto mean = [&](std::size_t q) { return m_sum[q] / static_cast<double>(m_n[q]); };
  const double m45 = 0.5 * (mean(0) + mean(2)), m135 = 0.5 * (mean(1) + mean(3));
  const double shift_deg = 2.0 * std::atan2(m45 - m135, m45 + m135) * kDegPerRad;
  p.phase_y_deg = phase_y_deg;
  p.phase_x_deg = phase_y_deg - shift_deg;
  return fit;
}

Result<Fit, std::string> fit_items(CalibMethod method, const std::vector<Item>& items, const CalibrateOptions& options,
                                   double phase_y_deg) {
  Fit fit;
  switch (method) {
    case CalibMethod::kNllsq: {
      std::vector<calib::EolSample> s;
      s.reserve(items.size());
      for (const Item& it : items) s.push_back({it.reference_deg, it.x, it.y});
      calib::NllsqOptions o;
      int k = options.harmonic_order < 0 ? 5 : options.harmonic_order;
      while (k > 1 && static_cast<int>(s.size()) < 4 * k + 8) --k;  // keep the fit well determined
      o.harmonic_order = std::max(1, k);
      auto r = calib::fit_nllsq(s, o);
      if (!r) return unexpected("nllsq: " + calib_message(r.error()));
      fit.params = r->params;
      if (options.harmonic_order < 0) threshold_harmonics(fit.params, r->noise_sigma, s.size(), 4.0);
      fit.warnings = r->warnings;
      return fit;
    }
    case CalibMethod::kDft: {
      auto averaged = average_positions(items);
      if (!averaged) return unexpected(averaged.error());
      calib::DftOptions o;
      o.harmonic_order = options.harmonic_order;
      auto r = calib::fit_dft(averaged.value(), o);
      if (!r) return unexpected("dft: " + calib_message(r.error()));
      fit.params = r->params;
      fit.positions = averaged->size();
      fit.warnings = r->warnings;
      return fit;
    }
    case CalibMethod::kEllipse: {
      std::vector<calib::XY> s;
      s.reserve(items.size());
      for (const Item& it : items) s.push_back({it.x, it.y});
      calib::EllipseFitOptions o;
      o.phase_y_deg = phase_y_deg;
      auto r = calib::fit_ellipse(s, o);
      if (!r) return unexpected("ellipse: " + calib_message(r.error()));
      fit.params = r->params;
      fit.coverage_deg = r->coverage_deg;
      return fit;
    }
    case CalibMethod::kMinMax:
      return fit_minmax(items, phase_y_deg);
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

Result<CalibrationSetResult, std::string> fit_group(std::vector<Item> items, const CalibrateOptions& options) {
  CalibrationSetResult out;
  double t_sum = 0.0;
  out.temperature_min_c = INFINITY;
  out.temperature_max_c = -INFINITY;
  for (const Item& it : items) {
    t_sum += it.temperature_c;
    out.temperature_min_c = std::min(out.temperature_min_c, it.temperature_c);
    out.temperature_max_c = std::max(out.temperature_max_c, it.temperature_c);
  }
  out.temperature_c = t_sum / static_cast<double>(items.size());
  const double phase_y = options.previous ? options.previous->eol_params_at(out.temperature_c).phase_y_deg : 0.0;
  out.noise_sigma = noise_sigma(items);

  auto fit = fit_items(options.method, items, options, phase_y);
  if (!fit) return unexpected(fit.error());
  // Radius rejection against the first fit, then one refit.
  {
    auto corrector = corrector_for(fit->params, out.temperature_c);
    if (!corrector) return unexpected(corrector.error());
    std::vector<Item> kept;
    kept.reserve(items.size());
    for (const Item& it : items) {
      const double r = corrector->apply(it.x, it.y, out.temperature_c).radius;
      if (r >= options.radius_band.min && r <= options.radius_band.max) kept.push_back(it);
    }
    out.rejected_radius = items.size() - kept.size();
    if (out.rejected_radius > 0) {
      if (kept.size() < 8) return unexpected(std::string("almost every sample is outside the radius band"));
      items = std::move(kept);
      fit = fit_items(options.method, items, options, phase_y);
      if (!fit) return unexpected(fit.error());
      out.warnings.push_back(std::to_string(out.rejected_radius) + " samples outside the radius band rejected");
    }
  }
  out.params = fit->params;
  out.positions = fit->positions;
  out.coverage_deg = fit->coverage_deg;
  for (auto& w : fit->warnings) out.warnings.push_back(std::move(w));
  out.samples = items.size();
  out.has_zero = needs_reference(options.method);

  // Residuals: calibrated angle − reference over the paired samples.
  auto corrector = corrector_for(out.params, out.temperature_c);
  if (!corrector) return unexpected(corrector.error());
  std::vector<double> errors;
  double reference_min = INFINITY, reference_max = -INFINITY;
  for (const Item& it : items) {
    if (std::isnan(it.reference_deg)) continue;
    errors.push_back(calib::wrap_deg(corrector->apply(it.x, it.y, out.temperature_c).angle_deg - it.reference_deg));
    reference_min = std::min(reference_min, it.reference_deg);
    reference_max = std::max(reference_max, it.reference_deg);
  }
  if (!errors.empty()) {
    double constant = 0.0;
    if (!out.has_zero) {  // the zero is not observable: remove the mean (circular, errors are small)
      double s = 0.0, c = 0.0;
      for (double e : errors) {
        s += std::sin(e * kRadPerDeg);
        c += std::cos(e * kRadPerDeg);
      }
      constant = std::atan2(s, c) * kDegPerRad;
    }
    double ss = 0.0, peak = 0.0;
    for (double e : errors) {
      const double d = calib::wrap_deg(e - constant);
      ss += d * d;
      peak = std::max(peak, std::fabs(d));
    }
    out.residual_rms_deg = std::sqrt(ss / static_cast<double>(errors.size()));
    out.residual_peak_deg = peak;
  }
  const double amplitude = std::sqrt(out.params.amplitude_x * out.params.amplitude_y);
  const double crb = out.has_zero ? calib::crb_reference_rad(out.noise_sigma, amplitude, out.samples)
                                  : calib::crb_reference_free_rad(out.noise_sigma, amplitude, out.samples);
  out.crb_rms_deg = crb * kDegPerRad;
  return out;
}

}  // namespace

const char* to_string(CalibMethod method) noexcept {
  switch (method) {
    case CalibMethod::kNllsq: return "nllsq";
    case CalibMethod::kDft: return "dft";
    case CalibMethod::kEllipse: return "ellipse";
    case CalibMethod::kMinMax: return "minmax";
  }
  return "nllsq";
}

std::optional<CalibMethod> parse_calib_method(std::string_view name) noexcept {
  if (name == "nllsq") return CalibMethod::kNllsq;
  if (name == "dft") return CalibMethod::kDft;
  if (name == "ellipse") return CalibMethod::kEllipse;
  if (name == "minmax") return CalibMethod::kMinMax;
  return std::nullopt;
}

bool needs_reference(CalibMethod method) noexcept {
  return method == CalibMethod::kNllsq || method == CalibMethod::kDft;
}

std::vector<int> temperature_groups(std::span<const double> temperatures_c, std::span<const double> edges) {
  std::vector<int> group(temperatures_c.size(), 0);
  if (temperatures_c.empty()) return group;
  if (!edges.empty()) {
    std::vector<double> e(edges.begin(), edges.end());
    std::sort(e.begin(), e.end());
    for (std::size_t i = 0; i < temperatures_c.size(); ++i)
      group[i] = static_cast<int>(std::upper_bound(e.begin(), e.end(), temperatures_c[i]) - e.begin());
    return group;
  }
  // Clustering: 1 °C bins; dense bins (>= 1 % of the samples, >= 20) are plateaus, neighbours merged.
  const auto [lo_it, hi_it] = std::minmax_element(temperatures_c.begin(), temperatures_c.end());
  const double lo = std::floor(*lo_it);
  const auto bins = static_cast<std::size_t>(std::floor(*hi_it) - lo) + 1;
  if (bins > 2000) return group;  // absurd range: one set
  std::vector<std::size_t> count(bins, 0);
  const auto bin_of = [&](double t) { return std::min(bins - 1, static_cast<std::size_t>(std::floor(t) - lo)); };
  for (double t : temperatures_c) ++count[bin_of(t)];
  const std::size_t dense = std::max<std::size_t>(20, temperatures_c.size() / 100);
  std::vector<int> cluster(bins, -1);
  int clusters = 0;
  for (std::size_t b = 0; b < bins; ++b) {
    if (count[b] < dense) continue;
    cluster[b] = (b > 0 && cluster[b - 1] >= 0) ? cluster[b - 1] : clusters++;
  }
  if (clusters == 0) return group;  // no plateau: one set
  for (std::size_t i = 0; i < temperatures_c.size(); ++i) group[i] = cluster[bin_of(temperatures_c[i])];
  return group;
}

const CalibrationSetResult& CalibrateResult::primary() const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < sets.size(); ++i)
    if (std::fabs(sets[i].temperature_c - 25.0) < std::fabs(sets[best].temperature_c - 25.0)) best = i;
  return sets.at(best);
}

Result<CalibrateResult, Error> calibrate(const EolLog& log, const CalibrateOptions& options) {
  CalibrateResult result;
  result.method = options.method;
  result.rejected_e2e = log.rejected_e2e;
  result.rejected_reference_e2e = log.rejected_reference_e2e;
  result.rejected_status = log.rejected_status;
  result.log_samples = log.samples.size();
  result.has_reference = !log.references.empty();
  if (log.samples.empty()) return unexpected(Error::bad_data(std::string("no valid SENSOR_RAW sample in the log")));

  std::vector<RawSample> sorted = log.samples;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const RawSample& a, const RawSample& b) { return a.timestamp_ns < b.timestamp_ns; });
  std::vector<Item> all(sorted.size());
  for (std::size_t i = 0; i < sorted.size(); ++i)
    all[i] = {sorted[i].timestamp_ns, sorted[i].x, sorted[i].y, sorted[i].temperature_c, NAN, -1};
  if (result.has_reference) {
    PairingResult pairing = pair_samples(sorted, log.references, options.pairing);
    result.bench = pairing.bench;
    result.paired = pairing.paired.size();
    result.unpaired = pairing.unpaired;
    for (const PairedSample& p : pairing.paired) {
      all[p.sample_index].reference_deg = p.reference_deg;
      all[p.sample_index].position = p.position;
    }
  } else {
    result.unpaired = sorted.size();
  }
  std::vector<Item> work;
  if (needs_reference(options.method)) {
    if (!result.has_reference)
      return unexpected(Error::bad_data(std::string(to_string(options.method)) +
                        " needs reference angles (REF_ANGLE frames) and the log has none: use --method ellipse or "
                        "minmax, or log the bench encoder"));
    if (result.paired == 0)
      return unexpected(Error::bad_data("no sample could be paired with a reference angle (" + std::to_string(log.references.size()) +
                        " REF_ANGLE frames, " + to_string(result.bench) +
                        " bench): check --pairing-window / --ref-latency and that the encoder is logged"));
    for (const Item& it : all)
      if (!std::isnan(it.reference_deg)) work.push_back(it);
  } else {
    work = std::move(all);
  }

  std::vector<double> temperatures(work.size());
  for (std::size_t i = 0; i < work.size(); ++i) temperatures[i] = work[i].temperature_c;
  const std::vector<int> group = options.split_temperature ? temperature_groups(temperatures, options.temperature_edges)
                                                           : std::vector<int>(work.size(), 0);
  const int groups = group.empty() ? 0 : *std::max_element(group.begin(), group.end()) + 1;
  std::vector<std::vector<Item>> members(static_cast<std::size_t>(std::max(groups, 0)));
  for (std::size_t i = 0; i < work.size(); ++i) {
    if (group[i] < 0) ++result.excluded_temperature;
    else members[static_cast<std::size_t>(group[i])].push_back(work[i]);
  }
  std::size_t largest = 0;
  for (const auto& m : members) largest = std::max(largest, m.size());
  for (auto& m : members) {
    if (m.empty()) continue;
    if (static_cast<double>(m.size()) < options.min_set_fraction * static_cast<double>(largest)) {
      result.excluded_temperature += m.size();
      result.warnings.push_back("a temperature group of " + std::to_string(m.size()) + " samples (around " +
                                fmt("%.1f °C", m.front().temperature_c) + ") is too small and was left out");
      continue;
    }
    const double t0 = m.front().temperature_c;
    const std::size_t n = m.size();
    auto set = fit_group(std::move(m), options);
    if (!set) {
      return unexpected(Error::bad_data("set at " + fmt("%.1f °C", t0) + " (" + std::to_string(n) + " samples): " + set.error()));
    }
    result.rejected_radius += set->rejected_radius;
    result.sets.push_back(std::move(set.value()));
  }
  if (result.sets.empty()) return unexpected(Error::bad_data(std::string("no temperature group has enough samples")));
  if (result.sets.size() > calib::kMaxTemperaturePoints)
    return unexpected(Error::bad_data("the log gives " + std::to_string(result.sets.size()) + " temperature sets, at most " +
                      std::to_string(calib::kMaxTemperaturePoints) + " are stored: use --temperature-bins"));
  std::sort(result.sets.begin(), result.sets.end(),
            [](const CalibrationSetResult& a, const CalibrationSetResult& b) { return a.temperature_c < b.temperature_c; });
  return result;
}

}  // namespace anglegw::eol
