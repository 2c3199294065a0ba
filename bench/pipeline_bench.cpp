// The gateway's per-frame pipeline: Gateway::process() of one SENSOR_RAW frame (E2E check → decode
// by role → calibration for the temperature → angle → plausibility → online adaptation → unwrap →
// zero → rate → flags → encode ANGLE_OUT → counter and CRC), beside a same-run hand-written
// baseline (shift/mask decode of the same frame, offset/gain/orthogonality correction, std::atan2,
// shift/mask encode of ANGLE_OUT, table CRC-8H2F). Allocations are counted by replacing the global
// operator new: allocations/frame is reported per benchmark. Figures, never assertions.
//
//   build/h-bench/bench/pipeline_bench [--benchmark_repetitions=5 --benchmark_min_time=0.5]
//
// BM_RolesReadSensorRaw and BM_RolesEncodeAngleOut time the role layer's part of process() alone
// (the four reads of SENSOR_RAW; ANGLE_OUT's nine writes and its seal, role by role and through
// ResolvedRoles::FrameWriter as emit_angle() does).
//
// Input: 4000 simulator frames (shipped DBC, 1 kHz, a ±1.5-turn sine sweep with a 4 s period: one
// whole period, so each lap ends where the next begins, and a multiple of 16 counter values),
// replayed in a loop with timestamps advanced by 4 s per lap, so the gateway sees one continuous,
// valid stream that crosses turns both ways and stays inside ANGLE's ±4194° (a constant speed, as
// before, left that range after 12 laps: 97 % of the timed frames were saturated, invalid ones).
// The calibration store holds the simulator's truth parameters at 25 °C (as
// tests/support/gateway_harness.hpp does).

#include <benchmark/benchmark.h>

#include <unistd.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/sim/simulator.hpp"

// ---------------------------------------------------------------------------------------------
// Allocation counter: every operator new form of the program goes through these.

namespace {
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace

// malloc/free behind new/delete on purpose: gcc sees through the replacement when it inlines.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const auto a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

using namespace anglegw;

constexpr std::size_t kFrames = 4000;

struct Input {
  std::vector<protocol::Frame> frames;
  std::int64_t lap_ns = 0;  // time span of one lap (kFrames periods)
  calib::SensorParams params;
  std::uint8_t sensor_data_id = 0;
};

const Input& input() {
  static const Input in = [] {
    Input r;
    sim::SimulatorConfig config;
    config.seed = 7;
    config.duration_s = static_cast<double>(kFrames) / config.rate_hz;
    config.motion.kind = sim::MotionKind::kSineSweep;
    config.motion.sweep_turns = 1.5;
    config.motion.sweep_period_s = static_cast<double>(kFrames) / config.rate_hz;
    auto db = sim::load_simulator_dbc("");
    if (!db) std::abort();
    auto sim = sim::Simulator::create(config, std::move(db.value()));
    if (!sim) std::abort();
    sim::SimFrame f;
    while (sim->next(f))
      if (f.kind == sim::SimFrameKind::kSensor) r.frames.push_back(f.frame);
    if (r.frames.size() != kFrames) std::abort();
    r.lap_ns = sim->period_ns() * static_cast<std::int64_t>(kFrames);
    r.params = sim->params_at(25.0);
    r.sensor_data_id = sim->sensor_e2e().data_id;
    return r;
  }();
  return in;
}

// The input replayed lap after lap: each lap's timestamps shifted by the laps before it.
class LapCursor {
 public:
  explicit LapCursor(const Input& in, std::int64_t first_lap = 0) : in_(in), shift_ns_(first_lap * in.lap_ns) {}
  protocol::Frame next() {
    protocol::Frame frame = in_.frames[index_];
    frame.timestamp_ns += shift_ns_;
    if (++index_ == in_.frames.size()) {
      index_ = 0;
      shift_ns_ += in_.lap_ns;
    }
    return frame;
  }

 private:
  const Input& in_;
  std::size_t index_ = 0;
  std::int64_t shift_ns_;
};

// A temporary folder with the truth calibration store, removed at exit.
struct Store {
  std::filesystem::path dir;
  Store() {
    std::string pattern = (std::filesystem::temp_directory_path() / "anglegw-bench-XXXXXX").string();
    dir = mkdtemp(pattern.data());
    calib::SensorCalibration calibration;
    calibration.sensor_id = "1";
    calib::EolRecord record;
    record.method = "manual";
    record.temperature_c = 25.0;
    record.date = "2026-12-13T00:00:00Z";
    record.params = input().params;
    calibration.eol.push_back(record);
    if (!calib::save_calibration(dir / "calib.json", calibration)) std::abort();
  }
  ~Store() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
};
const Store& store() {
  static const Store s;
  return s;
}

std::unique_ptr<gateway::Gateway> make_gateway(config::OnlineMethod online) {
  config::GatewayConfig config;
  config.calib_path = (store().dir / "calib.json").string();
  config.sensors[0].online = online;
  auto gw = gateway::Gateway::create(config, [](const std::string&, bool) {}, /*persist=*/false);
  if (!gw) {
    std::fprintf(stderr, "pipeline_bench: Gateway::create: %s\n", gw.error().message.c_str());
    std::abort();
  }
  return std::move(gw.value());
}

void report_allocations(benchmark::State& state, std::uint64_t before) {
  const std::uint64_t allocations = g_allocations.load(std::memory_order_relaxed) - before;
  state.counters["allocs_per_frame"] =
      static_cast<double>(allocations) / static_cast<double>(std::max<benchmark::IterationCount>(1, state.iterations()));
  state.counters["allocs_total"] = static_cast<double>(allocations);
}

// arg0: online adaptation (0 off, 1 RLS: the default), arg1: with the replay's per-frame extras
// (tick of the cyclic frames due and persist(): what `anglegw run` does around process()).
void BM_GatewayProcess(benchmark::State& state) {
  const Input& in = input();
  const bool online = state.range(0) != 0;
  const bool extras = state.range(1) != 0;
  auto gw = make_gateway(online ? config::OnlineMethod::kRls : config::OnlineMethod::kOff);
  gateway::OutputBuffer out;
  // Warm-up: one lap (first frame, turn tracking, RLS coverage), outside the timing.
  for (const auto& f : in.frames) {
    gw->process(f, out);
    out.clear();
  }
  LapCursor laps(in, 1);
  std::uint64_t sent = 0;
  const std::uint64_t before = g_allocations.load(std::memory_order_relaxed);
  for (auto _ : state) {
    const protocol::Frame frame = laps.next();
    if (extras)
      while (gw->next_deadline_ns() <= frame.timestamp_ns) gw->tick(gw->next_deadline_ns(), out);
    gw->process(frame, out);
    if (extras) gw->persist(frame.timestamp_ns);
    sent += out.count;
    benchmark::DoNotOptimize(out.frames.data());
    benchmark::ClobberMemory();
    out.clear();
  }
  report_allocations(state, before);
  const auto& c = gw->pipelines()[0].counters();
  state.counters["valid_share"] = static_cast<double>(c.used) / static_cast<double>(std::max<std::uint64_t>(1, c.received));
  // ANGLE beyond its signal's range (saturated, published invalid): the path a real stream
  // should not be timed on.
  state.counters["saturated_share"] = static_cast<double>(c.saturated) / static_cast<double>(std::max<std::uint64_t>(1, c.sent));
  state.counters["out_per_frame"] = static_cast<double>(sent) / static_cast<double>(state.iterations());
  if (!gw->pipelines()[0].calibrated()) state.SkipWithError("pipeline not calibrated");
}
BENCHMARK(BM_GatewayProcess)->ArgNames({"online", "tick_persist"})->Args({1, 0})->Args({0, 0})->Args({1, 1});

// ---------------------------------------------------------------------------------------------
// The role layer alone (shipped DBC, sensor 1): the two parts of process() that go through
// protocol::ResolvedRoles, to see how much of the pipeline they are.

struct ShippedRoles {
  std::unique_ptr<dbc::LoadedDbc> dbc;
  std::unique_ptr<protocol::ResolvedRoles> roles;
};
const ShippedRoles& shipped_roles() {
  static const ShippedRoles shipped = [] {
    ShippedRoles r;
    auto dbc = dbc::load_dbc("", false);
    if (!dbc) std::abort();
    r.dbc = std::move(dbc.value());
    const std::vector<protocol::DbcSource> sources{{"anglegw.dbc", &r.dbc->database, &r.dbc->codec}};
    auto roles = protocol::ResolvedRoles::resolve(protocol::default_role_map(1), sources);
    if (!roles) std::abort();
    r.roles = std::make_unique<protocol::ResolvedRoles>(std::move(roles.value()));
    return r;
  }();
  return shipped;
}

// raw_x, raw_y, temperature, sensor_status of one SENSOR_RAW, as process_sensor_frame reads them.
void BM_RolesReadSensorRaw(benchmark::State& state) {
  const Input& in = input();
  const protocol::ResolvedRoles& roles = *shipped_roles().roles;
  std::size_t i = 0;
  const std::uint64_t before = g_allocations.load(std::memory_order_relaxed);
  for (auto _ : state) {
    const auto payload = in.frames[i].payload();
    if (++i == kFrames) i = 0;
    double x = 0, y = 0, t = 0, status = 0;
    bool present = roles.read(protocol::Role::kRawX, payload, x);
    present &= roles.read(protocol::Role::kRawY, payload, y);
    present &= roles.read(protocol::Role::kTemperature, payload, t);
    present &= roles.read(protocol::Role::kSensorStatus, payload, status);
    benchmark::DoNotOptimize(present);
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(y);
    benchmark::DoNotOptimize(t);
    benchmark::DoNotOptimize(status);
  }
  report_allocations(state, before);
}
BENCHMARK(BM_RolesReadSensorRaw);

// One ANGLE_OUT as emit_angle() encodes it: start values, angle, rate, 7 flags, counter and CRC.
// `write(role, value)` puts one role into the payload.
template <class Write>
void encode_angle_out_values(Write&& write, double angle, std::uint32_t flags) {
  using protocol::Role;
  write(Role::kAngle, angle);
  write(Role::kAngleRate, 90.0);
  write(Role::kAngleValid, (flags & 1u) != 0);
  write(Role::kCalibrated, true);
  write(Role::kOnlineActive, (flags & 2u) != 0);
  write(Role::kSignalFault, false);
  write(Role::kInputStale, false);
  write(Role::kInputError, (flags & 4u) != 0);
  write(Role::kTurnUnknown, false);
}

// arg: 0 role by role through ResolvedRoles::write(), 1 through ResolvedRoles::FrameWriter (as
// emit_angle() does; the argument keeps its first name, "composer", so runs compare across commits).
void BM_RolesEncodeAngleOut(benchmark::State& state) {
  const bool compose = state.range(0) != 0;
  const protocol::ResolvedRoles& roles = *shipped_roles().roles;
  protocol::E2eSealer sealer(roles.message(protocol::MessageSlot::kAngleOut)->e2e);
  protocol::Frame frame;
  double angle = -720.0;
  std::uint32_t flags = 0;
  const std::uint64_t before = g_allocations.load(std::memory_order_relaxed);
  for (auto _ : state) {
    angle = angle < 720.0 ? angle + 0.09 : -720.0;  // within ANGLE's range: no saturation path
    ++flags;
    roles.prepare(protocol::MessageSlot::kAngleOut, frame);
    const auto payload = frame.payload();
    if (compose) {
      protocol::ResolvedRoles::FrameWriter composer(roles, protocol::MessageSlot::kAngleOut, payload);
      encode_angle_out_values([&](protocol::Role role, double value) { composer.write(role, value); }, angle, flags);
      composer.finish();
    } else {
      encode_angle_out_values([&](protocol::Role role, double value) { roles.write(role, value, payload); }, angle,
                              flags);
    }
    sealer.seal(payload);
    benchmark::DoNotOptimize(frame.data.data());
    benchmark::ClobberMemory();
  }
  report_allocations(state, before);
}
BENCHMARK(BM_RolesEncodeAngleOut)->ArgName("composer")->Arg(0)->Arg(1);

// ---------------------------------------------------------------------------------------------
// Baseline: the same frame by hand. Decode (Intel little-endian fields of SENSOR_RAW), CRC check,
// 5-parameter correction, std::atan2, encode ANGLE_OUT (24-bit angle at bit 24, 16-bit rate at
// bit 48, flags at bits 12-18, counter at 8), CRC-8H2F by table.

constexpr std::array<std::uint8_t, 256> crc8h2f_table() {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned c = i;
    for (int b = 0; b < 8; ++b) c = (c & 0x80u) ? ((c << 1) ^ 0x2Fu) : (c << 1);
    t[i] = static_cast<std::uint8_t>(c);
  }
  return t;
}
constexpr auto kCrcTable = crc8h2f_table();

inline std::uint8_t crc8h2f(const std::uint8_t* d, std::size_t n, std::uint8_t data_id) {
  std::uint8_t c = 0xFF;
  for (std::size_t k = 0; k < n; ++k) c = kCrcTable[c ^ d[k]];
  c = kCrcTable[c ^ data_id];
  return static_cast<std::uint8_t>(c ^ 0xFF);
}

inline double round_even(double x) {
  const double t = (std::fabs(x) + 4503599627370496.0) - 4503599627370496.0;
  return std::copysign(t, x);
}

struct HandState {
  double ox, oy, inv_ax, inv_ay, sin_d, inv_cos_d;
  double last_deg = 0.0, turns = 0.0;
  std::uint8_t counter = 0;
  std::uint8_t data_id_in = 0, data_id_out = 0;
  std::uint64_t rejected = 0;
};

inline void hand_pipeline(const protocol::Frame& in, HandState& s, protocol::Frame& out) {
  const std::uint8_t* d = in.data.data();
  if (crc8h2f(d + 1, 7, s.data_id_in) != d[0]) ++s.rejected;
  const double x = static_cast<double>(static_cast<std::int16_t>(d[2] | (d[3] << 8)));
  const double y = static_cast<double>(static_cast<std::int16_t>(d[4] | (d[5] << 8)));
  const double temperature_c = static_cast<double>(static_cast<std::int16_t>(d[6] | (d[7] << 8))) * 0.01;
  benchmark::DoNotOptimize(temperature_c);
  const double x2 = (x - s.ox) * s.inv_ax, y2 = (y - s.oy) * s.inv_ay;
  const double x3 = (x2 + s.sin_d * y2) * s.inv_cos_d;
  double deg = std::atan2(y2, x3) * (180.0 / 3.14159265358979323846);
  const double step = deg - s.last_deg;
  if (step > 180.0) s.turns -= 360.0;
  if (step < -180.0) s.turns += 360.0;
  s.last_deg = deg;
  deg += s.turns;
  const auto a = static_cast<std::int64_t>(round_even(deg / 0.0005));
  out.id = 176;
  out.length = 8;
  out.timestamp_ns = in.timestamp_ns;
  std::uint8_t* o = out.data.data();
  s.counter = static_cast<std::uint8_t>((s.counter + 1) & 15u);
  o[1] = static_cast<std::uint8_t>(s.counter | (1u << 4) | (1u << 5));
  o[2] = 0;
  o[3] = static_cast<std::uint8_t>(a);
  o[4] = static_cast<std::uint8_t>(a >> 8);
  o[5] = static_cast<std::uint8_t>(a >> 16);
  o[6] = 0;
  o[7] = 0;
  o[0] = crc8h2f(o + 1, 7, s.data_id_out);
}

void BM_HandBaseline(benchmark::State& state) {
  const Input& in = input();
  HandState s{};
  const auto& p = in.params;
  s.ox = p.offset_x;
  s.oy = p.offset_y;
  s.inv_ax = 1.0 / p.amplitude_x;
  s.inv_ay = 1.0 / p.amplitude_y;
  const double dphi = (p.phase_y_deg - p.phase_x_deg) * (3.14159265358979323846 / 180.0);
  s.sin_d = std::sin(dphi);
  s.inv_cos_d = 1.0 / std::cos(dphi);
  s.data_id_in = in.sensor_data_id;
  s.data_id_out = 0x42;
  protocol::Frame out;
  LapCursor laps(in);
  const std::uint64_t before = g_allocations.load(std::memory_order_relaxed);
  for (auto _ : state) {
    const protocol::Frame frame = laps.next();
    hand_pipeline(frame, s, out);
    benchmark::DoNotOptimize(out.data.data());
    benchmark::ClobberMemory();
  }
  report_allocations(state, before);
  if (s.rejected != 0) state.SkipWithError("baseline CRC check rejected simulator frames");
}
BENCHMARK(BM_HandBaseline);

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.run_type == Run::RT_Aggregate && r.aggregate_name != "mean") continue;
      if (r.error_occurred) continue;
      std::string name = r.benchmark_name();
      if (auto p = name.find("_mean"); p != std::string::npos) name.resize(p);
      ns_[name] = r.GetAdjustedCPUTime();  // all in ns (default unit)
      if (auto it = r.counters.find("allocs_per_frame"); it != r.counters.end()) allocs_[name] = it->second.value;
    }
  }
  void print_ratios() const {
    auto base = ns_.find("BM_HandBaseline");
    if (base == ns_.end()) return;
    std::printf("\nratios (same run, CPU time per frame):\n");
    for (const auto& [name, ns] : ns_) {
      const auto a = allocs_.find(name);
      std::printf("  %-48s %8.1f ns  = %5.2fx BM_HandBaseline (%.1f ns)  allocations/frame %.6f\n", name.c_str(), ns,
                  ns / base->second, base->second, a == allocs_.end() ? -1.0 : a->second);
    }
    std::printf("target: Gateway::process <= 200 ns per frame, no allocation per frame\n");
  }

 private:
  std::map<std::string, double> ns_;
  std::map<std::string, double> allocs_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  (void)input();
  (void)store();
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
