#include "anglegw/gateway/cyclic_schedule.hpp"


namespace anglegw::gateway {

void CyclicSchedule::set_periods(const CyclicPeriods& periods) noexcept {
  for (std::size_t i = 0; i < kCyclicStreams; ++i) {
    if (periods[i] == periods_[i]) continue;
    if (started() && periods[i] > 0 && periods_[i] <= 0) next_ns_[i] = last_now_ns_ + periods[i];
    periods_[i] = periods[i];
  }
}

void CyclicSchedule::start(std::int64_t now_ns) noexcept {
  start_ns_ = now_ns;
  last_now_ns_ = now_ns;
  for (std::size_t i = 0; i < kCyclicStreams; ++i) next_ns_[i] = now_ns + periods_[i];
}

void CyclicSchedule::advance(std::size_t i, std::int64_t now_ns) noexcept {
  const std::int64_t period = periods_[i];
  std::int64_t& next = next_ns_[i];
  next += period;
  if (next <= now_ns) next = now_ns - (now_ns - next) % period + period;  // after a pause: on the grid
}

}  // namespace anglegw::gateway
