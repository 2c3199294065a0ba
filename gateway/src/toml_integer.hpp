#pragma once
// A TOML node's value as an integer, only when the file wrote an integer. toml++'s
// value<std::int64_t>() also converts a float, by a cast that is undefined behaviour beyond int64
// (found by gateway_config_fuzz: `positions = 3.1e66`).

#include <toml++/toml.h>

#include <cstdint>
#include <optional>

namespace anglegw::gateway {

inline std::optional<std::int64_t> integer_of(const toml::node& node) {
  if (const auto* integer = node.as_integer()) return integer->get();
  return std::nullopt;
}

}  // namespace anglegw::gateway
