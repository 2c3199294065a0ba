// candump log files through LogReader/LogWriter: every line is a record (blank lines aside), any
// other line is a malformed record naming file:line:col.

#include <cctype>

#include "anglegw/protocol/candump.hpp"
#include "log_codec.hpp"

namespace anglegw::protocol::detail {
namespace {

bool blank(std::string_view line) {
  for (char c : line)
    if (c != ' ' && c != '\t') return false;
  return true;
}

class CandumpDecoder final : public Decoder {
 public:
  CandumpDecoder(ByteInput& in, ReadState& state) : lines_(in, state), state_(state) {}

  Result<bool, Error> next(LogRecord& out) override {
    std::string_view line;
    for (;;) {
      auto got = lines_.next(line);
      if (!got || !*got) return got;
      if (blank(line)) continue;
      auto parsed = parse_candump_line(line);
      if (parsed) {
        out = *parsed;
        return true;
      }
      std::string message = lines_.location(parsed.error().column + 1) + std::string(parsed.error().reason());
      if (parsed.error().code == CandumpErrorCode::kNotARecord) message += ": \"" + escaped_excerpt(line) + "\"";
      if (auto error = state_.malformed_record(std::move(message))) return unexpected(*error);
    }
  }

 private:
  TextLines lines_;
  ReadState& state_;
};

class CandumpEncoder final : public Encoder {
 public:
  CandumpEncoder(ByteOutput& out, FractionDigits digits) : out_(out), digits_(digits) {}

  Result<void, Error> write(const Frame& frame, std::string_view interface, Direction direction) override {
    auto room = out_.reserve(kMaxCandumpLineLength + 1);
    if (!room) return unexpected(room.error());
    const std::size_t n =
        format_candump_line(frame, interface, std::span<char>(*room, kMaxCandumpLineLength), digits_, direction);
    (*room)[n] = '\n';
    out_.commit(n + 1);
    return {};
  }
  Result<void, Error> flush() override { return out_.flush(); }
  Result<void, Error> finish() override { return {}; }

 private:
  ByteOutput& out_;
  FractionDigits digits_;
};

}  // namespace

std::unique_ptr<Decoder> make_candump_decoder(ByteInput& in, ReadState& state) {
  return std::make_unique<CandumpDecoder>(in, state);
}

std::unique_ptr<Encoder> make_candump_encoder(ByteOutput& out, FractionDigits digits) {
  return std::make_unique<CandumpEncoder>(out, digits);
}

}  // namespace anglegw::protocol::detail
