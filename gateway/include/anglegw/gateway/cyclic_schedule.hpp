#pragma once
// When a sensor's cyclic frames are due: ANGLE_OUT (cyclic mode), GW_STATUS and CALIB_PARAMS, each
// on its own period from the first frame or tick, on the loop's clock (CLOCK_MONOTONIC live, the
// log's time in a replay). Deadlines advance by whole periods (no drift); after a long pause each
// stream sends one frame and continues on its grid.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace anglegw::gateway {

enum class CyclicStream : std::uint8_t { kAngle, kStatus, kParams };
inline constexpr std::size_t kCyclicStreams = 3;

// Periods in ns; 0: the stream is not cyclic.
using CyclicPeriods = std::array<std::int64_t, kCyclicStreams>;

class CyclicSchedule {
 public:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

  // At creation, and at a reload: a changed period applies from its stream's next frame on; a
  // stream switched on starts one period after the last time the schedule saw.
  void set_periods(const CyclicPeriods& periods) noexcept;
  [[nodiscard]] std::int64_t period_ns(CyclicStream stream) const noexcept { return periods_[index(stream)]; }

  // The first frame or tick starts every stream.
  void start(std::int64_t now_ns) noexcept;
  [[nodiscard]] bool started() const noexcept { return start_ns_ >= 0; }
  [[nodiscard]] std::int64_t start_ns() const noexcept { return start_ns_; }
  // The earliest deadline; kNever before the start or when nothing is cyclic. Inline: the owner
  // asks before every frame.
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept {
    if (!started()) return kNever;
    std::int64_t next = kNever;
    for (std::size_t i = 0; i < kCyclicStreams; ++i) {
      if (periods_[i] > 0 && next_ns_[i] < next) next = next_ns_[i];
    }
    return next;
  }
  // When `stream` is due at `now_ns`: true, its due time in `due_ns`, and the deadline moves on.
  bool take_due(CyclicStream stream, std::int64_t now_ns, std::int64_t& due_ns) noexcept {
    const std::size_t i = index(stream);
    last_now_ns_ = now_ns > last_now_ns_ ? now_ns : last_now_ns_;
    if (!started() || periods_[i] <= 0 || now_ns < next_ns_[i]) return false;
    due_ns = next_ns_[i];
    advance(i, now_ns);
    return true;
  }

 private:
  static constexpr std::size_t index(CyclicStream stream) noexcept { return static_cast<std::size_t>(stream); }
  void advance(std::size_t i, std::int64_t now_ns) noexcept;

  CyclicPeriods periods_{};
  std::array<std::int64_t, kCyclicStreams> next_ns_{};
  std::int64_t start_ns_ = -1;
  std::int64_t last_now_ns_ = 0;  // of the last start() or take_due()
};

}  // namespace anglegw::gateway
