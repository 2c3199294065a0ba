#pragma once
// What the ASC and BLF fuzzers check of LogReader: no crash or sanitizer report on any bytes; every
// record a valid frame (ids in range, at most 8 bytes classic, 64 FD); and every record read comes
// back the same after writing it in the same format and reading that again (timestamps to the
// format's resolution; records earlier than the first are clamped to the log's start).

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "anglegw/protocol/log_io.hpp"

namespace anglegw::fuzz {

using namespace anglegw::protocol;

inline void check_valid(const Frame& f) {
  if (f.is_fd() ? f.length > kMaxFdLength : f.length > kMaxClassicLength) std::abort();
  if (f.id > (f.extended || f.is_error() ? kMaxExtendedId : kMaxStandardId)) std::abort();
  if (f.is_fd() && (f.is_rtr() || f.is_error())) std::abort();
}

inline std::vector<LogRecord> read_records(std::string bytes, LogReadOptions options) {
  std::vector<LogRecord> records;
  auto reader = LogReader::from_bytes(std::move(bytes), "fuzz", options);
  if (!reader) return records;
  LogRecord r;
  for (;;) {
    auto more = reader->next(r);
    if (!more) {
      if (more.error().message.empty()) std::abort();
      break;
    }
    if (!*more) break;
    check_valid(r.frame);
    if (r.interface_name().empty()) std::abort();
    records.push_back(r);
    if (records.size() > 100000) break;
  }
  return records;
}

// `resolution_ns`: what the format keeps of a timestamp (ASC 1000, BLF 1).
inline void check_round_trip(const std::vector<LogRecord>& records, LogFormat format, std::int64_t resolution_ns) {
  if (records.empty()) return;
  std::string bytes;
  {
    auto writer = LogWriter::to_memory(bytes, format);
    for (const auto& r : records) {
      if (!writer.write(r)) return;  // e.g. a BLF channel beyond 255 for CAN FD: refused, not written
    }
    if (!writer.close()) std::abort();
  }
  LogReadOptions options;
  options.format = format;
  const auto back = read_records(bytes, options);
  if (back.size() != records.size()) std::abort();
  // The log starts at the first record's millisecond; earlier records are written at the start.
  const std::int64_t first = records.front().frame.timestamp_ns;
  const std::int64_t start = first / 1'000'000 * 1'000'000 - (first % 1'000'000 < 0 ? 1'000'000 : 0);
  for (std::size_t i = 0; i < records.size(); ++i) {
    const Frame& a = records[i].frame;
    const Frame& b = back[i].frame;
    if (a.id != b.id || a.extended != b.extended || a.flags != b.flags || a.length != b.length) std::abort();
    if (!a.is_rtr() && std::memcmp(a.data.data(), b.data.data(), a.length) != 0) std::abort();
    const std::int64_t expected = a.timestamp_ns < start ? start : a.timestamp_ns - (a.timestamp_ns - start) % resolution_ns;
    if (b.timestamp_ns != expected) std::abort();
  }
}

}  // namespace anglegw::fuzz
