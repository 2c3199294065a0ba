#include "anglegw/gateway/freshness_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

#include "anglegw/common/regular_file.hpp"
#include "anglegw/protocol/command_mac.hpp"

namespace anglegw::gateway {

std::filesystem::path freshness_path(const std::filesystem::path& store) {
  std::filesystem::path path = store;
  path += ".freshness";
  return path;
}

Result<std::uint32_t, Error> load_freshness(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return std::uint32_t{0};
  if (const auto what = not_a_regular_file(path)) return unexpected(Error::bad_data(name + ": " + *what));
  std::ifstream in(path, std::ios::binary);
  if (!in) return unexpected(Error::io(name + ": cannot read the freshness counter: " + std::strerror(errno)));
  std::string line;
  std::getline(in, line);
  std::uint32_t value = 0;
  const auto [end, status] = std::from_chars(line.data(), line.data() + line.size(), value);
  const auto column = static_cast<std::size_t>(end - line.data()) + 1;
  if (status != std::errc{} || end != line.data() + line.size() || value > protocol::kFreshnessMax) {
    return unexpected(Error::bad_data(name + ":1:" + std::to_string(column) +
                                      ": expected the command freshness counter, 0 to 16777215"));
  }
  return value;
}

std::optional<std::string> save_freshness(const std::filesystem::path& path, std::uint32_t value) noexcept {
  try {
    const std::string text = std::to_string(value) + "\n";
    std::string tmp = path.string() + ".tmp-XXXXXX";
    const int fd = ::mkstemp(tmp.data());
    if (fd < 0) return path.string() + ": cannot write the freshness counter: " + std::strerror(errno);
    const auto fail = [&](const char* what) {
      const std::string message = path.string() + ": " + what + ": " + std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return message;
    };
    if (::write(fd, text.data(), text.size()) != static_cast<ssize_t>(text.size())) return fail("write");
    if (::fsync(fd) != 0) return fail("fsync");
    ::close(fd);
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
      const std::string message = path.string() + ": rename: " + std::strerror(errno);
      ::unlink(tmp.c_str());
      return message;
    }
    const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
    const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir_fd < 0 || ::fsync(dir_fd) != 0) {
      const std::string message = dir.string() + ": fsync directory: " + std::strerror(errno);
      if (dir_fd >= 0) ::close(dir_fd);
      return message;
    }
    ::close(dir_fd);
    return std::nullopt;
  } catch (...) {
    return path.string() + ": cannot write the freshness counter";
  }
}

}  // namespace anglegw::gateway
