#pragma once
// Angular rate as a filtered derivative: the least-squares slope of the angle over the samples of
// the last `window` (a fixed ring, no allocation). Robust to per-sample noise, unlike a difference.
// The sums behind the slope are kept up to date as samples enter and leave the window, so a sample
// costs the same whatever the window holds.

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
  struct Sums {
    double t = 0, a = 0, tt = 0, ta = 0;
  };
  [[nodiscard]] const Sample& at(std::size_t age) const {
    return ring_[(head_ + kCapacity - 1 - age) % kCapacity];
  }
  void accumulate(const Sample& sample, double sign);
  void re_anchor();

  std::array<Sample, kCapacity> ring_{};
  std::size_t head_ = 0;  // next slot
  std::size_t size_ = 0;
  std::int64_t window_ns_;
  double rate_deg_s_ = 0.0;
  // Sums over the ring of t − t0 (s) and a − a0 (°) about an anchor sample. Re-anchored on the
  // newest sample and summed afresh once the window has turned over, so the terms stay small and
  // rounding from adding and removing never builds up.
  Sums sums_{};
  std::int64_t anchor_ns_ = 0;
  double anchor_deg_ = 0.0;
  std::size_t adds_since_anchor_ = 0;
};

}  // namespace anglegw::gateway
