// candump log format: parse and format single lines, no allocation.

#include "anglegw/protocol/candump.hpp"

#include <algorithm>
#include <cstring>

namespace anglegw::protocol {
namespace {

constexpr std::uint32_t kErrorFlag = 0x20000000u;  // CAN_ERR_FLAG
constexpr std::uint8_t kFdBrs = 0x01;            // CANFD_BRS
constexpr std::uint8_t kFdEsi = 0x02;            // CANFD_ESI
constexpr std::int64_t kMaxSeconds = 9'223'372'035;  // seconds * 1e9 still fits in int64

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

bool is_space(char c) { return c == ' ' || c == '\t'; }
// What the kernel accepts in a name (dev_valid_name: no '/', ':' or white space) and a log can
// carry: no control characters, no NUL (a name is stored NUL-terminated).
bool is_interface_name_char(char c) {
  const auto u = static_cast<unsigned char>(c);
  return u > 0x20 && u != 0x7F && c != '/' && c != ':';
}

Unexpected<CandumpError> fail(CandumpErrorCode code, std::size_t column) {
  return unexpected(CandumpError{code, column});
}

// Parses hex byte pairs (with optional '.' separators) from text[pos..end) into frame.data.
// Stops at '_' (classic len8_dlc suffix) or the end; returns the position reached or an error.
Result<std::size_t, CandumpError> parse_data(std::string_view text, std::size_t pos, std::size_t max_length,
                                             Frame& frame, std::size_t base) {
  std::size_t length = 0;
  while (pos < text.size()) {
    const char c = text[pos];
    if (c == '.') {
      ++pos;
      continue;
    }
    if (c == '_') break;
    const int high = hex_value(c);
    if (high < 0) return fail(CandumpErrorCode::kBadData, base + pos);
    if (pos + 1 >= text.size()) return fail(CandumpErrorCode::kBadData, base + pos);
    const int low = hex_value(text[pos + 1]);
    if (low < 0) return fail(CandumpErrorCode::kBadData, base + pos + 1);
    if (length >= max_length) return fail(CandumpErrorCode::kTooLong, base + pos);
    frame.data[length++] = static_cast<std::uint8_t>((high << 4) | low);
    pos += 2;
  }
  frame.length = static_cast<std::uint8_t>(length);
  return pos;
}

Result<Frame, CandumpError> parse_frame_at(std::string_view text, std::size_t base) {
  Frame frame;
  std::size_t hash = text.find('#');
  if (hash == std::string_view::npos) {
    // Report a bad id if the id itself is not hex, else the missing '#'.
    for (std::size_t i = 0; i < text.size(); ++i)
      if (hex_value(text[i]) < 0) return fail(CandumpErrorCode::kBadId, base + i);
    return fail(CandumpErrorCode::kMissingHash, base + text.size());
  }
  if (hash != 3 && hash != 8) return fail(CandumpErrorCode::kBadId, base);
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int digit = hex_value(text[i]);
    if (digit < 0) return fail(CandumpErrorCode::kBadId, base + i);
    id = (id << 4) | static_cast<std::uint32_t>(digit);
  }
  if (hash == 3) {
    if (id > kMaxStandardId) return fail(CandumpErrorCode::kBadId, base);
  } else if ((id & kErrorFlag) != 0) {
    if ((id & ~(kErrorFlag | kMaxExtendedId)) != 0) return fail(CandumpErrorCode::kBadId, base);
    frame.flags |= kFlagError;
    id &= kMaxExtendedId;
  } else {
    if (id > kMaxExtendedId) return fail(CandumpErrorCode::kBadId, base);
    frame.extended = true;
  }
  frame.id = id;

  std::size_t pos = hash + 1;
  if (pos < text.size() && text[pos] == '#') {  // CAN FD: "##<flags nibble><data>"
    if (frame.is_error()) return fail(CandumpErrorCode::kBadFdFlags, base + pos);
    ++pos;
    if (pos >= text.size()) return fail(CandumpErrorCode::kBadFdFlags, base + pos);
    const int nibble = hex_value(text[pos]);
    if (nibble < 0) return fail(CandumpErrorCode::kBadFdFlags, base + pos);
    frame.flags |= kFlagFd;
    if ((nibble & kFdBrs) != 0) frame.flags |= kFlagBrs;
    if ((nibble & kFdEsi) != 0) frame.flags |= kFlagEsi;
    auto end = parse_data(text, pos + 1, kMaxFdLength, frame, base);
    if (!end) return unexpected(end.error());
    if (*end != text.size()) return fail(CandumpErrorCode::kBadData, base + *end);
    return frame;
  }
  if (pos < text.size() && (text[pos] == 'R' || text[pos] == 'r')) {  // remote request
    if (frame.is_error()) return fail(CandumpErrorCode::kBadData, base + pos);
    frame.flags |= kFlagRtr;
    ++pos;
    if (pos < text.size()) {
      const int digit = hex_value(text[pos]);
      if (digit < 0 || digit > 8) return fail(CandumpErrorCode::kBadRtrLength, base + pos);
      frame.length = static_cast<std::uint8_t>(digit);
      ++pos;
      if (pos < text.size() && text[pos] == '_') pos += 2;  // len8_dlc suffix: accepted, ignored
      if (pos != text.size()) return fail(CandumpErrorCode::kBadRtrLength, base + std::min(pos, text.size()));
    }
    return frame;
  }
  auto end = parse_data(text, pos, kMaxClassicLength, frame, base);
  if (!end) return unexpected(end.error());
  pos = *end;
  if (pos < text.size()) {  // "_<dlc>": raw DLC 9..F of an 8-byte classic frame, accepted and ignored
    if (frame.length != 8 || pos + 2 != text.size() || hex_value(text[pos + 1]) < 9)
      return fail(CandumpErrorCode::kBadData, base + pos);
  }
  return frame;
}

char* put_hex(char* out, std::uint32_t value, int digits) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (int i = digits - 1; i >= 0; --i) out[i] = kHex[value & 0xF], value >>= 4;
  return out + digits;
}

char* put_decimal(char* out, std::uint64_t value, int min_digits) {
  char tmp[24];
  int n = 0;
  do {
    tmp[n++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value != 0);
  while (n < min_digits) tmp[n++] = '0';
  while (n > 0) *out++ = tmp[--n];
  return out;
}

constexpr std::size_t kMaxFrameTextLength = 8 + 3 + 128;

std::size_t format_frame_into(const Frame& frame, char* out) {
  char* p = out;
  if (frame.is_error()) {
    p = put_hex(p, (frame.id & kMaxExtendedId) | kErrorFlag, 8);
  } else if (frame.extended) {
    p = put_hex(p, frame.id & kMaxExtendedId, 8);
  } else {
    p = put_hex(p, frame.id & kMaxStandardId, 3);
  }
  *p++ = '#';
  const std::size_t max_length = frame.is_fd() ? kMaxFdLength : kMaxClassicLength;
  const std::size_t length = std::min<std::size_t>(frame.length, max_length);
  if (frame.is_fd() && !frame.is_error()) {
    *p++ = '#';
    // Flags written without FDF (0x04) so that older canplayer versions read them too; newer ones
    // add FDF themselves.
    std::uint32_t nibble = 0;
    if ((frame.flags & kFlagBrs) != 0) nibble |= kFdBrs;
    if ((frame.flags & kFlagEsi) != 0) nibble |= kFdEsi;
    p = put_hex(p, nibble, 1);
  } else if (frame.is_rtr()) {
    *p++ = 'R';
    if (length > 0) p = put_hex(p, static_cast<std::uint32_t>(length), 1);
    return static_cast<std::size_t>(p - out);
  }
  for (std::size_t i = 0; i < length; ++i) p = put_hex(p, frame.data[i], 2);
  return static_cast<std::size_t>(p - out);
}

}  // namespace

std::string_view CandumpError::reason() const {
  switch (code) {
    case CandumpErrorCode::kNotARecord: return "not a candump record: expected \"(seconds.fraction) interface frame\"";
    case CandumpErrorCode::kBadTimestamp: return "bad timestamp: expected (seconds.fraction) with 6 or 9 fraction digits";
    case CandumpErrorCode::kBadInterface: return "bad or missing interface name";
    case CandumpErrorCode::kBadId: return "bad CAN id: expected 3 (standard) or 8 (extended) hex digits";
    case CandumpErrorCode::kMissingHash: return "missing '#' after the CAN id";
    case CandumpErrorCode::kBadData: return "bad data: expected pairs of hex digits";
    case CandumpErrorCode::kTooLong: return "too many data bytes (8 classic, 64 CAN FD)";
    case CandumpErrorCode::kBadFdFlags: return "bad CAN FD flags: expected one hex digit after '##'";
    case CandumpErrorCode::kBadRtrLength: return "bad remote request length: expected one digit 0-8 after 'R'";
    case CandumpErrorCode::kTrailingGarbage: return "unexpected text after the frame";
  }
  return "malformed line";
}

Result<Frame, CandumpError> parse_candump_frame(std::string_view text) { return parse_frame_at(text, 0); }

Result<LogRecord, CandumpError> parse_candump_line(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  if (line.empty() || line.front() != '(') return fail(CandumpErrorCode::kNotARecord, 0);
  LogRecord record;

  // "(seconds.fraction)"
  std::size_t pos = 1;
  std::int64_t seconds = 0;
  const std::size_t seconds_start = pos;
  while (pos < line.size() && line[pos] >= '0' && line[pos] <= '9') {
    seconds = seconds * 10 + (line[pos] - '0');
    if (seconds > kMaxSeconds) return fail(CandumpErrorCode::kBadTimestamp, pos);
    ++pos;
  }
  if (pos == seconds_start || pos >= line.size() || line[pos] != '.')
    return fail(CandumpErrorCode::kBadTimestamp, pos);
  ++pos;
  const std::size_t fraction_start = pos;
  std::int64_t fraction = 0;
  while (pos < line.size() && line[pos] >= '0' && line[pos] <= '9' && pos - fraction_start < 9) {
    fraction = fraction * 10 + (line[pos] - '0');
    ++pos;
  }
  const std::size_t fraction_digits = pos - fraction_start;
  if ((fraction_digits != 6 && fraction_digits != 9) || pos >= line.size() || line[pos] != ')')
    return fail(CandumpErrorCode::kBadTimestamp, pos);
  ++pos;
  record.frame.timestamp_ns = seconds * 1'000'000'000 + (fraction_digits == 6 ? fraction * 1000 : fraction);

  // interface
  const std::size_t gap = pos;
  while (pos < line.size() && is_space(line[pos])) ++pos;
  if (pos == gap) return fail(CandumpErrorCode::kBadTimestamp, pos);
  const std::size_t name_start = pos;
  while (pos < line.size() && !is_space(line[pos])) ++pos;
  const std::size_t name_length = pos - name_start;
  if (name_length == 0 || name_length > kMaxInterfaceNameLength)
    return fail(CandumpErrorCode::kBadInterface, name_start);
  for (std::size_t i = name_start; i < pos; ++i)
    if (!is_interface_name_char(line[i])) return fail(CandumpErrorCode::kBadInterface, i);
  record.set_interface_name(line.substr(name_start, name_length));

  // frame
  while (pos < line.size() && is_space(line[pos])) ++pos;
  const std::size_t frame_start = pos;
  while (pos < line.size() && !is_space(line[pos])) ++pos;
  if (pos == frame_start) return fail(CandumpErrorCode::kBadId, frame_start);
  auto frame = parse_frame_at(line.substr(frame_start, pos - frame_start), frame_start);
  if (!frame) return unexpected(frame.error());
  const std::int64_t timestamp_ns = record.frame.timestamp_ns;
  record.frame = *frame;
  record.frame.timestamp_ns = timestamp_ns;

  // Optional direction marker newer candump versions append (" R" received, " T" transmitted).
  while (pos < line.size() && is_space(line[pos])) ++pos;
  if (pos < line.size()) {
    const char marker = line[pos];
    if ((marker != 'R' && marker != 'T') || (pos + 1 < line.size() && !is_space(line[pos + 1])))
      return fail(CandumpErrorCode::kTrailingGarbage, pos);
    record.direction = marker == 'R' ? Direction::kRx : Direction::kTx;
    ++pos;
    while (pos < line.size() && is_space(line[pos])) ++pos;
    if (pos != line.size()) return fail(CandumpErrorCode::kTrailingGarbage, pos);
  }
  return record;
}

std::size_t format_candump_frame(const Frame& frame, std::span<char> out) {
  char buffer[kMaxFrameTextLength];
  const std::size_t n = format_frame_into(frame, buffer);
  if (n > out.size()) return 0;
  std::copy_n(buffer, n, out.data());
  return n;
}

std::size_t format_candump_line(const Frame& frame, std::string_view interface, std::span<char> out,
                                FractionDigits digits, Direction direction) {
  char buffer[kMaxCandumpLineLength];
  char* p = buffer;
  const std::int64_t ns = std::max<std::int64_t>(frame.timestamp_ns, 0);
  *p++ = '(';
  p = put_decimal(p, static_cast<std::uint64_t>(ns / 1'000'000'000), 10);
  *p++ = '.';
  const auto sub = static_cast<std::uint64_t>(ns % 1'000'000'000);
  p = digits == FractionDigits::k9 ? put_decimal(p, sub, 9) : put_decimal(p, sub / 1000, 6);
  *p++ = ')';
  *p++ = ' ';
  const std::size_t name_length = std::min(interface.size(), kMaxInterfaceNameLength);
  p = std::copy_n(interface.data(), name_length, p);
  *p++ = ' ';
  p += format_frame_into(frame, p);
  if (direction != Direction::kUnknown) {
    *p++ = ' ';
    *p++ = direction == Direction::kRx ? 'R' : 'T';
  }
  const auto n = static_cast<std::size_t>(p - buffer);
  if (n > out.size()) return 0;
  std::copy_n(buffer, n, out.data());
  return n;
}

std::size_t format_candump_line(const LogRecord& record, std::span<char> out, FractionDigits digits) {
  return format_candump_line(record.frame, record.interface_name(), out, digits, record.direction);
}

}  // namespace anglegw::protocol
