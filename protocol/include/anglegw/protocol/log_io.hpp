#pragma once
// CAN logs in the three formats CAN users live in, read and written as one stream of LogRecords:
//
//   candump  can-utils' `candump -l` / `-L` files ("(1700000000.123456) vcan0 123#DEADBEEF")
//   ASC      Vector's text log (CANoe, CANalyzer, most loggers' export): date/base header,
//            classic, CANFD and ErrorFrame lines, Rx/Tx, Begin/End Triggerblock
//   BLF      Vector's binary log: file header, zlib-compressed LOG_CONTAINERs of CAN_MESSAGE(2),
//            CAN_FD_MESSAGE(_64) and CAN_ERROR(_EXT) objects
//
// Reading streams in constant memory whatever the file size (a bounded buffer, one container's
// inflate state). The format is recognised from the content, then the extension, unless forced.
// A line or object that is not a record is an error naming `file:line:col` (text) or
// `file:offset` (BLF), unless skip_malformed makes it a count; comments, unknown events and
// unknown objects are skipped and counted (skipped()). Nothing is dropped silently.
//
// Channels: ASC/BLF channel N is interface can{N-1} (as asc2log writes) unless the ChannelMap
// says otherwise; when writing, interfaces take channels 1, 2, ... in order of first appearance
// (mapped interfaces their mapped channel); channel 0 is never written (Vector tools reject it).
// Timestamps: ASC dates and the BLF header's SYSTEMTIME are local time, as CANoe writes them;
// records are exact to 1 µs (ASC) and 1 ns (BLF) against the log's start.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/log_record.hpp"

namespace anglegw::protocol {

enum class LogFormat : std::uint8_t { kCandump, kAsc, kBlf };

[[nodiscard]] std::string_view to_string(LogFormat format);           // "candump", "asc", "blf"
[[nodiscard]] std::optional<LogFormat> parse_log_format(std::string_view name);
// .asc -> ASC, .blf -> BLF (any case), .log -> candump; nothing for other names.
[[nodiscard]] std::optional<LogFormat> log_format_for_extension(std::string_view path);

// Longest line a text log may have: longer lines are an error, never read whole into memory.
inline constexpr std::size_t kMaxLogLineLength = 16 * 1024;

// ASC/BLF channel numbers <-> interface names: "1=can0,2=vcan1".
class ChannelMap {
 public:
  [[nodiscard]] static Result<ChannelMap, Error> parse(std::string_view text);

  // Reading: the mapped interface of `channel`, else can{N-1} (channel 0: "canX", as asc2log writes).
  void name_interface(unsigned channel, LogRecord& record) const;
  // Writing: the channel mapped to `interface`, 0 when none is.
  [[nodiscard]] unsigned channel_of(std::string_view interface) const;
  [[nodiscard]] bool empty() const { return entries_.empty(); }

  struct Entry {
    unsigned channel = 0;
    std::string interface;
  };
  [[nodiscard]] const std::vector<Entry>& entries() const { return entries_; }

 private:
  std::vector<Entry> entries_;
};

struct LogReadOptions {
  std::optional<LogFormat> format;  // forced; else recognised from the content, then the extension
  bool skip_malformed = false;      // malformed records are counted and skipped instead of an error
  ChannelMap channels;
};

class LogReader {
 public:
  // `path` "-" reads standard input; any other path must be a regular file: a directory, FIFO,
  // device or socket is refused before it is opened (an I/O error saying what it is).
  [[nodiscard]] static Result<LogReader, Error> open(const std::string& path, const LogReadOptions& options = {});
  // Reads `bytes` (tests, fuzzers); `name` is used in messages.
  [[nodiscard]] static Result<LogReader, Error> from_bytes(std::string bytes, std::string name,
                                                           const LogReadOptions& options = {});

  LogReader(LogReader&&) noexcept;
  LogReader& operator=(LogReader&&) noexcept;
  ~LogReader();

  // true: `out` holds the next record; false: end of the log. No allocation per record.
  [[nodiscard]] Result<bool, Error> next(LogRecord& out);

  [[nodiscard]] LogFormat format() const;
  [[nodiscard]] const std::string& name() const;
  [[nodiscard]] std::size_t records() const;    // records returned
  [[nodiscard]] std::size_t malformed() const;  // malformed records skipped (skip_malformed)
  [[nodiscard]] std::size_t skipped() const;    // comments, unknown events and objects skipped
  [[nodiscard]] const std::vector<std::string>& first_errors() const;  // up to 10 "file:line:col: reason"
  // Where the last record came from, for messages: "file:line" (text logs), "file: record N" (BLF).
  [[nodiscard]] std::string location() const;
  // "12 records, 3 comments and other events skipped, 1 malformed record skipped" (the nonzero parts).
  [[nodiscard]] std::string summary() const;

  struct Impl;

 private:
  explicit LogReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct LogWriteOptions {
  std::optional<LogFormat> format;  // forced; else from the extension, else candump
  ChannelMap channels;
  FractionDigits candump_digits = FractionDigits::k6;
};

class LogWriter {
 public:
  // Creates or truncates `path`; "-" writes standard output (BLF only when it is a seekable file:
  // its header, written last, holds the file size and the object count).
  [[nodiscard]] static Result<LogWriter, Error> open(const std::string& path, const LogWriteOptions& options = {});
  // Appends to `out`, which must outlive the writer (tests, fuzzers); the format must be given.
  [[nodiscard]] static LogWriter to_memory(std::string& out, LogFormat format, const LogWriteOptions& options = {});

  LogWriter(LogWriter&&) noexcept;
  LogWriter& operator=(LogWriter&&) noexcept;
  ~LogWriter();  // closes (errors ignored: call close() to see them)

  [[nodiscard]] Result<void, Error> write(const LogRecord& record);
  [[nodiscard]] Result<void, Error> write(const Frame& frame, std::string_view interface,
                                          Direction direction = Direction::kUnknown);
  // candump and ASC: hands what is buffered to the system. BLF keeps its open container (a
  // container per flush would defeat compression); close() writes it.
  [[nodiscard]] Result<void, Error> flush();
  [[nodiscard]] Result<void, Error> close();

  [[nodiscard]] LogFormat format() const;
  [[nodiscard]] const std::string& name() const;
  [[nodiscard]] std::size_t records() const;
  // ASC and BLF: records earlier than the log's start (its first record) cannot be written as
  // such; they are written at the start and counted here.
  [[nodiscard]] std::size_t clamped() const;

  struct Impl;

 private:
  explicit LogWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anglegw::protocol
