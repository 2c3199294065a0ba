#pragma once
// The range of values a role can carry: what an ADC channel reads at its rails. Used to recognise
// samples clipped at the ADC limits (calib::RailDetector) by the EOL tools and the gateway.

#include <optional>

#include "anglegw/protocol/roles.hpp"

namespace anglegw::protocol {

struct ValueRange {
  double min = 0.0;
  double max = 0.0;
};

// The bound signal's declared [min|max] when the DBC gives one, else the values its bits can hold
// (factor and offset applied), then the binding's gain and offset. nullopt for an unbound role, a
// float signal, or a composite binding (sign-magnitude, coarse-fine).
[[nodiscard]] std::optional<ValueRange> readable_range(const ResolvedRoles& roles, Role role);

}  // namespace anglegw::protocol
