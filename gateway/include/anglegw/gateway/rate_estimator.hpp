#pragma once
// Angular rate as a filtered derivative: the least-squares slope of the angle over the samples of
// the last `window` (a fixed ring, no allocation). Robust to per-sample noise, unlike a difference.

#include <array>
#include <cstddef>
#include <cstdint>

namespace anglegw::gateway {

class RateEstimator {
 public:
  static constexpr std::size_t kCapacity = 256;

  explicit RateEstimator(std::int64_t window_ns = 20'000'000) : window_ns_(window_ns) {}

  // Adds a multi-turn angle sample and returns the rate in °/s (0 until two samples exist).
  double add(std::int64_t timestamp_ns, double angle_deg);
  [[nodiscard]] double rate_deg_s() const { return rate_deg_s_; }
  void reset();
  void set_window_ns(std::int64_t window_ns) { window_ns_ = window_ns; }

 private:
  struct Sample {
    std::int64_t timestamp_ns;
    double angle_deg;
  };
  std::array<Sample, kCapacity> ring_{};
  std::size_t head_ = 0;  // next slot
  std::size_t size_ = 0;
  std::int64_t window_ns_;
  double rate_deg_s_ = 0.0;
};

}  // namespace anglegw::gateway
