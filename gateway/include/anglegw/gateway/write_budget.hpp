#pragma once
// The write budget of one calibration store for commands: at most one write a second and 30 in
// any hour (docs/configuration.md, "Store write budget"). Periodic writes have their own interval.

#include <array>
#include <cstddef>
#include <cstdint>

namespace anglegw::gateway {

class WriteBudget {
 public:
  static constexpr std::size_t kPerHour = 30;
  static constexpr std::int64_t kMinSpacingNs = 1'000'000'000;
  static constexpr std::int64_t kHourNs = 3'600'000'000'000;

  // Whether one more write at `now_ns` stays within the budget.
  [[nodiscard]] bool allows(std::int64_t now_ns) const noexcept {
    if (used_ > 0 && now_ns - last_ns_ < kMinSpacingNs) return false;
    return used_ < kPerHour || now_ns - times_[next_] >= kHourNs;  // the oldest of the last 30
  }
  // True, and the write counted, when one more write at `now_ns` stays within the budget.
  bool take(std::int64_t now_ns) noexcept {
    if (!allows(now_ns)) return false;
    times_[next_] = now_ns;
    next_ = (next_ + 1) % kPerHour;
    if (used_ < kPerHour) ++used_;
    last_ns_ = now_ns;
    return true;
  }

 private:
  std::array<std::int64_t, kPerHour> times_{};
  std::size_t next_ = 0;
  std::size_t used_ = 0;
  std::int64_t last_ns_ = 0;
};

}  // namespace anglegw::gateway
