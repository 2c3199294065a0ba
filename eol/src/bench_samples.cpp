// The compact time-ordered view of a bench log shared by calibrate and report.
#include "bench_samples.hpp"

#include <algorithm>
#include <cmath>

namespace anglegw::eol::detail {

TimeOrdered::TimeOrdered(const EolLog& log) {
  const auto earlier = [](const RawSample& a, const RawSample& b) { return a.timestamp_ns < b.timestamp_ns; };
  if (std::is_sorted(log.samples.begin(), log.samples.end(), earlier)) {
    view_ = log.samples;
    return;
  }
  sorted_ = log.samples;
  std::stable_sort(sorted_.begin(), sorted_.end(), earlier);
  view_ = sorted_;
}

Pairing pair(std::span<const RawSample> samples, const EolLog& log, const PairingOptions& options) {
  Pairing p;
  p.summary.unpaired = samples.size();
  if (log.references.empty()) return p;
  p.reference_deg.assign(samples.size(), NAN);
  p.position.assign(samples.size(), -1);
  PairingOptions o = options;
  if (o.cycle_ms <= 0.0) o.cycle_ms = log.reference_cycle_ms;
  p.summary = pair_each(samples, log.references, o, [&](std::size_t i, double reference, std::int32_t position) {
    p.reference_deg[i] = reference;
    p.position[i] = position;
  });
  p.saturated_position.assign(p.summary.positions, false);
  for (std::size_t i = 0; i < samples.size(); ++i)
    if (samples[i].saturated && p.position[i] >= 0) p.saturated_position[static_cast<std::size_t>(p.position[i])] = true;
  return p;
}

}  // namespace anglegw::eol::detail
