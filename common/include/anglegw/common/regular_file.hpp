#pragma once
// Every file the project reads by name (DBC, configuration, log, store) must be a regular file
// (or a link to one): a directory, a FIFO or a device is refused before it is opened, with a
// message that says what it is. Opening a FIFO blocks until a writer comes, /dev/zero never ends,
// and a directory reads as an absurd size. Logs may also be "-" (standard input), checked by the
// caller.

#include <filesystem>
#include <optional>
#include <string>
#include <system_error>

namespace anglegw {

// Nothing when `path` is a regular file or does not exist (opening it then says why), else
// "is a directory, not a file" and the like, for "<path>: <what>: ..." messages.
[[nodiscard]] inline std::optional<std::string> not_a_regular_file(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (error || status.type() == fs::file_type::not_found || status.type() == fs::file_type::regular)
    return std::nullopt;
  switch (status.type()) {
    case fs::file_type::directory: return "is a directory, not a file";
    case fs::file_type::fifo: return "is a FIFO (named pipe), not a file";
    case fs::file_type::character:
    case fs::file_type::block: return "is a device, not a file";
    case fs::file_type::socket: return "is a socket, not a file";
    default: return "is not a regular file";
  }
}

}  // namespace anglegw
