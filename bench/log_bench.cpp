// Log formats in memory: LogWriter and LogReader per record for candump, ASC and BLF, without
// process start-up, files or the other format's cost. Figures, never assertions; the same-run
// comparisons with asc2log, log2asc, python-can and the baseline build are in bench/log_formats.sh.
//
//   build/ci/bench/log_bench --benchmark_repetitions=5 --benchmark_min_time=0.5 --benchmark_report_aggregates_only=true
//
// The records: 100,000 mixed frames (classic 0-8 bytes, remote, CAN FD 0-64 bytes with BRS/ESI,
// error frames; standard and extended ids; Rx/Tx; two interfaces), fixed seed.

#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "anglegw/protocol/log_io.hpp"

namespace {

using namespace anglegw::protocol;

const std::vector<LogRecord>& records() {
  static const std::vector<LogRecord> r = [] {
    std::mt19937_64 rng(20261218);
    std::vector<LogRecord> out;
    std::int64_t t = 1'700'000'000'000'000'000;
    constexpr std::uint8_t kFd[] = {8, 12, 16, 32, 64};
    for (int i = 0; i < 100000; ++i) {
      LogRecord rec;
      Frame& f = rec.frame;
      t += 1000 * static_cast<std::int64_t>(1 + rng() % 1000);
      f.timestamp_ns = t;
      const auto kind = rng() % 10;
      f.extended = kind == 1;
      f.id = static_cast<std::uint32_t>(rng() & (f.extended ? kMaxExtendedId : kMaxStandardId));
      f.length = 8;
      if (kind == 2) f.flags = kFlagRtr, f.length = 2;
      if (kind == 3) f.flags = kFlagFd | kFlagBrs, f.length = kFd[rng() % 5];
      if (kind == 4) f.flags = kFlagError, f.extended = false, f.id = 0x80;
      for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
      rec.set_interface_name(kind == 5 ? "vcan1" : "vcan0");
      rec.direction = kind == 6 ? Direction::kTx : Direction::kRx;
      out.push_back(rec);
    }
    return out;
  }();
  return r;
}

std::string written(LogFormat format) {
  std::string bytes;
  auto writer = LogWriter::to_memory(bytes, format);
  for (const auto& r : records())
    if (!writer.write(r)) std::abort();
  if (!writer.close()) std::abort();
  return bytes;
}

void BM_Write(benchmark::State& state, LogFormat format) {
  std::string bytes;
  bytes.reserve(32 << 20);
  for (auto _ : state) {
    bytes.clear();
    auto writer = LogWriter::to_memory(bytes, format);
    for (const auto& r : records()) benchmark::DoNotOptimize(writer.write(r));
    benchmark::DoNotOptimize(writer.close());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(records().size()));
  state.counters["bytes_per_record"] = static_cast<double>(bytes.size()) / static_cast<double>(records().size());
}

void BM_Read(benchmark::State& state, LogFormat format) {
  const std::string bytes = written(format);
  LogReadOptions options;
  options.format = format;
  std::size_t n = 0;
  for (auto _ : state) {
    auto reader = LogReader::from_bytes(bytes, "bench", options);
    LogRecord r;
    n = 0;
    while (reader->next(r).value_or(false)) ++n;
    benchmark::DoNotOptimize(r);
  }
  if (n != records().size()) std::abort();
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(records().size()));
}

BENCHMARK_CAPTURE(BM_Write, candump, LogFormat::kCandump)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, candump, LogFormat::kCandump)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, asc, LogFormat::kAsc)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, asc, LogFormat::kAsc)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, blf, LogFormat::kBlf)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, blf, LogFormat::kBlf)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
