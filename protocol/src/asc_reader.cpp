// Vector ASC reader: the date/base header, classic, CANFD and ErrorFrame events, Begin/End
// Triggerblock. Comments and events that are not CAN frames (statistics, chip states, "Start of
// measurement", other buses, transmit requests) are skipped and counted; a line that is neither is
// a malformed record naming file:line:col.

#include <cctype>
#include <charconv>

#include "anglegw/protocol/candump.hpp"
#include "asc_format.hpp"
#include "log_codec.hpp"
#include "log_time.hpp"

namespace anglegw::protocol::detail {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t'; }

bool equal_nocase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != b[i]) return false;
  return true;
}

bool starts_with_nocase(std::string_view text, std::string_view prefix) {
  return text.size() >= prefix.size() && equal_nocase(text.substr(0, prefix.size()), prefix);
}

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return true;
}

// Whitespace-separated tokens of one line, with their columns.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line), rest_(line) {}
  std::string_view next() {
    skip_space();
    std::size_t n = 0;
    while (n < rest_.size() && !is_space(rest_[n])) ++n;
    const std::string_view token = rest_.substr(0, n);
    rest_.remove_prefix(n);
    return token;
  }
  std::string_view peek() const {
    Tokens copy = *this;
    return copy.next();
  }
  std::string_view rest() const { return rest_; }
  // 1-based column of `token` (a view into the line), or of the line's end for an empty one.
  std::size_t column(std::string_view token) const {
    const char* at = token.empty() ? line_.data() + line_.size() : token.data();
    return static_cast<std::size_t>(at - line_.data()) + 1;
  }

 private:
  void skip_space() {
    while (!rest_.empty() && is_space(rest_.front())) rest_.remove_prefix(1);
  }
  std::string_view line_;
  std::string_view rest_;
};

bool parse_unsigned(std::string_view text, int base, std::uint32_t max, std::uint32_t& out) {
  if (text.empty()) return false;
  std::uint32_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value, base);
  if (ec != std::errc() || end != text.data() + text.size() || value > max) return false;
  out = value;
  return true;
}

// "123", "1FFFFFFFx": the id and whether it is extended.
bool parse_id(std::string_view text, int base, std::uint32_t& id, bool& extended) {
  extended = !text.empty() && (text.back() == 'x' || text.back() == 'X');
  if (extended) text.remove_suffix(1);
  if (text.size() > (base == 16 ? 8u : 10u)) return false;
  return parse_unsigned(text, base, extended ? kMaxExtendedId : kMaxStandardId, id);
}

// "12.345678" (1 to 9 fraction digits) -> nanoseconds; at most what int64 nanoseconds hold.
bool parse_seconds(std::string_view text, std::int64_t& ns) {
  constexpr std::int64_t kMaxSeconds = 9'223'372'035;
  const std::size_t dot = text.find('.');
  if (dot == 0 || dot == std::string_view::npos || dot > 10 || text.size() - dot - 1 < 1 || text.size() - dot - 1 > 9)
    return false;
  std::int64_t seconds = 0;
  for (std::size_t i = 0; i < dot; ++i) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
    seconds = seconds * 10 + (text[i] - '0');
  }
  if (seconds > kMaxSeconds) return false;
  std::int64_t fraction = 0;
  std::int64_t scale = 100'000'000;
  for (std::size_t i = dot + 1; i < text.size(); ++i, scale /= 10) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) return false;
    fraction += (text[i] - '0') * scale;
  }
  ns = seconds * 1'000'000'000 + fraction;
  return true;
}

enum class Outcome : std::uint8_t { kRecord, kNothing };

class AscDecoder final : public Decoder {
 public:
  AscDecoder(ByteInput& in, ReadState& state) : lines_(in, state), state_(state) {}

  Result<bool, Error> next(LogRecord& out) override {
    std::string_view line;
    for (;;) {
      auto got = lines_.next(line);
      if (!got || !*got) return got;
      auto outcome = handle(line, out);
      if (!outcome) return unexpected(outcome.error());
      if (*outcome == Outcome::kRecord) return true;
    }
  }

 private:
  std::string location(std::size_t column) const { return lines_.location(column); }

  Result<Outcome, Error> bad(std::size_t column, const std::string& message) {
    if (auto error = state_.malformed_record(location(column) + message)) return unexpected(*error);
    return Outcome::kNothing;
  }

  Outcome skip() {
    ++state_.skipped;
    return Outcome::kNothing;
  }

  Result<Outcome, Error> handle(std::string_view line, LogRecord& out) {
    Tokens tokens(line);
    const std::string_view first = tokens.peek();
    if (first.empty()) return Outcome::kNothing;
    const std::string_view text = line.substr(tokens.column(first) - 1);
    if (std::isdigit(static_cast<unsigned char>(first.front()))) return event(tokens, out);
    if (starts_with_nocase(text, "date ")) {
      const auto date = parse_asc_date(text.substr(5));
      if (!date) return bad(tokens.column(first), "unreadable date: expected e.g. \"date Tue Nov 14 22:13:20.123 2023\"");
      if (!triggerblock_date_) base_ns_ = *date;
      return Outcome::kNothing;
    }
    if (starts_with_nocase(text, "base ")) return base_line(tokens);
    if (starts_with_nocase(text, "//")) return skip();
    if (starts_with_nocase(text, "begin triggerblock")) {
      const std::string_view date_text = text.substr(18);
      bool blank = true;
      for (char c : date_text) blank = blank && is_space(c);
      if (blank) return Outcome::kNothing;
      const auto date = parse_asc_date(date_text);
      if (!date) return bad(tokens.column(first), "unreadable Begin Triggerblock date");
      base_ns_ = *date;  // the trigger block's start, as python-can reads it; CANoe writes the header's date here
      triggerblock_date_ = true;
      return Outcome::kNothing;
    }
    if (starts_with_nocase(text, "end triggerblock") || equal_nocase(text, "internal events logged") ||
        equal_nocase(text, "no internal events logged"))
      return Outcome::kNothing;
    return bad(tokens.column(first), "not an ASC line: \"" + escaped_excerpt(text) + "\"");
  }

  // "base hex|dec [timestamps absolute|relative]"
  Result<Outcome, Error> base_line(Tokens& tokens) {
    tokens.next();
    const std::string_view base = tokens.next();
    if (equal_nocase(base, "hex")) base_ = 16;
    else if (equal_nocase(base, "dec")) base_ = 10;
    else return bad(tokens.column(base), "base must be hex or dec");
    const std::string_view keyword = tokens.next();
    if (keyword.empty()) return Outcome::kNothing;
    const std::string_view mode = tokens.next();
    if (!equal_nocase(keyword, "timestamps") || (!equal_nocase(mode, "absolute") && !equal_nocase(mode, "relative")))
      return bad(tokens.column(keyword), "expected \"timestamps absolute\" or \"timestamps relative\"");
    const bool relative = equal_nocase(mode, "relative");
    if (stamps_line_ != 0 && relative != relative_ && events_seen_) {
      // Events after this line would be placed in time by another rule than those before it.
      return unexpected(Error::bad_data(location(tokens.column(mode)) + "timestamps " + std::string(mode) + " here, but " +
                                        (relative_ ? "relative" : "absolute") + " at line " +
                                        std::to_string(stamps_line_) +
                                        ": a log mixing relative and absolute timestamps cannot be placed in time"));
    }
    relative_ = relative;
    stamps_line_ = lines_.number();
    return Outcome::kNothing;
  }

  Result<Outcome, Error> event(Tokens& tokens, LogRecord& out) {
    const std::string_view stamp = tokens.next();
    std::int64_t offset_ns = 0;
    if (!parse_seconds(stamp, offset_ns)) return bad(tokens.column(stamp), "bad timestamp: expected seconds with a fraction");
    std::int64_t when_ns = offset_ns;
    std::int64_t timestamp_ns = 0;
    if ((relative_ && __builtin_add_overflow(last_ns_, offset_ns, &when_ns)) ||
        __builtin_add_overflow(base_ns_, when_ns, &timestamp_ns))
      return bad(tokens.column(stamp), "timestamp out of range");
    last_ns_ = when_ns;
    events_seen_ = true;
    out = LogRecord{};
    out.frame.timestamp_ns = timestamp_ns;

    const std::string_view kind = tokens.next();
    if (kind == "CANFD") return fd_event(tokens, out);
    if (!all_digits(kind)) return skip();  // "Start of measurement", "CAN 1 Status:...", other buses
    std::uint32_t channel = 0;
    if (!parse_unsigned(kind, 10, 65535, channel)) return bad(tokens.column(kind), "bad channel number");
    if (starts_with_nocase(tokens.peek(), "errorframe")) return error_event(tokens, channel, Direction::kUnknown, out);
    return classic_event(tokens, channel, out);
  }

  // Rx, Tx; a transmit request (TxRq) is not a frame on the bus: `request`, to be skipped.
  static bool read_direction(std::string_view token, LogRecord& out, bool& request) {
    request = token == "TxRq";
    if (token == "Rx") out.direction = Direction::kRx;
    else if (token == "Tx") out.direction = Direction::kTx;
    return request || token == "Rx" || token == "Tx";
  }

  // `count` data bytes into f.data (kRecord: all read).
  Result<Outcome, Error> data_bytes(Tokens& tokens, std::uint32_t count, Frame& f, const std::string& what) {
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::string_view byte = tokens.next();
      std::uint32_t value = 0;
      if (byte.empty()) return bad(tokens.column(byte), what + " but " + std::to_string(i) + " data bytes");
      if (!parse_unsigned(byte, base_, 255, value) || byte.size() > 3)
        return bad(tokens.column(byte), "bad data byte \"" + escaped_excerpt(byte) + "\"");
      f.data[i] = static_cast<std::uint8_t>(value);
    }
    return Outcome::kRecord;
  }

  Result<Outcome, Error> classic_event(Tokens& tokens, std::uint32_t channel, LogRecord& out) {
    Frame& f = out.frame;
    const std::string_view id = tokens.next();
    const std::string_view dir = tokens.next();
    const bool is_frame_line = dir == "Rx" || dir == "Tx" || dir == "TxRq";
    if (!parse_id(id, base_, f.id, f.extended)) {
      if (!is_frame_line) return skip();  // "1  Statistic: ...", "1  Status: ..."
      return bad(tokens.column(id), "bad CAN id \"" + escaped_excerpt(id) + "\" (standard ids up to 7FF, extended end in x)");
    }
    bool request = false;
    if (!read_direction(dir, out, request))
      return bad(tokens.column(dir), "expected Rx or Tx after the id");
    if (request) return skip();
    const std::string_view type = tokens.next();
    if (type == "r" || type == "R") {
      f.flags |= kFlagRtr;
      std::uint32_t dlc = 0;
      if (parse_unsigned(tokens.peek(), base_, 15, dlc)) tokens.next();
      f.length = static_cast<std::uint8_t>(dlc > 8 ? 8 : dlc);
      return finish(channel, out);
    }
    if (type != "d" && type != "D") return bad(tokens.column(type), "expected d (data) or r (remote) after the direction");
    const std::string_view dlc_text = tokens.next();
    std::uint32_t dlc = 0;
    if (!parse_unsigned(dlc_text, base_, 15, dlc)) return bad(tokens.column(dlc_text), "bad DLC");
    const std::uint32_t count = dlc > 8 ? 8 : dlc;
    if (auto bytes = data_bytes(tokens, count, f, "DLC " + std::string(dlc_text)); !bytes || *bytes != Outcome::kRecord)
      return bytes;
    f.length = static_cast<std::uint8_t>(count);
    return finish(channel, out);  // what follows the data ("Length = ...", "BitCount = ...") is CANoe's
  }

  // CANFD <ch> <dir> <id> [name] <brs> <esi> <dlc> <data length> <data> [<duration> <length> <flags> ...]
  Result<Outcome, Error> fd_event(Tokens& tokens, LogRecord& out) {
    Frame& f = out.frame;
    const std::string_view channel_text = tokens.next();
    std::uint32_t channel = 0;
    if (!parse_unsigned(channel_text, 10, 65535, channel)) return bad(tokens.column(channel_text), "bad channel number");
    const std::string_view dir = tokens.next();
    bool request = false;
    if (!read_direction(dir, out, request))
      return bad(tokens.column(dir), "expected Rx or Tx after the channel");
    if (request) return skip();
    if (starts_with_nocase(tokens.peek(), "errorframe")) return error_event(tokens, channel, out.direction, out);
    const std::string_view id = tokens.next();
    if (!parse_id(id, base_, f.id, f.extended))
      return bad(tokens.column(id), "bad CAN id \"" + escaped_excerpt(id) + "\" (standard ids up to 7FF, extended end in x)");
    std::string_view brs = tokens.next();
    if (brs != "0" && brs != "1") brs = tokens.next();  // a symbolic message name
    const std::string_view esi = tokens.next();
    if ((brs != "0" && brs != "1") || (esi != "0" && esi != "1"))
      return bad(tokens.column(brs), "expected BRS and ESI (0 or 1) after the id");
    const std::string_view dlc_text = tokens.next();
    std::uint32_t dlc = 0;
    if (dlc_text.size() != 1 || !parse_unsigned(dlc_text, 16, 15, dlc)) return bad(tokens.column(dlc_text), "bad DLC");
    const std::string_view length_text = tokens.next();
    std::uint32_t length = 0;
    if (!parse_unsigned(length_text, 10, kMaxFdLength, length))
      return bad(tokens.column(length_text), "bad data length (0 to 64)");
    if (auto bytes = data_bytes(tokens, length, f, "data length " + std::to_string(length)); !bytes || *bytes != Outcome::kRecord)
      return bytes;
    tokens.next();  // message duration
    tokens.next();  // message length (bits)
    const std::string_view flags_text = tokens.next();
    std::uint32_t flags = kAscFlagFdf;
    if (!flags_text.empty() && !parse_unsigned(flags_text, 16, 0xFFFFFFFFu, flags))
      return bad(tokens.column(flags_text), "bad flags");
    if ((flags & kAscFlagFdf) != 0) {
      if (length > fd_length_for_dlc(static_cast<std::uint8_t>(dlc)))
        return bad(tokens.column(length_text), "data length " + std::to_string(length) + " beyond what DLC " +
                                                   std::string(dlc_text) + " holds");
      f.flags |= kFlagFd;
      if (brs == "1") f.flags |= kFlagBrs;
      if (esi == "1") f.flags |= kFlagEsi;
      f.length = static_cast<std::uint8_t>(length);
    } else if ((flags & kAscFlagRemote) != 0) {  // a classic remote frame on an FD channel
      f.flags |= kFlagRtr;
      f.length = static_cast<std::uint8_t>(dlc > 8 ? 8 : dlc);
    } else {  // a classic data frame on an FD channel
      if (length > kMaxClassicLength) return bad(tokens.column(length_text), "a classic frame of more than 8 bytes");
      f.length = static_cast<std::uint8_t>(length);
    }
    return finish(channel, out);
  }

  Result<Outcome, Error> error_event(Tokens& tokens, std::uint32_t channel, Direction dir, LogRecord& out) {
    tokens.next();  // "ErrorFrame"
    const std::string_view rest = tokens.rest();
    const std::size_t tag = rest.find(kAscSocketCanTag);
    Frame& f = out.frame;
    const std::int64_t timestamp_ns = f.timestamp_ns;
    if (tag != std::string_view::npos) {
      Tokens detail(rest.substr(tag + kAscSocketCanTag.size()));
      const std::string_view text = detail.next();
      auto parsed = parse_candump_frame(text);
      if (!parsed || !parsed->is_error())
        return bad(tokens.column(rest) + tag + kAscSocketCanTag.size(), "bad SocketCAN error frame after ErrorFrame");
      f = *parsed;
    } else {  // what asc2log makes of an ErrorFrame line
      f.flags = kFlagError;
      f.id = kCanErrBusError;
      f.length = 8;
    }
    f.timestamp_ns = timestamp_ns;
    out.direction = dir;
    return finish(channel, out);
  }

  Outcome finish(std::uint32_t channel, LogRecord& out) {
    state_.channels.name_interface(channel, out);
    return Outcome::kRecord;
  }

  TextLines lines_;
  ReadState& state_;
  int base_ = 16;
  bool relative_ = false;
  std::size_t stamps_line_ = 0;  // the line that declared the timestamp mode
  bool events_seen_ = false;
  bool triggerblock_date_ = false;
  std::int64_t base_ns_ = 0;  // the log's start: its date, or its trigger block's
  std::int64_t last_ns_ = 0;  // the previous event's time since the start (relative timestamps)
};

}  // namespace

std::unique_ptr<Decoder> make_asc_decoder(ByteInput& in, ReadState& state) {
  return std::make_unique<AscDecoder>(in, state);
}

}  // namespace anglegw::protocol::detail
