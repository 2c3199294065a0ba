// Vector ASC writer: hex base, absolute timestamps (µs) from a date that is the first record's
// time truncated to the millisecond, so that date + stamp is every record's time to 1 µs in
// asc2log, python-can and CANoe alike. Lines are laid out as log2asc and CANoe lay them out
// (asc2log finds CANFD data by its spacing).

#include <chrono>
#include <cstring>

#include "anglegw/protocol/candump.hpp"
#include "asc_format.hpp"
#include "log_codec.hpp"
#include "log_time.hpp"

namespace anglegw::protocol::detail {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";
constexpr std::size_t kMaxAscLineLength = 40 + 64 + 3 * 64 + 60 + 40;

char* put_text(char* p, std::string_view text) {
  std::memcpy(p, text.data(), text.size());
  return p + text.size();
}

char* put_spaces(char* p, std::size_t n) {
  std::memset(p, ' ', n);
  return p + n;
}

// Decimal, right-aligned in `width` (min_digits zero-padded).
char* put_decimal(char* p, std::uint64_t value, std::size_t width, std::size_t min_digits = 1) {
  char digits[24];
  std::size_t n = 0;
  do {
    digits[n++] = static_cast<char>('0' + value % 10);
    value /= 10;
  } while (value != 0);
  while (n < min_digits) digits[n++] = '0';
  if (width > n) p = put_spaces(p, width - n);
  while (n > 0) *p++ = digits[--n];
  return p;
}

// Upper-case hex without leading zeros, right-aligned in `width`.
char* put_hex_right(char* p, std::uint32_t value, std::size_t width) {
  char digits[8];
  std::size_t n = 0;
  do {
    digits[n++] = kHex[value & 0xF];
    value >>= 4;
  } while (value != 0);
  if (width > n) p = put_spaces(p, width - n);
  while (n > 0) *p++ = digits[--n];
  return p;
}

// "123" or "1FFFFFFFx" into `out`; its length.
std::size_t format_id(const Frame& f, char* out) {
  char* p = put_hex_right(out, f.id, 0);
  if (f.extended) *p++ = 'x';
  return static_cast<std::size_t>(p - out);
}

char* put_bytes(char* p, const Frame& f, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    *p++ = ' ';
    *p++ = kHex[f.data[i] >> 4];
    *p++ = kHex[f.data[i] & 0xF];
  }
  return p;
}

class AscEncoder final : public Encoder {
 public:
  AscEncoder(ByteOutput& out, const ChannelMap& channels) : out_(out), channels_(channels) {}

  Result<void, Error> write(const Frame& f, std::string_view interface, Direction direction) override {
    const bool first = !clock_.started();
    auto offset = clock_.offset(f.timestamp_ns, out_.name());
    if (!offset) return unexpected(offset.error());
    if (first) {
      if (auto written = header(clock_.start_ns()); !written) return written;
    }
    const std::int64_t offset_ns = *offset;
    const unsigned channel = channels_.channel(interface);
    auto room = out_.reserve(kMaxAscLineLength);
    if (!room) return unexpected(room.error());
    char* const begin = *room;
    const auto offset_us = static_cast<std::uint64_t>(offset_ns / 1000);
    char* p = put_decimal(begin, offset_us / 1'000'000, 4);
    *p++ = '.';
    p = put_decimal(p, offset_us % 1'000'000, 0, 6);
    *p++ = ' ';
    const std::string_view dir = direction == Direction::kTx ? "Tx" : "Rx";
    char id[10];
    if (f.is_error()) {
      p = put_decimal(p, channel, 0);
      p = put_spaces(p, channel < 10 ? 2 : 1);
      p = put_text(p, "ErrorFrame ");
      p = put_text(p, kAscSocketCanTag);
      p += format_candump_frame(f, std::span<char>(p, kMaxCandumpLineLength));
    } else if (f.is_fd()) {
      const std::uint8_t length = f.length > kMaxFdLength ? kMaxFdLength : f.length;
      std::uint32_t flags = kAscFlagFdf;
      if ((f.flags & kFlagBrs) != 0) flags |= kAscFlagBrs;
      if ((f.flags & kFlagEsi) != 0) flags |= kAscFlagEsi;
      p = put_text(p, "CANFD ");
      p = put_decimal(p, channel, 3);
      *p++ = ' ';
      p = put_text(p, dir);
      *p++ = ' ';
      const std::size_t id_length = format_id(f, id);
      p = put_spaces(p, 11 - id_length);
      p = put_text(p, std::string_view(id, id_length));
      p = put_spaces(p, 34);
      *p++ = (f.flags & kFlagBrs) != 0 ? '1' : '0';
      *p++ = ' ';
      *p++ = (f.flags & kFlagEsi) != 0 ? '1' : '0';
      *p++ = ' ';
      *p++ = "0123456789abcdef"[fd_dlc_for_length(length)];
      *p++ = ' ';
      p = put_decimal(p, length, 2);
      p = put_bytes(p, f, length);
      p = put_text(p, "        0    0 ");
      p = put_hex_right(p, flags, 8);
      p = put_text(p, "        0        0        0        0        0");
    } else {
      p = put_decimal(p, channel, 0);
      p = put_spaces(p, channel < 10 ? 2 : 1);
      const std::size_t id_length = format_id(f, id);
      p = put_text(p, std::string_view(id, id_length));
      p = put_spaces(p, id_length < 15 ? 16 - id_length : 1);
      p = put_text(p, dir);
      p = put_text(p, "   ");
      const std::uint8_t length = f.length > kMaxClassicLength ? kMaxClassicLength : f.length;
      *p++ = f.is_rtr() ? 'r' : 'd';
      *p++ = ' ';
      *p++ = static_cast<char>('0' + length);
      if (!f.is_rtr()) p = put_bytes(p, f, length);
    }
    *p++ = '\n';
    out_.commit(static_cast<std::size_t>(p - begin));
    return {};
  }

  Result<void, Error> flush() override { return out_.flush(); }

  Result<void, Error> finish() override {
    if (!clock_.started()) {  // an empty log, dated now
      const auto now = std::chrono::system_clock::now().time_since_epoch();
      if (auto written = header(floor_to_millisecond(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count()));
          !written)
        return written;
    }
    return out_.write("End TriggerBlock\n");
  }

  std::size_t clamped() const override { return clock_.clamped(); }

 private:
  Result<void, Error> header(std::int64_t date_ns) {
    char date[kAscDateLength];
    format_asc_date(date_ns, date);
    const std::string_view d(date, kAscDateLength);
    std::string text;
    text.reserve(160);
    text.append("date ").append(d).append("\nbase hex  timestamps absolute\nno internal events logged\n");
    text.append("Begin Triggerblock ").append(d).append("\n");
    return out_.write(text);
  }

  ByteOutput& out_;
  ChannelAssigner channels_;
  LogClock clock_;
};

}  // namespace

std::unique_ptr<Encoder> make_asc_encoder(ByteOutput& out, const ChannelMap& channels) {
  return std::make_unique<AscEncoder>(out, channels);
}

}  // namespace anglegw::protocol::detail
