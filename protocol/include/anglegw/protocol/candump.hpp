#pragma once
// Reader and writer for the can-utils log format, as `candump -l` writes and `canplayer` reads:
//   (1436509052.249713) vcan0 123#DEADBEEF
// standard (3 hex digits) and extended (8) ids, RTR `R` with optional length digit, CAN FD `##`
// + flags nibble (BRS 1, ESI 2, FDF 4: old ##0/##1 and new ##4/##5 both read) up to 64 bytes,
// error frames (8-digit id with the 0x20000000 error flag), '.' separators in data, 6- or 9-digit
// fractions (6 written by default: Debian's canplayer reads only 6), lines not starting with '('
// skipped as canplayer does.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

inline constexpr std::size_t kMaxInterfaceNameLength = 15;  // IFNAMSIZ - 1
// Longest line format_candump_line() produces, without the newline.
inline constexpr std::size_t kMaxCandumpLineLength = 1 + 20 + 1 + 9 + 2 + kMaxInterfaceNameLength + 1 + 8 + 3 + 128;

struct LogRecord {
  Frame frame;
  std::array<char, kMaxInterfaceNameLength + 1> interface{};  // NUL-terminated

  [[nodiscard]] std::string_view interface_name() const;
  // Copies at most kMaxInterfaceNameLength characters.
  void set_interface_name(std::string_view name);
};

enum class CandumpErrorCode : std::uint8_t {
  kNotARecord,     // line does not start with '(' (comments, blank lines): skipped by readers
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

// Writes "(sec.frac) iface frame" (no newline) into `out`; returns the length, or 0 if `out` is
// too small (kMaxCandumpLineLength always suffices). Lowercase never: hex digits are uppercase.
std::size_t format_candump_line(const LogRecord& record, std::span<char> out,
                                FractionDigits digits = FractionDigits::k6);
std::size_t format_candump_line(const Frame& frame, std::string_view interface, std::span<char> out,
                                FractionDigits digits = FractionDigits::k6);
// Only the frame part ("123#DEADBEEF").
std::size_t format_candump_frame(const Frame& frame, std::span<char> out);

enum class ReadMode : std::uint8_t {
  kStopAtFirstError,  // next() fails on the first malformed line
  kSkipAndCount,      // malformed lines are skipped and counted; the first few messages are kept
};

struct CandumpFileError {
  std::string message;  // "file:line: reason", or "file: <strerror>" for I/O errors
  std::size_t line = 0;  // 0 for I/O errors
  bool io = false;
};
// The project's error: kIo for I/O errors, else kBadData.
[[nodiscard]] Error to_error(const CandumpFileError& error);

class CandumpReader {
 public:
  [[nodiscard]] static Result<CandumpReader, CandumpFileError> open(const std::string& path,
                                                                    ReadMode mode = ReadMode::kStopAtFirstError);
  // Reads from memory (tests, stdin already slurped); `name` is used in messages.
  [[nodiscard]] static CandumpReader from_string(std::string text, std::string name,
                                                 ReadMode mode = ReadMode::kStopAtFirstError);

  CandumpReader(CandumpReader&&) noexcept;
  CandumpReader& operator=(CandumpReader&&) noexcept;
  ~CandumpReader();

  // true: `out` holds the next record; false: end of input.
  [[nodiscard]] Result<bool, CandumpFileError> next(LogRecord& out);

  [[nodiscard]] std::size_t line_number() const;    // of the line last read
  [[nodiscard]] std::size_t records() const;        // records returned
  [[nodiscard]] std::size_t skipped_lines() const;  // lines not starting with '('
  [[nodiscard]] std::size_t malformed_lines() const;  // skipped in kSkipAndCount mode
  [[nodiscard]] const std::vector<std::string>& first_errors() const;  // up to 10 "file:line: reason"

  struct Impl;

 private:
  explicit CandumpReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class CandumpWriter {
 public:
  // Creates or truncates `path`.
  [[nodiscard]] static Result<CandumpWriter, CandumpFileError> open(const std::string& path,
                                                                    FractionDigits digits = FractionDigits::k6);
  // Writes to an existing stream (e.g. stdout); not closed by the writer.
  [[nodiscard]] static CandumpWriter to_stream(std::FILE* stream, std::string name,
                                               FractionDigits digits = FractionDigits::k6);

  CandumpWriter(CandumpWriter&&) noexcept;
  CandumpWriter& operator=(CandumpWriter&&) noexcept;
  ~CandumpWriter();  // flushes and closes (errors ignored: call close() to see them)

  [[nodiscard]] Result<void, CandumpFileError> write(const LogRecord& record);
  [[nodiscard]] Result<void, CandumpFileError> write(const Frame& frame, std::string_view interface);
  [[nodiscard]] Result<void, CandumpFileError> flush();
  [[nodiscard]] Result<void, CandumpFileError> close();
  [[nodiscard]] std::size_t records() const;

  struct Impl;

 private:
  explicit CandumpWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anglegw::protocol
