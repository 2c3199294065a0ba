#pragma once
// Wall-clock dates of the Vector formats (ASC's "date" line, BLF's SYSTEMTIME): local time, as
// CANoe writes and shows them, to the millisecond.

#include <cstdint>
#include <optional>
#include <string_view>

namespace anglegw::protocol::detail {

struct LocalTime {
  int year = 1970, month = 1, day = 1;  // month 1-12
  int hour = 0, minute = 0, second = 0, millisecond = 0;
  int weekday = 4;  // 0 = Sunday
};

// The local time of `epoch_ns`, truncated to the millisecond.
[[nodiscard]] LocalTime to_local_time(std::int64_t epoch_ns);
// Nanoseconds since the epoch of a local time; nothing for an impossible date or one beyond
// int64 nanoseconds (1677 to 2262).
[[nodiscard]] std::optional<std::int64_t> from_local_time(const LocalTime& t);
// `epoch_ns` truncated to the millisecond (towards the past).
[[nodiscard]] std::int64_t floor_to_millisecond(std::int64_t epoch_ns);

// ASC dates: "Tue Nov 14 22:13:20.123 2023" (also without weekday or milliseconds, with am/pm,
// English or German names as CANoe writes them in either language).
[[nodiscard]] std::optional<std::int64_t> parse_asc_date(std::string_view text);
// Writes "Tue Nov 14 22:13:20.123 2023" (24 hours, English, local time): 28 characters.
inline constexpr std::size_t kAscDateLength = 28;
void format_asc_date(std::int64_t epoch_ns, char* out);

}  // namespace anglegw::protocol::detail
