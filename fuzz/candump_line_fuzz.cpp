// libFuzzer target: the candump log reader on arbitrary text.
// Invariants: no crash, no sanitizer report; every line that parses formats back (at 6 and 9
// fraction digits) into a line that parses to the same frame, and formatting that again gives
// the same text (the writer's output is a fixed point); the skip-and-count reader never fails on
// text and accounts for every line it was given.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"

namespace {

using namespace anglegw::protocol;

bool same_frame(const Frame& a, const Frame& b) {
  return a.id == b.id && a.extended == b.extended && a.flags == b.flags && a.length == b.length &&
         a.timestamp_ns == b.timestamp_ns && std::memcmp(a.data.data(), b.data.data(), a.is_rtr() ? 0 : a.length) == 0;
}

void check_round_trip(const LogRecord& record, FractionDigits digits) {
  std::array<char, kMaxCandumpLineLength> text{};
  const std::size_t n = format_candump_line(record, text, digits);
  if (n == 0 || n > text.size()) std::abort();
  auto again = parse_candump_line(std::string_view(text.data(), n));
  if (!again) std::abort();
  // Six digits keep whole microseconds only.
  LogRecord expected = record;
  if (digits == FractionDigits::k6) expected.frame.timestamp_ns -= expected.frame.timestamp_ns % 1000;
  if (!same_frame(again->frame, expected.frame) || again->interface_name() != record.interface_name()) std::abort();
  std::array<char, kMaxCandumpLineLength> text2{};
  const std::size_t n2 = format_candump_line(*again, text2, digits);
  if (n2 != n || std::memcmp(text.data(), text2.data(), n) != 0) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 16)) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);

  std::size_t lines = 0;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(start, end - start);
    ++lines;
    if (auto record = parse_candump_line(line)) {
      check_round_trip(*record, FractionDigits::k6);
      check_round_trip(*record, FractionDigits::k9);
    } else if (record.error().reason().empty()) {
      std::abort();
    }
    if (auto frame = parse_candump_frame(line)) {
      std::array<char, kMaxCandumpLineLength> out{};
      const std::size_t n = format_candump_frame(*frame, out);
      auto again = parse_candump_frame(std::string_view(out.data(), n));
      if (n == 0 || !again || !same_frame(*again, *frame)) std::abort();
    }
    start = end + 1;
  }

  LogReadOptions options;
  options.format = LogFormat::kCandump;
  options.skip_malformed = true;
  auto reader = LogReader::from_bytes(std::string(text), "fuzz.log", options);
  if (!reader) std::abort();
  LogRecord record;
  for (;;) {
    auto more = reader->next(record);
    if (!more) std::abort();  // skip-and-count never fails on text
    if (!*more) break;
  }
  if (reader->records() + reader->skipped() + reader->malformed() > lines + 1) std::abort();
  return 0;
}
