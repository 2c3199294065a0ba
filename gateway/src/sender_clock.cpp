#include "anglegw/gateway/sender_clock.hpp"

#include <algorithm>
#include <cstdlib>

namespace anglegw::gateway {

namespace {
constexpr std::int64_t kMeasureWindowNs = 1'000'000'000;  // a pause longer than this restarts it
constexpr std::int64_t kClockStepNs = 1'000'000'000;      // rx vs loop interval: a step, not jitter
}  // namespace

void SenderClock::set_configured_period_ns(std::int64_t period_ns) noexcept {
  configured_period_ns_ = period_ns;
  if (!period_measured_) input_period_ns_ = period_ns;
}

std::int64_t SenderClock::input_timeout_ns(double cycles) const noexcept {
  const std::int64_t cycle = std::max(configured_period_ns_, input_period_ns_);
  return static_cast<std::int64_t>(cycles * static_cast<double>(cycle));
}

void SenderClock::advance(const protocol::E2eResult& e2e, bool has_counter, std::int64_t rx_ns,
                          std::int64_t now_ns) noexcept {
  const bool first = last_rx_ns_ < 0;
  // Continuity by the counter: the frames since the last accepted one are known exactly.
  const bool continuous = has_counter && !first &&
                          (e2e.status == protocol::E2eStatus::kOk || e2e.status == protocol::E2eStatus::kLost);
  const std::int64_t steps = 1 + e2e.lost;
  const std::int64_t now_interval_ns = now_ns - last_now_ns_;
  std::int64_t rx_interval_ns = rx_ns - last_rx_ns_;
  if (!first && std::llabs(rx_interval_ns - now_interval_ns) > kClockStepNs) rx_interval_ns = now_interval_ns;
  if (first) {
    sender_time_ns_ = rx_ns;
  } else if (continuous) {
    sender_time_ns_ += steps * input_period_ns_;
  } else {
    sender_time_ns_ += std::max(rx_interval_ns, input_period_ns_);
  }
  if (!first && !period_measured_) startup_interval_ns_ = std::max(startup_interval_ns_, rx_interval_ns);
  measure(continuous, steps, first ? -1 : rx_interval_ns, rx_ns);
  last_rx_ns_ = rx_ns;
  last_now_ns_ = now_ns;
}

// The cycle over about a second of frames (lost ones included): bursts and jitter average out.
void SenderClock::measure(bool continuous, std::int64_t steps, std::int64_t rx_interval_ns, std::int64_t rx_ns) noexcept {
  if (rx_interval_ns < 0 || rx_interval_ns > kMeasureWindowNs) {
    period_anchor_ns_ = rx_ns;
    period_anchor_frames_ = 0;
    return;
  }
  period_anchor_frames_ += continuous ? steps : 1;
  const std::int64_t span_ns = rx_ns - period_anchor_ns_;
  // A first estimate after 20 frames, then one per second.
  const bool first_estimate = !period_measured_ && period_anchor_frames_ >= 20 && span_ns >= 20'000'000;
  if (first_estimate || span_ns >= kMeasureWindowNs) {
    input_period_ns_ = std::max<std::int64_t>(span_ns / period_anchor_frames_, 1000);
    period_measured_ = true;
    period_anchor_ns_ = rx_ns;
    period_anchor_frames_ = 0;
  }
}

}  // namespace anglegw::gateway
