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
  CandumpDecoder(ByteInput& in, ReadState& state) : in_(in), state_(state) {}

  Result<bool, Error> next(LogRecord& out) override {
    for (;;) {
      std::string_view line;
      auto got = in_.next_line(line, kMaxLogLineLength);
      if (!got) {
        if (got.error().kind != ErrorKind::kBadData) return unexpected(got.error());
        ++line_;
        if (auto error = state_.malformed_record(location(1) + got.error().message)) return unexpected(*error);
        if (auto skipped = in_.skip_line(); !skipped) return unexpected(skipped.error());
        continue;
      }
      if (!*got) return false;
      ++line_;
      if (blank(line)) continue;
      auto parsed = parse_candump_line(line);
      if (parsed) {
        out = *parsed;
        return true;
      }
      std::string message = location(parsed.error().column + 1) + std::string(parsed.error().reason());
      if (parsed.error().code == CandumpErrorCode::kNotARecord) message += ": \"" + escaped_excerpt(line) + "\"";
      if (auto error = state_.malformed_record(std::move(message))) return unexpected(*error);
    }
  }

 private:
  std::string location(std::size_t column) const {
    return state_.name + ":" + std::to_string(line_) + ":" + std::to_string(column) + ": ";
  }

  ByteInput& in_;
  ReadState& state_;
  std::size_t line_ = 0;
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
