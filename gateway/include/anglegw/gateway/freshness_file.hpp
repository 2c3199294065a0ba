#pragma once
// The freshness counter of a sensor's authenticated commands, in its own file beside the store
// ("<store>.freshness", which `calibrate` never writes): one line, the last accepted 24-bit value
// in decimal. Written atomically by the store writer's thread before a command takes effect, read
// once at start. A missing file is 0 (a new gateway); a malformed one refuses the start.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"

namespace anglegw::gateway {

[[nodiscard]] std::filesystem::path freshness_path(const std::filesystem::path& store);

// The stored value; 0 when the file does not exist. kBadData "file:1:col: ..." when malformed.
[[nodiscard]] Result<std::uint32_t, Error> load_freshness(const std::filesystem::path& path);

// Writes `value` atomically (unique temporary file, fsync, rename, directory fsync); the error
// text when it failed. Never throws.
[[nodiscard]] std::optional<std::string> save_freshness(const std::filesystem::path& path, std::uint32_t value) noexcept;

}  // namespace anglegw::gateway
