#pragma once
// Reader and writer for the can-utils log format, as `candump -l` writes and `canplayer` reads:
//   (1436509052.249713) vcan0 123#DEADBEEF
// standard (3 hex digits) and extended (8) ids, RTR `R` with optional length digit, CAN FD `##`
// + flags nibble (BRS 1, ESI 2, FDF 4: old ##0/##1 and new ##4/##5 both read) up to 64 bytes,
// error frames (8-digit id with the 0x20000000 error flag), '.' separators in data, 6- or 9-digit
// fractions (6 written by default: Debian's canplayer reads only 6), the direction marker newer
// candump versions append (" R" received, " T" transmitted: kept in LogRecord::direction, written
// back when known). Files are read and written through log_io.hpp (LogReader, LogWriter).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "anglegw/common/result.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/log_record.hpp"

namespace anglegw::protocol {

// Longest line format_candump_line() produces, without the newline.
inline constexpr std::size_t kMaxCandumpLineLength = 1 + 20 + 1 + 9 + 2 + kMaxInterfaceNameLength + 1 + 8 + 3 + 128 + 2;

enum class CandumpErrorCode : std::uint8_t {
  kNotARecord,     // line does not start with '(': not a candump record
  kBadTimestamp,   // "(sec.frac)" malformed, or the fraction is not 6 or 9 digits
  kBadInterface,   // missing, or longer than 15 characters
  kBadId,          // not 3 or 8 hex digits, or out of range
  kMissingHash,    // no '#' after the id
  kBadData,        // odd hex digit count, non-hex characters
  kTooLong,        // more than 8 (classic) or 64 (FD) bytes
  kBadFdFlags,     // the nibble after "##" missing or not hex
  kBadRtrLength,   // RTR length digit not 0-8
  kTrailingGarbage,
};

struct CandumpError {
  CandumpErrorCode code = CandumpErrorCode::kNotARecord;
  std::size_t column = 0;  // 0-based offset of the problem in the line
  [[nodiscard]] std::string_view reason() const;  // static text, e.g. "bad CAN id"
};

// Parses one line (trailing '\r'/'\n' ignored). No allocation.
[[nodiscard]] Result<LogRecord, CandumpError> parse_candump_line(std::string_view line);

// Parses only the frame part ("123#DEADBEEF", "123##1AABB", "123#R"), as cansend takes it.
[[nodiscard]] Result<Frame, CandumpError> parse_candump_frame(std::string_view text);

enum class FractionDigits : std::uint8_t { k6 = 6, k9 = 9 };

// Writes "(sec.frac) iface frame" (no newline; " R" or " T" after it when the record's direction is
// known) into `out`; returns the length, or 0 if `out` is too small (kMaxCandumpLineLength always
// suffices). Lowercase never: hex digits are uppercase.
std::size_t format_candump_line(const LogRecord& record, std::span<char> out,
                                FractionDigits digits = FractionDigits::k6);
std::size_t format_candump_line(const Frame& frame, std::string_view interface, std::span<char> out,
                                FractionDigits digits = FractionDigits::k6, Direction direction = Direction::kUnknown);
// Only the frame part ("123#DEADBEEF").
std::size_t format_candump_frame(const Frame& frame, std::span<char> out);

}  // namespace anglegw::protocol
