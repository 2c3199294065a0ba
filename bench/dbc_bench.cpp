// DBC library benchmarks: decode, encode and load, each beside a same-run hand-written baseline,
// with the ratios printed at the end. Figures, never assertions.
//
//   build/h-dbcperf/bench/dbc_bench --benchmark_repetitions=5 --benchmark_min_time=0.5
//       --benchmark_report_aggregates_only=true
//
// (Debian's Google Benchmark 1.7 takes --benchmark_min_time in plain seconds; 1.8 wants "0.5s".)
// With repetitions the ratio table uses each benchmark's median, else its single run.
//
// The message is a steering-angle frame: 16-bit Motorola signed angle, 12-bit rate, 4-bit
// status, 10-bit Intel signed torque, two flags, counter, checksum (8 bytes, 8 signals).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <span>
#include <sstream>
#include <string>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"

namespace {

using namespace anglegw::dbc;

constexpr const char* kSteeringDbc = R"(VERSION ""
BO_ 37 STEER: 8 EPS
 SG_ ANGLE : 7|16@0- (0.1,0) [-3276.8|3276.7] "deg" GW
 SG_ RATE : 23|12@0+ (0.5,0) [0|2047.5] "deg/s" GW
 SG_ STATUS : 27|4@0+ (1,0) [0|15] "" GW
 SG_ TORQUE : 32|10@1- (0.01,0) [-5.12|5.11] "Nm" GW
 SG_ FLAG_A : 42|1@1+ (1,0) [0|1] "" GW
 SG_ FLAG_B : 43|1@1+ (1,0) [0|1] "" GW
 SG_ COUNTER : 44|4@1+ (1,0) [0|15] "" GW
 SG_ CHECKSUM : 56|8@1+ (1,0) [0|255] "" GW
)";

struct Steering {
  Database db;
  std::unique_ptr<Codec> codec;
  const MessageCodec* mc = nullptr;
  Steering() {
    auto r = parse_string(kSteeringDbc);
    if (!r) std::abort();
    db = std::move(r).value();
    codec = std::make_unique<Codec>(db);
    mc = codec->find(37, false);
  }
};
const Steering& steering() {
  static const Steering s;
  return s;
}

std::array<std::array<std::uint8_t, 8>, 64> frames() {
  std::array<std::array<std::uint8_t, 8>, 64> f{};
  std::uint32_t x = 12345;
  for (auto& frame : f)
    for (auto& b : frame) {
      x = x * 1664525u + 1013904223u;
      b = static_cast<std::uint8_t>(x >> 24);
    }
  return f;
}

// Hand-written decode of the same message to the same physical values.
struct HandDecoded {
  double angle, rate, torque;
  std::uint64_t status, flag_a, flag_b, counter, checksum;
};
inline HandDecoded hand_decode(const std::uint8_t* d) {
  HandDecoded o;
  o.angle = static_cast<double>(static_cast<std::int16_t>((d[0] << 8) | d[1])) * 0.1 + 0.0;
  o.rate = static_cast<double>((static_cast<unsigned>(d[2]) << 4) | (d[3] >> 4)) * 0.5 + 0.0;
  o.status = d[3] & 0x0Fu;
  const unsigned t = (d[4] | (static_cast<unsigned>(d[5]) << 8)) & 0x3FFu;
  o.torque = static_cast<double>(static_cast<int>(t << 22) >> 22) * 0.01 + 0.0;
  o.flag_a = (d[5] >> 2) & 1u;
  o.flag_b = (d[5] >> 3) & 1u;
  o.counter = d[5] >> 4;
  o.checksum = d[7];
  return o;
}

void BM_DecodeBaseline(benchmark::State& state) {
  const auto f = frames();
  std::size_t i = 0;
  for (auto _ : state) {
    HandDecoded o = hand_decode(f[i++ & 63].data());
    benchmark::DoNotOptimize(o);
  }
}
BENCHMARK(BM_DecodeBaseline);

void BM_Decode(benchmark::State& state) {
  const auto& s = steering();
  const auto f = frames();
  std::array<DecodedSignal, 8> out{};
  std::size_t i = 0;
  for (auto _ : state) {
    const DecodeResult r = s.mc->decode(f[i++ & 63], out);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Decode);

// Lookup by id plus decode, as the gateway does per frame.
void BM_FindAndDecode(benchmark::State& state) {
  const auto& s = steering();
  const auto f = frames();
  std::array<DecodedSignal, 8> out{};
  std::size_t i = 0;
  std::uint32_t id = 37;
  benchmark::DoNotOptimize(id);
  for (auto _ : state) {
    const MessageCodec* mc = s.codec->find(id, false);
    const DecodeResult r = mc->decode(f[i++ & 63], out);
    benchmark::DoNotOptimize(r);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_FindAndDecode);

// Signal by signal, as protocol/roles.cpp reads a frame (decode_signal per role).
void BM_DecodeEachSignal(benchmark::State& state) {
  const auto& s = steering();
  const auto f = frames();
  std::size_t i = 0;
  for (auto _ : state) {
    const std::span<const std::uint8_t> payload = f[i++ & 63];
    for (std::size_t k = 0; k < 8; ++k) {
      const DecodedSignal d = s.mc->decode_signal(payload, k);
      benchmark::DoNotOptimize(d);
    }
  }
}
BENCHMARK(BM_DecodeEachSignal);

// Round half to even without a libm call (what a careful hand-written encoder does).
inline double round_even(double x) {
  const double t = (std::fabs(x) + 4503599627370496.0) - 4503599627370496.0;
  return std::copysign(t, x);
}

void BM_EncodeBaseline(benchmark::State& state) {
  const double angle = -123.4, rate = 87.5, torque = 1.23;
  unsigned status = 3, counter = 0, checksum = 0xA5;
  std::array<std::uint8_t, 8> d{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(&angle);
    const auto a = static_cast<std::int64_t>(round_even((angle - 0.0) / 0.1));
    const auto r = static_cast<std::uint64_t>(round_even((rate - 0.0) / 0.5));
    const auto t = static_cast<std::int64_t>(round_even((torque - 0.0) / 0.01));
    if (a < -32768 || a > 32767 || r > 4095 || t < -512 || t > 511) std::abort();
    d[0] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(a) >> 8);
    d[1] = static_cast<std::uint8_t>(a);
    d[2] = static_cast<std::uint8_t>(r >> 4);
    d[3] = static_cast<std::uint8_t>(((r & 15u) << 4) | (status & 15u));
    d[4] = static_cast<std::uint8_t>(t);
    d[5] = static_cast<std::uint8_t>(((static_cast<std::uint64_t>(t) >> 8) & 3u) | (1u << 2) | (0u << 3) | ((counter & 15u) << 4));
    d[6] = 0;
    d[7] = static_cast<std::uint8_t>(checksum);
    counter = (counter + 1) & 15u;
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  state.counters["per_signal"] = benchmark::Counter(8, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_EncodeBaseline);

// One steering frame's values (index 6, the counter, is set per iteration).
std::array<EncodeValue, 8> steering_values() {
  return {EncodeValue::physical(-123.4),           EncodeValue::physical(87.5),
          EncodeValue::physical(Value::from_int(3)), EncodeValue::physical(1.23),
          EncodeValue::physical(Value::from_int(1)), EncodeValue::physical(Value::from_int(0)),
          EncodeValue::physical(Value::from_int(0)), EncodeValue::physical(Value::from_int(0xA5))};
}

void BM_Encode(benchmark::State& state) {
  const auto& s = steering();
  std::array<EncodeValue, 8> in = steering_values();
  std::array<std::uint8_t, 8> d{};
  std::int64_t counter = 0;
  for (auto _ : state) {
    in[6].value.i = counter;
    counter = (counter + 1) & 15;
    const EncodeResult r = s.mc->encode(in, d);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  state.counters["per_signal"] = benchmark::Counter(8, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Encode);

// Signal by signal into an existing payload, as protocol/roles.cpp writes a frame.
void BM_EncodeEachSignal(benchmark::State& state) {
  const auto& s = steering();
  std::array<EncodeValue, 8> in = steering_values();
  std::array<std::uint8_t, 8> d{};
  std::int64_t counter = 0;
  for (auto _ : state) {
    in[6].value.i = counter;
    counter = (counter + 1) & 15;
    for (std::size_t k = 0; k < 8; ++k) {
      const EncodeResult r = s.mc->encode_signal(k, in[k], d);
      benchmark::DoNotOptimize(r);
    }
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  state.counters["per_signal"] = benchmark::Counter(8, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_EncodeEachSignal);

std::string ford_path() { return std::string(ANGLEGW_BENCH_SHARED_DIR) + "/dbc-corpus/opendbc/ford_lincoln_base_pt.dbc"; }

// Baseline for the load: read the file and count its lines.
void BM_LoadBaseline(benchmark::State& state) {
  for (auto _ : state) {
    std::ifstream in(ford_path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    if (text.empty()) {
      state.SkipWithError("ford_lincoln_base_pt.dbc not found (../shared)");
      return;
    }
    benchmark::DoNotOptimize(std::count(text.begin(), text.end(), '\n'));
  }
}
BENCHMARK(BM_LoadBaseline)->Unit(benchmark::kMillisecond);

void BM_Load(benchmark::State& state) {
  for (auto _ : state) {
    auto db = load_file(ford_path());
    if (!db) {
      state.SkipWithError(db.error().to_string().c_str());
      return;
    }
    Codec codec(*db);  // compiled at load time: part of the figure
    benchmark::DoNotOptimize(codec.messages().data());
  }
}
BENCHMARK(BM_Load)->Unit(benchmark::kMillisecond);

// Collects the time per iteration of each benchmark for the ratio table: the median of the
// repetitions when there are some (robust to the odd slow repetition on a shared machine).
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (r.run_type == Run::RT_Aggregate && !median) continue;
      // CPU time: on a shared, loaded machine wall time includes waiting for a core.
      const double ns = r.GetAdjustedCPUTime() * multiplier(r.time_unit);
      std::string name = r.benchmark_name();
      if (auto p = name.find("_median"); p != std::string::npos) name.resize(p);
      if (auto p = name.find('/'); p != std::string::npos) name.resize(p);
      if (median) {
        median_ns_[name] = ns;
      } else {
        single_ns_[name] = ns;  // the last repetition; replaced by the median below when present
      }
    }
  }
  void print_ratios() const {
    std::map<std::string, double> ns = single_ns_;
    for (const auto& [name, v] : median_ns_) ns[name] = v;
    std::printf("\nratios (same run, CPU time per iteration, %s):\n",
                median_ns_.empty() ? "single run" : "median of the repetitions");
    auto ratio = [&](const char* a, const char* b, double per, const char* unit) {
      auto ia = ns.find(a), ib = ns.find(b);
      if (ia == ns.end() || ib == ns.end()) return;
      std::printf("  %-20s %9.2f ns (%7.2f ns per %s) = %6.2fx %s (%.2f ns)\n", a, ia->second, ia->second / per, unit,
                  ia->second / ib->second, b, ib->second);
    };
    ratio("BM_Decode", "BM_DecodeBaseline", 1, "frame");
    ratio("BM_FindAndDecode", "BM_DecodeBaseline", 1, "frame");
    ratio("BM_DecodeEachSignal", "BM_DecodeBaseline", 8, "signal");
    ratio("BM_Encode", "BM_EncodeBaseline", 8, "signal");
    ratio("BM_EncodeEachSignal", "BM_EncodeBaseline", 8, "signal");
    ratio("BM_Load", "BM_LoadBaseline", 1, "load");
    std::printf("targets: decode <= 20 ns per frame, encode <= 10 ns per signal, load <= 30 ms\n");
  }

 private:
  static double multiplier(benchmark::TimeUnit u) {
    switch (u) {
      case benchmark::kNanosecond: return 1;
      case benchmark::kMicrosecond: return 1e3;
      case benchmark::kMillisecond: return 1e6;
      default: return 1e9;
    }
  }
  std::map<std::string, double> single_ns_;
  std::map<std::string, double> median_ns_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
