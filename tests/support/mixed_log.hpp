#pragma once
// A log of every frame kind for the log-format tests, independent of the simulator: classic data
// frames of 0-8 bytes, remote frames, CAN FD of every length class with BRS/ESI, kernel error
// frames (class bits, 8 data bytes); standard and extended ids; Rx/Tx; vcan0 and vcan1. Fixed
// seed, printed.

#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "anglegw/protocol/log_record.hpp"

namespace anglegw::test {

struct MixedLogOptions {
  bool whole_microseconds = true;  // as candump and ASC hold them; else any nanosecond
  bool error_frames = true;
};

inline std::vector<protocol::LogRecord> mixed_records(std::uint64_t seed, std::size_t count, MixedLogOptions options = {}) {
  using namespace protocol;
  std::printf("mixed log: seed %llu, %zu records\n", static_cast<unsigned long long>(seed), count);
  std::mt19937_64 rng(seed);
  std::vector<LogRecord> records;
  std::int64_t t = 1'700'000'000'000'000'000 + static_cast<std::int64_t>(rng() % 999'999'999);
  constexpr std::uint8_t kFdLengths[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::size_t i = 0; i < count; ++i) {
    LogRecord r;
    Frame& f = r.frame;
    t += 1 + static_cast<std::int64_t>(rng() % 3'000'000);  // up to 3 ms apart
    if (options.whole_microseconds) t -= t % 1000;
    f.timestamp_ns = t;
    const unsigned kind = static_cast<unsigned>(rng() % (options.error_frames ? 6 : 5));
    f.extended = (rng() & 1) != 0;
    f.id = static_cast<std::uint32_t>(rng() & (f.extended ? kMaxExtendedId : kMaxStandardId));
    if (kind <= 1) {
      f.length = static_cast<std::uint8_t>(rng() % 9);
    } else if (kind == 2) {
      f.flags = kFlagRtr;
      f.length = static_cast<std::uint8_t>(rng() % 9);
    } else if (kind <= 4) {
      f.flags = kFlagFd;
      if ((rng() & 1) != 0) f.flags |= kFlagBrs;
      if ((rng() & 3) == 0) f.flags |= kFlagEsi;
      f.length = kFdLengths[rng() % std::size(kFdLengths)];
    } else {
      f.flags = kFlagError;
      f.extended = false;
      f.id = static_cast<std::uint32_t>(rng() & 0x1FF) | 0x1;
      f.length = 8;
    }
    if (!f.is_rtr())
      for (std::size_t b = 0; b < f.length; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
    r.set_interface_name((rng() & 3) == 0 ? "vcan1" : "vcan0");
    r.direction = f.is_error() ? Direction::kUnknown : (rng() & 1) != 0 ? Direction::kTx : Direction::kRx;
    records.push_back(r);
  }
  return records;
}

}  // namespace anglegw::test
