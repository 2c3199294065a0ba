#pragma once
// [gateway] command_key_file: the 128-bit key of the authenticated commands, as 32 hex digits on
// one line. The file must be a regular file owned by root or by the daemon's user, and neither
// group- nor world-writable nor world-readable (0600 or 0640): a key others can read or replace
// authenticates nothing. Made with `umask 077; openssl rand -hex 16 > /etc/anglegw/command.key`.

#include <filesystem>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/command_mac.hpp"

namespace anglegw::gateway {

// The key, or an Error: kIo when the file cannot be read, kBadData (exit 1) for a file that is
// not a regular file, has the wrong owner or mode, or does not hold the key (`file:1:col: ...`).
[[nodiscard]] Result<protocol::CommandKey, Error> load_command_key(const std::filesystem::path& path);

}  // namespace anglegw::gateway
