// Local wall-clock dates for ASC and BLF.

#include "log_time.hpp"

#include <array>
#include <cctype>
#include <charconv>
#include <ctime>

namespace anglegw::protocol::detail {
namespace {

constexpr std::int64_t kNsPerMs = 1'000'000;
constexpr std::array<const char*, 7> kWeekdays{"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
constexpr std::array<const char*, 12> kMonths{"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                              "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};

bool equal_nocase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

// 1-12 for an English or German month name or abbreviation, 0 otherwise.
int month_number(std::string_view name) {
  struct Name {
    const char* text;
    int month;
  };
  static constexpr Name kNames[] = {
      {"jan", 1},       {"january", 1}, {"januar", 1},    {"feb", 2},     {"february", 2}, {"februar", 2},
      {"mar", 3},       {"march", 3},   {"mrz", 3},       {"m\xc3\xa4r", 3}, {"m\xe4r", 3}, {"m\xc3\xa4rz", 3},
      {"m\xe4rz", 3},   {"apr", 4},     {"april", 4},     {"may", 5},     {"mai", 5},      {"jun", 6},
      {"june", 6},      {"juni", 6},    {"jul", 7},       {"july", 7},    {"juli", 7},     {"aug", 8},
      {"august", 8},    {"sep", 9},     {"sept", 9},      {"september", 9}, {"oct", 10},   {"october", 10},
      {"okt", 10},      {"oktober", 10}, {"nov", 11},     {"november", 11}, {"dec", 12},   {"december", 12},
      {"dez", 12},      {"dezember", 12},
  };
  for (const Name& n : kNames)
    if (equal_nocase(name, n.text)) return n.month;
  return 0;
}

bool parse_int(std::string_view text, int& out) {
  if (text.empty() || text.size() > 4) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size();
}

std::string_view next_token(std::string_view& text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  std::size_t n = 0;
  while (n < text.size() && text[n] != ' ' && text[n] != '\t') ++n;
  const std::string_view token = text.substr(0, n);
  text.remove_prefix(n);
  return token;
}

// "22:13:20" or "22:13:20.123" (the fraction: 1 to 9 digits).
bool parse_clock(std::string_view text, LocalTime& t) {
  if (text.size() < 8 || text[2] != ':' || text[5] != ':') return false;
  if (!parse_int(text.substr(0, 2), t.hour) || !parse_int(text.substr(3, 2), t.minute) ||
      !parse_int(text.substr(6, 2), t.second))
    return false;
  t.millisecond = 0;
  if (text.size() == 8) return true;
  if (text[8] != '.' || text.size() < 10 || text.size() > 18) return false;
  int scale = 100;
  for (std::size_t i = 9; i < text.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
    t.millisecond += (text[i] - '0') * scale;
    scale /= 10;
  }
  return true;
}

}  // namespace

LocalTime to_local_time(std::int64_t epoch_ns) {
  const std::int64_t ms = floor_to_millisecond(epoch_ns) / kNsPerMs;
  std::int64_t seconds = ms / 1000;
  int millis = static_cast<int>(ms % 1000);
  if (millis < 0) {
    millis += 1000;
    --seconds;
  }
  const auto time = static_cast<std::time_t>(seconds);
  std::tm tm{};
  if (::localtime_r(&time, &tm) == nullptr) return {};
  return {tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, millis, tm.tm_wday};
}

std::optional<std::int64_t> from_local_time(const LocalTime& t) {
  if (t.year < 1000 || t.year > 9999 || t.month < 1 || t.month > 12 || t.day < 1 || t.day > 31 || t.hour < 0 ||
      t.hour > 23 || t.minute < 0 || t.minute > 59 || t.second < 0 || t.second > 60 || t.millisecond < 0 ||
      t.millisecond > 999)
    return std::nullopt;
  std::tm tm{};
  tm.tm_year = t.year - 1900;
  tm.tm_mon = t.month - 1;
  tm.tm_mday = t.day;
  tm.tm_hour = t.hour;
  tm.tm_min = t.minute;
  tm.tm_sec = t.second;
  tm.tm_isdst = -1;  // whatever the zone says for that date
  const std::time_t seconds = std::mktime(&tm);
  if (seconds == static_cast<std::time_t>(-1) && !(tm.tm_year == 69 && tm.tm_mon == 11 && tm.tm_mday == 31)) return std::nullopt;
  if (tm.tm_mday != t.day) return std::nullopt;  // 31 February
  std::int64_t ns = 0;
  if (__builtin_mul_overflow(static_cast<std::int64_t>(seconds), std::int64_t{1'000'000'000}, &ns) ||
      __builtin_add_overflow(ns, static_cast<std::int64_t>(t.millisecond) * kNsPerMs, &ns))
    return std::nullopt;  // beyond int64 nanoseconds (before 1677 or after 2262)
  return ns;
}

std::int64_t floor_to_millisecond(std::int64_t epoch_ns) {
  std::int64_t ms = epoch_ns / kNsPerMs;
  if (epoch_ns % kNsPerMs < 0) --ms;
  return ms * kNsPerMs;
}

std::optional<std::int64_t> parse_asc_date(std::string_view text) {
  LocalTime t;
  std::string_view token = next_token(text);
  if (month_number(token) == 0) token = next_token(text);  // the weekday, in whichever language
  t.month = month_number(token);
  if (t.month == 0 || !parse_int(next_token(text), t.day) || !parse_clock(next_token(text), t)) return std::nullopt;
  token = next_token(text);
  if (equal_nocase(token, "am") || equal_nocase(token, "pm")) {
    if (t.hour < 1 || t.hour > 12) return std::nullopt;
    if (equal_nocase(token, "am") && t.hour == 12) t.hour = 0;
    if (equal_nocase(token, "pm") && t.hour != 12) t.hour += 12;
    token = next_token(text);
  }
  if (token.size() != 4 || !parse_int(token, t.year) || !next_token(text).empty()) return std::nullopt;
  return from_local_time(t);
}

void format_asc_date(std::int64_t epoch_ns, char* out) {
  const LocalTime t = to_local_time(epoch_ns);
  auto put = [&out](int value, int digits) {
    for (int i = digits - 1; i >= 0; --i, value /= 10) out[i] = static_cast<char>('0' + value % 10);
    out += digits;
  };
  auto text = [&out](const char* s) {
    for (int i = 0; i < 3; ++i) *out++ = s[i];
  };
  text(kWeekdays[static_cast<std::size_t>(t.weekday) % 7]);
  *out++ = ' ';
  text(kMonths[static_cast<std::size_t>(t.month - 1) % 12]);
  *out++ = ' ';
  put(t.day, 2);
  *out++ = ' ';
  put(t.hour, 2);
  *out++ = ':';
  put(t.minute, 2);
  *out++ = ':';
  put(t.second, 2);
  *out++ = '.';
  put(t.millisecond, 3);
  *out++ = ' ';
  put(t.year, 4);
}

}  // namespace anglegw::protocol::detail
