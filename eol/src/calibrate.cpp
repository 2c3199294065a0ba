// anglegw calibrate: pairing, samples at the ADC rails, grouping by temperature, one set per group.
#include "anglegw/eol/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bench_samples.hpp"
#include "calibrate_set.hpp"

namespace anglegw::eol {

namespace {

std::string fmt(const char* format, double a) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, a);
  return buffer;
}

// Temperature grouping: explicit bin edges, or clustering of 1 °C bins (dense bins — at least 1 % of
// the samples and 20 — are plateaus, neighbours merged; the others are left out).
class TemperatureGrouping {
 public:
  // each(f) calls f(t) for every sample's temperature (twice: range, then counts).
  template <typename ForEach>
  TemperatureGrouping(const ForEach& each, std::span<const double> edges) : edges_(edges.begin(), edges.end()) {
    std::sort(edges_.begin(), edges_.end());
    if (!edges_.empty()) return;
    double lo = INFINITY, hi = -INFINITY;
    std::size_t count = 0;
    each([&](double t) {
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      ++count;
    });
    if (count == 0) return;
    lo_ = std::floor(lo);
    const auto bins = static_cast<std::size_t>(std::floor(hi) - lo_) + 1;
    if (bins > 2000) return;  // absurd range: one set
    std::vector<std::size_t> n(bins, 0);
    each([&](double t) { ++n[bin_of(t, bins)]; });
    const std::size_t dense = std::max<std::size_t>(20, count / 100);
    cluster_.assign(bins, -1);
    int clusters = 0;
    for (std::size_t b = 0; b < bins; ++b) {
      if (n[b] < dense) continue;
      cluster_[b] = (b > 0 && cluster_[b - 1] >= 0) ? cluster_[b - 1] : clusters++;
    }
    if (clusters == 0) cluster_.clear();  // no plateau: one set
  }
  // Group of a temperature; −1: left out (between plateaus).
  [[nodiscard]] int group_of(double t) const {
    if (!edges_.empty()) return static_cast<int>(std::upper_bound(edges_.begin(), edges_.end(), t) - edges_.begin());
    if (cluster_.empty()) return 0;
    return cluster_[bin_of(t, cluster_.size())];
  }

 private:
  [[nodiscard]] std::size_t bin_of(double t, std::size_t bins) const {
    return std::min(bins - 1, static_cast<std::size_t>(std::max(0.0, std::floor(t) - lo_)));
  }
  std::vector<double> edges_;
  double lo_ = 0.0;
  std::vector<int> cluster_;
};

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
  const TemperatureGrouping grouping(
      [&](const auto& f) {
        for (double t : temperatures_c) f(t);
      },
      edges);
  std::vector<int> group(temperatures_c.size(), 0);
  for (std::size_t i = 0; i < temperatures_c.size(); ++i) group[i] = grouping.group_of(temperatures_c[i]);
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
  result.rejected_saturated = log.saturated;
  result.log_samples = log.samples.size();
  result.has_reference = !log.references.empty();
  if (log.samples.empty()) return unexpected(Error::bad_data(std::string("no valid SENSOR_RAW sample in the log")));

  const detail::TimeOrdered ordered(log);
  const std::span<const RawSample> samples = ordered.samples();
  detail::Pairing pairing = detail::pair(samples, log, options.pairing);
  result.bench = pairing.summary.bench;
  result.paired = pairing.summary.paired;
  result.unpaired = pairing.summary.unpaired;
  const bool reference = needs_reference(options.method);
  if (reference) {
    if (!result.has_reference)
      return unexpected(Error::bad_data(std::string(to_string(options.method)) +
                        " needs reference angles (REF_ANGLE frames) and the log has none: use --method ellipse or "
                        "minmax, or log the bench encoder"));
    if (result.paired == 0)
      return unexpected(Error::bad_data("no sample could be paired with a reference angle (" + std::to_string(log.references.size()) +
                        " REF_ANGLE frames, " + to_string(result.bench) +
                        " bench): check --pairing-window / --ref-latency and that the encoder is logged"));
  }
  // What the fits may use: not at a rail, not in a stepping position that had a sample at a rail,
  // paired when the method needs a reference.
  const auto position_of = [&](std::size_t i) { return pairing.position.empty() ? -1 : pairing.position[i]; };
  const auto reference_of = [&](std::size_t i) { return pairing.reference_deg.empty() ? NAN : pairing.reference_deg[i]; };
  detail::SetContext context;
  context.saturated = log.saturated;
  context.stepping = result.bench == BenchKind::kStepping;
  std::vector<bool> listed(pairing.saturated_position.size(), false);
  std::size_t in_rail_positions = 0;
  const auto usable = [&](std::size_t i) {
    const std::int32_t position = position_of(i);
    const bool rail_position = position >= 0 && pairing.saturated_position[static_cast<std::size_t>(position)];
    if (rail_position && !listed[static_cast<std::size_t>(position)]) {
      listed[static_cast<std::size_t>(position)] = true;
      context.saturated_positions.push_back(reference_of(i));
    }
    if (samples[i].saturated) return false;
    if (rail_position) {
      ++in_rail_positions;
      return false;
    }
    return !reference || !std::isnan(reference_of(i));
  };
  std::vector<bool> use(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) use[i] = usable(i);
  if (!context.saturated_positions.empty())
    result.warnings.push_back(std::to_string(context.saturated_positions.size()) +
                              " stepping positions left out: samples there were at the ADC rails (" +
                              std::to_string(in_rail_positions) + " more samples of these positions not used)");

  // Groups by temperature, each kept compact (32 bytes per sample) and fitted in turn.
  const auto each_used = [&](const auto& f) {
    for (std::size_t i = 0; i < samples.size(); ++i)
      if (use[i]) f(static_cast<double>(samples[i].temperature_c));
  };
  const TemperatureGrouping grouping = options.split_temperature
                                           ? TemperatureGrouping(each_used, options.temperature_edges)
                                           : TemperatureGrouping([](const auto&) {}, {});
  int groups = 0;
  std::vector<std::size_t> sizes;
  each_used([&](double t) {
    const int g = grouping.group_of(t);
    if (g < 0) {
      ++result.excluded_temperature;
      return;
    }
    if (static_cast<std::size_t>(g) >= sizes.size()) sizes.resize(static_cast<std::size_t>(g) + 1, 0);
    ++sizes[static_cast<std::size_t>(g)];
    groups = std::max(groups, g + 1);
  });
  const std::size_t largest = sizes.empty() ? 0 : *std::max_element(sizes.begin(), sizes.end());
  for (int g = 0; g < groups; ++g) {
    const std::size_t n = sizes[static_cast<std::size_t>(g)];
    if (n == 0) continue;
    double t0 = 0.0;
    detail::BenchSamples bench;
    bench.reserve(n);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (!use[i] || grouping.group_of(samples[i].temperature_c) != g) continue;
      if (bench.size() == 0) t0 = samples[i].temperature_c;
      bench.push_back({reference_of(i), samples[i].x, samples[i].y}, samples[i].temperature_c, position_of(i));
    }
    if (static_cast<double>(n) < options.min_set_fraction * static_cast<double>(largest)) {
      result.excluded_temperature += n;
      result.warnings.push_back("a temperature group of " + std::to_string(n) + " samples (around " +
                                fmt("%.1f °C", t0) + ") is too small and was left out");
      continue;
    }
    auto set = detail::fit_set(std::move(bench), options, context);
    if (!set) return unexpected(Error::bad_data("set at " + fmt("%.1f °C", t0) + " (" + std::to_string(n) + " samples): " + set.error()));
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
