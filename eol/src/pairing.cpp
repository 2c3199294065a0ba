#include "anglegw/eol/pairing.hpp"

#include <algorithm>
#include <cmath>

#include "anglegw/protocol/signal_range.hpp"

namespace anglegw::eol {

namespace {

using protocol::MessageSlot;
using protocol::Role;

bool same_key(const protocol::BoundMessage* message, const protocol::Frame& frame) {
  return message != nullptr && message->id == frame.id && message->extended == frame.extended;
}

bool has_e2e(const protocol::BoundMessage* message) {
  return message != nullptr && (message->checksum_signal >= 0 || message->counter_signal >= 0);
}

// The rails: the configured ADC range, else each channel's signal range (int16 when unknown).
calib::RailDetector rails_of(const protocol::ResolvedRoles& roles, const std::optional<calib::AdcRange>& adc_range) {
  if (adc_range) return calib::RailDetector(*adc_range);
  const auto range = [&](Role role) {
    const auto r = protocol::readable_range(roles, role);
    return r ? calib::AdcRange{r->min, r->max} : calib::AdcRange{};
  };
  return calib::RailDetector(range(Role::kRawX), range(Role::kRawY));
}

}  // namespace

EolCollector::EolCollector(const protocol::ResolvedRoles& roles, std::optional<calib::AdcRange> adc_range)
    : roles_(&roles), rails_(rails_of(roles, adc_range)) {
  if (const auto* m = roles.message(MessageSlot::kSensorRaw); has_e2e(m)) {
    sensor_e2e_ = protocol::E2eChecker(m->e2e);
    check_sensor_ = true;
  }
  if (const auto* m = roles.message(MessageSlot::kReference); has_e2e(m)) {
    reference_e2e_ = protocol::E2eChecker(m->e2e);
    check_reference_ = true;
  }
  if (const auto* m = roles.message(MessageSlot::kReference); m != nullptr && m->message != nullptr)
    log_.reference_cycle_ms = static_cast<double>(m->message->cycle_time_ms.value_or(0));
  if (const auto* m = roles.message(MessageSlot::kCalibParams); has_e2e(m)) {
    params_e2e_ = protocol::E2eChecker(m->e2e);
    check_params_ = true;
  }
}

void EolCollector::add(const protocol::Frame& frame) {
  ++log_.frames;
  if (frame.is_error() || frame.is_rtr()) return;
  const auto payload = frame.payload();
  if (same_key(roles_->message(MessageSlot::kSensorRaw), frame)) {
    ++log_.sensor_frames;
    if (check_sensor_ && !sensor_e2e_.check(frame).accepted()) {
      ++log_.rejected_e2e;
      return;
    }
    const auto x = roles_->read(Role::kRawX, payload);
    const auto y = roles_->read(Role::kRawY, payload);
    const auto status = roles_->read(Role::kSensorStatus, payload);
    if (!x || !y || !std::isfinite(*x) || !std::isfinite(*y) || (status && *status != 0.0)) {
      ++log_.rejected_status;
      return;
    }
    if (const auto t = roles_->read(Role::kTemperature, payload); t && std::isfinite(*t)) last_temperature_c_ = *t;
    const bool saturated = rails_.at_rail(*x, *y);
    log_.saturated += saturated ? 1 : 0;
    log_.samples.push_back({frame.timestamp_ns, static_cast<float>(*x), static_cast<float>(*y),
                            static_cast<float>(last_temperature_c_), saturated});
    return;
  }
  if (same_key(roles_->message(MessageSlot::kReference), frame)) {
    ++log_.reference_frames;
    if (check_reference_ && !reference_e2e_.check(frame).accepted()) {
      ++log_.rejected_reference_e2e;
      return;
    }
    const auto angle = roles_->read(Role::kReferenceAngle, payload);
    if (!angle || !std::isfinite(*angle)) {
      ++log_.rejected_reference_e2e;
      return;
    }
    const auto in_position = roles_->read(Role::kReferenceInPosition, payload);
    log_.references.push_back({frame.timestamp_ns, *angle, in_position.value_or(0.0) != 0.0});
    return;
  }
  if (same_key(roles_->message(MessageSlot::kCalibParams), frame)) {
    if (check_params_ && !params_e2e_.check(frame).accepted()) return;
    const auto page = roles_->read(Role::kCalibPage, payload);
    if (!page || *page < 0.0 || *page > 6.0) return;
    const int p = static_cast<int>(*page);
    static constexpr Role kPageRoles[7] = {Role::kOffsetX,    Role::kOffsetY,    Role::kAmplitudeX,    Role::kAmplitudeY,
                                           Role::kPhaseShift, Role::kZeroOffset, Role::kSetTemperature};
    const auto value = roles_->read(kPageRoles[p], payload);
    if (!value) return;
    double* fields[7] = {&pending_.offset_x,        &pending_.offset_y,        &pending_.amplitude_x,
                         &pending_.amplitude_y,     &pending_.phase_shift_deg, &pending_.zero_offset_deg,
                         &pending_.temperature_c};
    *fields[p] = *value;
    if (const auto source = roles_->read(Role::kParamsCalibSource, payload)) pending_.source = static_cast<int>(*source);
    pages_seen_ |= 1u << p;
    if (pages_seen_ == 0x7Fu) {
      pending_.timestamp_ns = frame.timestamp_ns;
      log_.params.push_back(pending_);
      pages_seen_ = 0;
    }
  }
}

Result<EolLog, Error> read_eol_log(const std::string& path, const protocol::ResolvedRoles& roles,
                                   const protocol::LogReadOptions& options, std::optional<calib::AdcRange> adc_range) {
  auto reader = protocol::LogReader::open(path, options);
  if (!reader) return unexpected(reader.error());
  EolCollector collector(roles, adc_range);
  protocol::LogRecord record;
  while (true) {
    auto more = reader->next(record);
    if (!more) return unexpected(more.error());
    if (!more.value()) break;
    collector.add(record.frame);
  }
  EolLog log = collector.take();
  log.malformed_lines = reader->malformed();
  log.skipped_lines = reader->skipped();
  log.first_errors = reader->first_errors();
  return log;
}

const char* to_string(BenchKind kind) noexcept {
  switch (kind) {
    case BenchKind::kAuto: return "auto";
    case BenchKind::kStepping: return "stepping";
    case BenchKind::kContinuous: return "continuous";
  }
  return "auto";
}

PairingSummary pair_each(std::span<const RawSample> samples, std::span<const ReferenceSample> references,
                         const PairingOptions& options,
                         const std::function<void(std::size_t, double, std::int32_t)>& paired) {
  PairingSummary result;
  std::vector<ReferenceSample> refs(references.begin(), references.end());
  std::stable_sort(refs.begin(), refs.end(),
                   [](const ReferenceSample& a, const ReferenceSample& b) { return a.timestamp_ns < b.timestamp_ns; });
  result.bench = options.bench;
  if (result.bench == BenchKind::kAuto) {
    const bool stepping = std::any_of(refs.begin(), refs.end(), [](const ReferenceSample& r) { return r.in_position; });
    result.bench = stepping ? BenchKind::kStepping : BenchKind::kContinuous;
  }
  const auto window_ns = static_cast<std::int64_t>(std::llround(options.window_ms * 1e6));
  const auto latency_ns = static_cast<std::int64_t>(std::llround(options.latency_ms * 1e6));
  const auto gap_ns = static_cast<std::int64_t>(std::llround(options.max_gap_ms * 1e6));
  const auto same_angle = [](double a, double b) { return std::fabs(std::remainder(a - b, 360.0)) < 1e-4; };
  // A frame off the encoder's cycle: none one cycle (±2 %) before or after it.
  const auto cycle_ns = static_cast<std::int64_t>(std::llround(options.cycle_ms * 1e6));
  const auto frame_near = [&](std::int64_t t) {
    const std::int64_t tolerance = cycle_ns / 50;
    const auto it = std::lower_bound(refs.begin(), refs.end(), t - tolerance,
                                     [](const ReferenceSample& r, std::int64_t v) { return r.timestamp_ns < v; });
    return it != refs.end() && it->timestamp_ns <= t + tolerance;
  };
  const auto departure_frame = [&](std::size_t k) {
    return cycle_ns > 0 && !refs[k].in_position && !frame_near(refs[k].timestamp_ns - cycle_ns) &&
           !frame_near(refs[k].timestamp_ns + cycle_ns);
  };

  // Position runs (stepping) and the unwrapped angle (continuous), per reference frame.
  std::vector<std::int32_t> run(refs.size(), -1);
  std::vector<double> unwrapped(refs.size(), 0.0);
  std::int32_t runs = 0;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    if (refs[i].in_position) {
      const bool same = i > 0 && refs[i - 1].in_position && same_angle(refs[i - 1].angle_deg, refs[i].angle_deg);
      run[i] = same ? run[i - 1] : runs++;
    }
    unwrapped[i] = i == 0 ? refs[i].angle_deg
                          : unwrapped[i - 1] + std::remainder(refs[i].angle_deg - refs[i - 1].angle_deg, 360.0);
  }
  result.positions = static_cast<std::size_t>(runs);

  std::size_t next = 0;  // first reference strictly after the current time
  for (std::size_t index = 0; index < samples.size(); ++index) {
    const std::int64_t t = samples[index].timestamp_ns;
    bool ok = false;
    double reference = 0.0;
    std::int32_t position = -1;
    if (result.bench == BenchKind::kStepping) {
      // Resting for sure only between two in-position frames of the same position, or before the
      // frame that says the table left.
      while (next < refs.size() && refs[next].timestamp_ns <= t) ++next;
      if (next > 0 && next < refs.size()) {
        const ReferenceSample& r0 = refs[next - 1];
        const ReferenceSample& r1 = refs[next];
        const bool still = r1.in_position ? run[next - 1] == run[next] : departure_frame(next);
        if (r0.in_position && still && t - r0.timestamp_ns <= window_ns && r1.timestamp_ns - t <= window_ns) {
          reference = r0.angle_deg;
          position = run[next - 1];
          ok = true;
        }
      }
    } else {
      const std::int64_t target = t + latency_ns;
      while (next < refs.size() && refs[next].timestamp_ns <= target) ++next;
      if (next > 0 && next < refs.size()) {
        const ReferenceSample& r0 = refs[next - 1];
        const ReferenceSample& r1 = refs[next];
        const std::int64_t span = r1.timestamp_ns - r0.timestamp_ns;
        if (span > 0 && span <= gap_ns && !r0.in_position && !r1.in_position) {
          const double w = static_cast<double>(target - r0.timestamp_ns) / static_cast<double>(span);
          reference = unwrapped[next - 1] + w * (unwrapped[next] - unwrapped[next - 1]);
          ok = true;
        }
      } else if (next > 0 && refs[next - 1].timestamp_ns == target && !refs[next - 1].in_position) {
        reference = unwrapped[next - 1];
        ok = true;
      }
    }
    if (ok) {
      ++result.paired;
      paired(index, reference, position);
    } else {
      ++result.unpaired;
    }
  }
  return result;
}

PairingResult pair_samples(std::span<const RawSample> samples, std::span<const ReferenceSample> references,
                           const PairingOptions& options) {
  std::vector<RawSample> sorted(samples.begin(), samples.end());
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const RawSample& a, const RawSample& b) { return a.timestamp_ns < b.timestamp_ns; });
  PairingResult result;
  const PairingSummary summary =
      pair_each(sorted, references, options, [&](std::size_t index, double reference, std::int32_t position) {
        const RawSample& s = sorted[index];
        result.paired.push_back({s.timestamp_ns, s.x, s.y, s.temperature_c, reference, position, index});
      });
  result.bench = summary.bench;
  result.unpaired = summary.unpaired;
  result.positions = summary.positions;
  return result;
}

}  // namespace anglegw::eol
