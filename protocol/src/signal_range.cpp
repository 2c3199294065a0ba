// The range of a role's values, from its DBC signal and binding.
#include "anglegw/protocol/signal_range.hpp"

#include <algorithm>
#include <cmath>

namespace anglegw::protocol {

std::optional<ValueRange> readable_range(const ResolvedRoles& roles, Role role) {
  if (!roles.bound(role)) return std::nullopt;
  const BoundRole& bound = roles.role(role);
  if (bound.kind != BindingKind::kDirect) return std::nullopt;
  const BoundMessage* message = roles.message(bound.slot);
  if (message == nullptr || message->message == nullptr) return std::nullopt;
  const auto& signals = message->message->signals;
  if (bound.signal < 0 || static_cast<std::size_t>(bound.signal) >= signals.size()) return std::nullopt;
  const dbc::Signal& signal = signals[static_cast<std::size_t>(bound.signal)];
  if (signal.is_float() || signal.length == 0 || signal.length > 52) return std::nullopt;
  double lo = 0.0, hi = 0.0;
  if (signal.has_range()) {
    lo = signal.minimum;
    hi = signal.maximum;
  } else {
    const double span = std::ldexp(1.0, static_cast<int>(signal.length));
    const double raw_lo = signal.is_signed ? -span / 2.0 : 0.0;
    const double raw_hi = signal.is_signed ? span / 2.0 - 1.0 : span - 1.0;
    lo = raw_lo * signal.factor + signal.offset;
    hi = raw_hi * signal.factor + signal.offset;
  }
  lo = bound.gain * lo + bound.offset;
  hi = bound.gain * hi + bound.offset;
  if (lo > hi) std::swap(lo, hi);
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) return std::nullopt;
  return ValueRange{lo, hi};
}

}  // namespace anglegw::protocol
