#include "anglegw/gateway/rate_estimator.hpp"

namespace anglegw::gateway {

void RateEstimator::reset() {
  head_ = 0;
  size_ = 0;
  rate_deg_s_ = 0.0;
}

double RateEstimator::add(std::int64_t timestamp_ns, double angle_deg) {
  if (size_ > 0) {
    const Sample& newest = ring_[(head_ + kCapacity - 1) % kCapacity];
    if (timestamp_ns < newest.timestamp_ns) reset();  // time went backwards: start again
  }
  ring_[head_] = {timestamp_ns, angle_deg};
  head_ = (head_ + 1) % kCapacity;
  if (size_ < kCapacity) ++size_;
  // Drop samples older than the window, but keep at least two.
  while (size_ > 2) {
    const Sample& oldest = ring_[(head_ + kCapacity - size_) % kCapacity];
    if (timestamp_ns - oldest.timestamp_ns <= window_ns_) break;
    --size_;
  }
  if (size_ < 2) {
    rate_deg_s_ = 0.0;
    return rate_deg_s_;
  }
  // Slope by least squares, relative to the newest sample to keep the numbers small.
  double sum_t = 0, sum_a = 0, sum_tt = 0, sum_ta = 0;
  for (std::size_t k = 0; k < size_; ++k) {
    const Sample& sample = ring_[(head_ + kCapacity - 1 - k) % kCapacity];
    const double t = static_cast<double>(sample.timestamp_ns - timestamp_ns) * 1e-9;
    const double a = sample.angle_deg - angle_deg;
    sum_t += t;
    sum_a += a;
    sum_tt += t * t;
    sum_ta += t * a;
  }
  const double n = static_cast<double>(size_);
  const double denominator = n * sum_tt - sum_t * sum_t;
  rate_deg_s_ = denominator > 0 ? (n * sum_ta - sum_t * sum_a) / denominator : 0.0;
  return rate_deg_s_;
}

}  // namespace anglegw::gateway
