#pragma once
// The sensor's clock as the gateway sees it. Rate and plausibility use the sender's time: its
// cycle × the frames its E2E counter says passed, not receive times, which USB adapters and loaded
// hosts deliver in bunches. The cycle is measured over about a second of frames (so a sender off
// its DBC's GenMsgCycleTime is followed), and a silence longer than the counter can explain is
// reported so the E2E history can be resynchronised.
//
// Each frame comes with two times: `rx_ns`, its kernel receive time (CLOCK_REALTIME live, the
// log's time in a replay), for the cycle measurement; and `now_ns`, the loop's clock
// (CLOCK_MONOTONIC live, the log's time in a replay), for gaps. A step of the wall clock (NTP)
// therefore never looks like a silence, and an rx interval that disagrees with the loop's by more
// than a second (a step, not jitter) is replaced by the loop's.

#include <cstdint>

#include "anglegw/protocol/e2e.hpp"

namespace anglegw::gateway {

class SenderClock {
 public:
  // `configured_period_ns`: the configured (or DBC) input cycle, used until one is measured.
  explicit SenderClock(std::int64_t configured_period_ns = 1'000'000) noexcept
      : input_period_ns_(configured_period_ns), configured_period_ns_(configured_period_ns) {}

  // A reload's new configured cycle (the measured one, once there, stays).
  void set_configured_period_ns(std::int64_t period_ns) noexcept;

  // Before the E2E check of a frame at `now_ns`: the silence since the last accepted frame is
  // longer than `max_delta` lost frames can explain (plus half a cycle of jitter); the counter may
  // have wrapped. Until one interval has been seen the counter alone judges.
  [[nodiscard]] bool silence_beyond_counter(std::int64_t now_ns, unsigned max_delta) const noexcept {
    if (last_rx_ns_ < 0) return false;
    const std::int64_t cycle = period_measured_ ? input_period_ns_ : startup_interval_ns_;
    if (cycle <= 0) return false;
    const auto limit_ns = static_cast<std::int64_t>((max_delta + 1.5) * static_cast<double>(cycle));
    return now_ns - last_now_ns_ > limit_ns;
  }
  // An accepted frame: the sender's time moves on by the frames its counter says passed
  // (`continuous`: the counter was checked and is in sequence), else by the time that passed.
  void advance(const protocol::E2eResult& e2e, bool has_counter, std::int64_t rx_ns, std::int64_t now_ns) noexcept {
    const bool first = last_rx_ns_ < 0;
    // Continuity by the counter: the frames since the last accepted one are known exactly.
    const bool continuous = has_counter && !first &&
                            (e2e.status == protocol::E2eStatus::kOk || e2e.status == protocol::E2eStatus::kLost);
    const std::int64_t steps = 1 + e2e.lost;
    const std::int64_t now_interval_ns = now_ns - last_now_ns_;
    std::int64_t rx_interval_ns = rx_ns - last_rx_ns_;
    const bool clock_stepped = !first && (rx_interval_ns - now_interval_ns > kClockStepNs ||
                                          now_interval_ns - rx_interval_ns > kClockStepNs);
    if (clock_stepped) rx_interval_ns = now_interval_ns;  // the wall clock stepped: the loop's interval
    if (first) {
      sender_time_ns_ = rx_ns;
    } else if (continuous) {
      sender_time_ns_ += steps * input_period_ns_;
    } else {
      sender_time_ns_ += rx_interval_ns > input_period_ns_ ? rx_interval_ns : input_period_ns_;
    }
    if (!first && !period_measured_ && rx_interval_ns > startup_interval_ns_) startup_interval_ns_ = rx_interval_ns;
    if (first || clock_stepped || rx_interval_ns < 0 || rx_interval_ns > kMeasureWindowNs) {
      // A pause longer than the window restarts the measurement; so does a step of the receive
      // clock, which would otherwise be measured as an hour-long cycle.
      period_anchor_ns_ = rx_ns;
      period_anchor_frames_ = 0;
    } else {
      period_anchor_frames_ += continuous ? steps : 1;
      measure(rx_ns);
    }
    last_rx_ns_ = rx_ns;
    last_now_ns_ = now_ns;
  }

  [[nodiscard]] std::int64_t sender_time_ns() const noexcept { return sender_time_ns_; }
  // The measured cycle, else the configured one.
  [[nodiscard]] std::int64_t period_ns() const noexcept { return input_period_ns_; }
  [[nodiscard]] bool measured() const noexcept { return period_measured_; }
  // INPUT_STALE after this long without a valid frame: `cycles` of the longer of the configured
  // and the measured cycle.
  [[nodiscard]] std::int64_t input_timeout_ns(double cycles) const noexcept {
    const std::int64_t cycle = configured_period_ns_ > input_period_ns_ ? configured_period_ns_ : input_period_ns_;
    return static_cast<std::int64_t>(cycles * static_cast<double>(cycle));
  }

 private:
  static constexpr std::int64_t kMeasureWindowNs = 1'000'000'000;  // the cycle is measured over this
  static constexpr std::int64_t kClockStepNs = 1'000'000'000;      // rx vs loop interval: a step, not jitter
  // The cycle over about a second of frames (lost ones included): bursts and jitter average out.
  void measure(std::int64_t rx_ns) noexcept {
    const std::int64_t span_ns = rx_ns - period_anchor_ns_;
    // A first estimate after 20 frames, then one per second.
    const bool first_estimate = !period_measured_ && period_anchor_frames_ >= 20 && span_ns >= 20'000'000;
    if (!first_estimate && span_ns < kMeasureWindowNs) return;
    input_period_ns_ = span_ns / period_anchor_frames_ > 1000 ? span_ns / period_anchor_frames_ : 1000;
    period_measured_ = true;
    period_anchor_ns_ = rx_ns;
    period_anchor_frames_ = 0;
  }

  std::int64_t sender_time_ns_ = 0;
  std::int64_t last_rx_ns_ = -1;   // receive time of the last accepted frame (-1: none yet)
  std::int64_t last_now_ns_ = 0;   // loop time of the last accepted frame
  std::int64_t input_period_ns_;
  std::int64_t configured_period_ns_;
  std::int64_t period_anchor_ns_ = 0;  // receive time the measurement window started at
  std::int64_t period_anchor_frames_ = 0;
  bool period_measured_ = false;
  std::int64_t startup_interval_ns_ = 0;  // longest interval before the cycle is measured
};

}  // namespace anglegw::gateway
