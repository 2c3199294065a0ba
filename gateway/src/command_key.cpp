#include "anglegw/gateway/command_key.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "anglegw/common/regular_file.hpp"

namespace anglegw::gateway {

namespace {

std::string octal_mode(mode_t mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

// What is wrong with the file's owner or mode, if anything.
std::optional<std::string> unsafe(const struct stat& status) {
  if (status.st_uid != 0 && status.st_uid != ::geteuid()) {
    return "owned by uid " + std::to_string(status.st_uid) + ", not by root or the gateway's user (uid " +
           std::to_string(::geteuid()) + ")";
  }
  const mode_t mode = status.st_mode;
  const char* what = (mode & S_IWOTH) ? "world-writable" : (mode & S_IWGRP) ? "group-writable" : (mode & S_IROTH) ? "world-readable" : nullptr;
  if (what != nullptr) return "mode " + octal_mode(mode) + " is " + what + "; the key must be 0600 or 0640 (chmod 600)";
  return std::nullopt;
}

}  // namespace

Result<protocol::CommandKey, Error> load_command_key(const std::filesystem::path& path) {
  const std::string name = path.string();
  if (const auto what = not_a_regular_file(path)) return unexpected(Error::bad_data(name + ": " + *what));
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ELOOP) return unexpected(Error::bad_data(name + ": is a symbolic link; name the key file itself"));
    return unexpected(Error::io(name + ": cannot open the command key: " + std::strerror(errno)));
  }
  struct stat status {};
  char text[72] = {};
  ssize_t length = -1;
  if (::fstat(fd, &status) == 0 && S_ISREG(status.st_mode)) length = ::read(fd, text, sizeof text - 1);
  const int read_errno = errno;
  ::close(fd);
  if (!S_ISREG(status.st_mode)) return unexpected(Error::bad_data(name + ": is not a regular file"));
  if (const auto why = unsafe(status)) return unexpected(Error::bad_data(name + ": " + *why));
  if (length < 0) return unexpected(Error::io(name + ": cannot read the command key: " + std::strerror(read_errno)));
  std::string_view content(text, static_cast<std::size_t>(length));
  if (content.ends_with('\n')) content.remove_suffix(1);
  std::size_t column = 0;
  while (column < content.size() && std::isxdigit(static_cast<unsigned char>(content[column]))) ++column;
  const auto key = protocol::parse_command_key(content);
  if (!key) {
    return unexpected(Error::bad_data(name + ":1:" + std::to_string(column + 1) +
                                      ": expected the 128-bit key as 32 hex digits on one line (" +
                                      "openssl rand -hex 16)"));
  }
  return *key;
}

}  // namespace anglegw::gateway
