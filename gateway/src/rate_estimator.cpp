#include "anglegw/gateway/rate_estimator.hpp"

namespace anglegw::gateway {

void RateEstimator::reset() {
  head_ = 0;
  size_ = 0;
  rate_deg_s_ = 0.0;
  sums_ = {};
  adds_since_anchor_ = 0;
}

void RateEstimator::accumulate(const Sample& sample, double sign) {
  const double t = static_cast<double>(sample.timestamp_ns - anchor_ns_) * 1e-9;
  const double a = sample.angle_deg - anchor_deg_;
  sums_.t += sign * t;
  sums_.a += sign * a;
  sums_.tt += sign * (t * t);
  sums_.ta += sign * (t * a);
}

void RateEstimator::re_anchor() {
  anchor_ns_ = at(0).timestamp_ns;
  anchor_deg_ = at(0).angle_deg;
  sums_ = {};
  for (std::size_t age = 0; age < size_; ++age) accumulate(at(age), 1.0);
  adds_since_anchor_ = 0;
}

double RateEstimator::add(std::int64_t timestamp_ns, double angle_deg) {
  if (size_ > 0 && timestamp_ns < at(0).timestamp_ns) reset();  // time went backwards: start again
  if (size_ == kCapacity) {  // the oldest sample is about to be overwritten
    accumulate(at(size_ - 1), -1.0);
    --size_;
  }
  const Sample sample{timestamp_ns, angle_deg};
  ring_[head_] = sample;
  head_ = (head_ + 1) % kCapacity;
  ++size_;
  if (size_ == 1) {
    anchor_ns_ = timestamp_ns;
    anchor_deg_ = angle_deg;
    adds_since_anchor_ = 0;
  }
  accumulate(sample, 1.0);
  // Drop samples older than the window, but keep at least two.
  while (size_ > 2) {
    const Sample& oldest = at(size_ - 1);
    if (timestamp_ns - oldest.timestamp_ns <= window_ns_) break;
    accumulate(oldest, -1.0);
    --size_;
  }
  if (++adds_since_anchor_ >= size_) re_anchor();
  // Two samples at one time give no slope (and sums that cancel only up to rounding).
  if (size_ < 2 || at(size_ - 1).timestamp_ns == timestamp_ns) {
    rate_deg_s_ = 0.0;
    return rate_deg_s_;
  }
  const double n = static_cast<double>(size_);
  const double denominator = n * sums_.tt - sums_.t * sums_.t;
  rate_deg_s_ = denominator > 0 ? (n * sums_.ta - sums_.t * sums_.a) / denominator : 0.0;
  return rate_deg_s_;
}

}  // namespace anglegw::gateway
