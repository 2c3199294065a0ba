#include "anglegw/eol/pairing.hpp"

#include <algorithm>
#include <cmath>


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

}  // namespace

EolCollector::EolCollector(const protocol::ResolvedRoles& roles) : roles_(&roles) {
  if (const auto* m = roles.message(MessageSlot::kSensorRaw); has_e2e(m)) {
    sensor_e2e_ = protocol::E2eChecker(m->e2e);
    check_sensor_ = true;
  }
  if (const auto* m = roles.message(MessageSlot::kReference); has_e2e(m)) {
    reference_e2e_ = protocol::E2eChecker(m->e2e);
    check_reference_ = true;
  }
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
    log_.samples.push_back({frame.timestamp_ns, *x, *y, last_temperature_c_});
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
                                   const protocol::LogReadOptions& options) {
  auto reader = protocol::LogReader::open(path, options);
  if (!reader) return unexpected(reader.error());
  EolCollector collector(roles);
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

PairingResult pair_samples(std::span<const RawSample> samples, std::span<const ReferenceSample> references,
                           const PairingOptions& options) {
  PairingResult result;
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

  // Position runs (stepping) and the unwrapped angle (continuous), per reference frame.
  std::vector<int> run(refs.size(), -1);
  std::vector<double> unwrapped(refs.size(), 0.0);
  int runs = 0;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    if (refs[i].in_position) {
      const bool same = i > 0 && refs[i - 1].in_position && std::fabs(refs[i - 1].angle_deg - refs[i].angle_deg) < 1e-4;
      run[i] = same ? run[i - 1] : runs++;
    }
    if (i == 0) {
      unwrapped[i] = refs[i].angle_deg;
    } else {
      double d = std::fmod(refs[i].angle_deg - refs[i - 1].angle_deg, 360.0);
      if (d > 180.0) d -= 360.0;
      if (d <= -180.0) d += 360.0;
      unwrapped[i] = unwrapped[i - 1] + d;
    }
  }
  result.positions = static_cast<std::size_t>(runs);

  std::vector<RawSample> sorted(samples.begin(), samples.end());
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const RawSample& a, const RawSample& b) { return a.timestamp_ns < b.timestamp_ns; });
  result.paired.reserve(sorted.size());
  std::size_t next = 0;  // first reference strictly after the current time
  for (std::size_t index = 0; index < sorted.size(); ++index) {
    const RawSample& s = sorted[index];
    PairedSample p{s.timestamp_ns, s.x, s.y, s.temperature_c, 0.0, -1, index};
    bool ok = false;
    if (result.bench == BenchKind::kStepping) {
      while (next < refs.size() && refs[next].timestamp_ns <= s.timestamp_ns) ++next;
      if (next > 0) {
        const ReferenceSample& r = refs[next - 1];
        if (r.in_position && s.timestamp_ns - r.timestamp_ns <= window_ns) {
          p.reference_deg = r.angle_deg;
          p.position = run[next - 1];
          ok = true;
        }
      }
    } else {
      const std::int64_t target = s.timestamp_ns + latency_ns;
      while (next < refs.size() && refs[next].timestamp_ns <= target) ++next;
      if (next > 0 && next < refs.size()) {
        const ReferenceSample& r0 = refs[next - 1];
        const ReferenceSample& r1 = refs[next];
        const std::int64_t span = r1.timestamp_ns - r0.timestamp_ns;
        if (span > 0 && span <= gap_ns && !r0.in_position && !r1.in_position) {
          const double w = static_cast<double>(target - r0.timestamp_ns) / static_cast<double>(span);
          p.reference_deg = unwrapped[next - 1] + w * (unwrapped[next] - unwrapped[next - 1]);
          ok = true;
        }
      } else if (next > 0 && refs[next - 1].timestamp_ns == target && !refs[next - 1].in_position) {
        p.reference_deg = unwrapped[next - 1];
        ok = true;
      }
    }
    if (ok) result.paired.push_back(p);
    else ++result.unpaired;
  }
  return result;
}

}  // namespace anglegw::eol
