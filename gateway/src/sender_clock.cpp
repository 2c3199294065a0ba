#include "anglegw/gateway/sender_clock.hpp"

namespace anglegw::gateway {

void SenderClock::set_configured_period_ns(std::int64_t period_ns) noexcept {
  configured_period_ns_ = period_ns;
  if (!period_measured_) input_period_ns_ = period_ns;
}

}  // namespace anglegw::gateway
