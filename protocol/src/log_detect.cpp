// Which of candump, ASC and BLF a log is, from its first bytes; and what it looks like when it is
// none of them (a message a user can act on, never "0 records").

#include <algorithm>
#include <cctype>
#include <cstring>

#include "log_codec.hpp"

namespace anglegw::protocol::detail {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

bool starts_with_nocase(std::string_view text, std::string_view prefix) {
  if (text.size() < prefix.size()) return false;
  for (std::size_t i = 0; i < prefix.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(text[i])) != prefix[i]) return false;
  return true;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
  return s;
}

// "  vcan0  123   [4]  DE AD BE EF" (and the -t/-x variants): a "[n]" length token, no '#'.
bool looks_like_candump_default(std::string_view line) {
  if (line.find('#') != std::string_view::npos) return false;
  for (std::size_t i = line.find('['); i != std::string_view::npos; i = line.find('[', i + 1)) {
    std::size_t j = i + 1;
    while (j < line.size() && std::isdigit(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i + 1 && j - i <= 3 && j < line.size() && line[j] == ']') return true;
  }
  return false;
}

// An ASC header, comment or timestamped event line ("   0.001234 1  123  Rx   d 2 11 22").
bool looks_like_asc(std::string_view line) {
  for (std::string_view prefix : {"date ", "base ", "begin triggerblock", "end triggerblock", "//",
                                  "internal events logged", "no internal events logged"}) {
    if (starts_with_nocase(line, prefix)) return true;
  }
  std::size_t i = 0;
  while (i < line.size() && std::isdigit(static_cast<unsigned char>(line[i]))) ++i;
  if (i == 0 || i >= line.size() || line[i] != '.') return false;
  const std::size_t fraction = ++i;
  while (i < line.size() && std::isdigit(static_cast<unsigned char>(line[i]))) ++i;
  return i > fraction && i < line.size() && is_blank(line[i]);
}

}  // namespace

Result<LogFormat, Error> detect_log_format(std::span<const std::uint8_t> head, std::string_view name, bool at_end) {
  const auto by_extension = log_format_for_extension(name);
  if (head.size() >= 4 && std::memcmp(head.data(), "LOGG", 4) == 0) return LogFormat::kBlf;
  std::string_view text(reinterpret_cast<const char*>(head.data()), head.size());
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark

  // The first line with something on it.
  std::size_t line_number = 1;
  std::string_view line;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    line = trim(text.substr(pos, end - pos));
    if (!line.empty() || end == text.size()) break;
    pos = end + 1;
    ++line_number;
  }
  if (line.empty()) {
    if (!at_end && !text.empty()) {
      return unexpected(Error::bad_data(std::string(name) +
                                        ": not a candump, ASC or BLF log: its first 64 KiB are white space"));
    }
    return by_extension.value_or(LogFormat::kCandump);  // an empty log: no records either way
  }
  const std::string where = std::string(name) + ":" + std::to_string(line_number) + ": ";
  if (looks_like_candump_default(line)) {
    return unexpected(Error::bad_data(
        where + "this is candump's default format, which has no timestamps to replay: record with `candump -L` "
                "(or `candump -l`), or convert it first"));
  }
  if (line.front() == '(') return LogFormat::kCandump;
  if (looks_like_asc(line)) return LogFormat::kAsc;

  const auto nul = std::find(head.begin(), head.end(), std::uint8_t{0});
  std::string looks;
  if (!head.empty() && head.front() == 0) {
    looks = "it starts with NUL bytes";
  } else if (nul != head.end()) {
    looks = "binary data (NUL bytes at byte " + std::to_string(nul - head.begin()) + ")";
  } else {
    looks = "its first line is \"" + escaped_excerpt(line) + "\"";
  }
  std::string hint;
  if (by_extension == LogFormat::kBlf) hint = " (a .blf file starts with \"LOGG\")";
  return unexpected(Error::bad_data(where + "not a candump, ASC or BLF log: " + looks + hint));
}

}  // namespace anglegw::protocol::detail
