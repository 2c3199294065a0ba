#pragma once
// What LogReader and LogWriter hold behind their one interface: a decoder or an encoder per
// format, the counters and messages they share, and the format recognition.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "byte_io.hpp"

namespace anglegw::protocol::detail {

// Counters and the first messages of a reader, whatever its format.
struct ReadState {
  std::string name;
  bool skip_malformed = false;
  ChannelMap channels;
  std::size_t records = 0;
  std::size_t malformed = 0;
  std::size_t skipped = 0;
  std::vector<std::string> first_errors;
  std::size_t line = 0;  // text logs: the number of the last line read (0: BLF, no lines)

  // A malformed record: the error to return, or nothing when it is skipped and counted.
  [[nodiscard]] std::optional<Error> malformed_record(std::string message);
};

// The lines of a text log, numbered: a line longer than kMaxLogLineLength is a malformed record
// (skipped past when counting), never read whole.
class TextLines {
 public:
  TextLines(ByteInput& in, ReadState& state) : in_(in), state_(state) {}
  // The next line; false at the end.
  [[nodiscard]] Result<bool, Error> next(std::string_view& line);
  // "file:line:column: " of the current line.
  [[nodiscard]] std::string location(std::size_t column) const;
  [[nodiscard]] std::size_t number() const { return number_; }

 private:
  ByteInput& in_;
  ReadState& state_;
  std::size_t number_ = 0;
};

// A written log's clock: its start is the first record's time truncated to the millisecond (the
// date ASC and BLF carry); a record earlier than that is written at the start and counted.
class LogClock {
 public:
  // Nanoseconds from the start to `timestamp_ns` (the first call sets the start).
  [[nodiscard]] Result<std::int64_t, Error> offset(std::int64_t timestamp_ns, const std::string& name);
  [[nodiscard]] bool started() const { return started_; }
  [[nodiscard]] std::int64_t start_ns() const { return start_ns_; }
  [[nodiscard]] std::size_t clamped() const { return clamped_; }

 private:
  bool started_ = false;
  std::int64_t start_ns_ = 0;
  std::size_t clamped_ = 0;
};

class Decoder {
 public:
  virtual ~Decoder() = default;
  [[nodiscard]] virtual Result<bool, Error> next(LogRecord& out) = 0;
};

class Encoder {
 public:
  virtual ~Encoder() = default;
  [[nodiscard]] virtual Result<void, Error> write(const Frame& frame, std::string_view interface,
                                                  Direction direction) = 0;
  [[nodiscard]] virtual Result<void, Error> flush() = 0;
  // Writes what the format keeps for the end (ASC's last line, BLF's last container and header).
  [[nodiscard]] virtual Result<void, Error> finish() = 0;
  [[nodiscard]] virtual std::size_t clamped() const { return 0; }
};

[[nodiscard]] std::unique_ptr<Decoder> make_candump_decoder(ByteInput& in, ReadState& state);
[[nodiscard]] std::unique_ptr<Decoder> make_asc_decoder(ByteInput& in, ReadState& state);
[[nodiscard]] std::unique_ptr<Decoder> make_blf_decoder(ByteInput& in, ReadState& state);

[[nodiscard]] std::unique_ptr<Encoder> make_candump_encoder(ByteOutput& out, FractionDigits digits);
[[nodiscard]] std::unique_ptr<Encoder> make_asc_encoder(ByteOutput& out, const ChannelMap& channels);
[[nodiscard]] Result<std::unique_ptr<Encoder>, Error> make_blf_encoder(ByteOutput& out, const ChannelMap& channels);

// The format of a log from its first bytes (and its name's extension when they say nothing):
// an error that says what the bytes look like when they are none of the three.
[[nodiscard]] Result<LogFormat, Error> detect_log_format(std::span<const std::uint8_t> head, std::string_view name,
                                                         bool at_end);

// Interfaces -> channels for ASC and BLF writers: mapped ones first, then 1, 2, ... by first
// appearance, skipping mapped channels. No allocation after an interface's first record.
class ChannelAssigner {
 public:
  explicit ChannelAssigner(const ChannelMap& map) : map_(map) {}
  [[nodiscard]] unsigned channel(std::string_view interface);

 private:
  struct Seen {
    std::string interface;
    unsigned channel;
  };
  const ChannelMap& map_;
  std::vector<Seen> seen_;
  std::size_t last_ = 0;
  unsigned next_ = 1;
};

// `text` for a message: printable ASCII kept, anything else as \xNN, at most `limit` characters.
[[nodiscard]] std::string escaped_excerpt(std::string_view text, std::size_t limit = 40);

}  // namespace anglegw::protocol::detail
