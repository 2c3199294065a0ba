// Sensor-ECU simulator core: motion, temperature, forward model, ADC, faults, E2E sealing.
// No I/O after create(); no heap allocation in next().

#include "anglegw/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>

#include <fmt/format.h>

#include "anglegw/dbc/embedded.hpp"
#include "anglegw/dbc/parser.hpp"

namespace anglegw::sim {

namespace {

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kNsPerUs = 1000;
constexpr double kNsPerS = 1e9;

// Seconds to whole microseconds, in ns. Clamped to ±1e9 s (a hundred times the longest run, so no
// time the simulation reaches changes) because a config may say 1e300 and the sums and products
// of these times must stay inside int64.
std::int64_t to_ns_us(double seconds) {
  constexpr double kLimitS = 1e9;
  if (!(seconds > -kLimitS)) seconds = -kLimitS;
  if (!(seconds < kLimitS)) seconds = kLimitS;
  return static_cast<std::int64_t>(std::llround(seconds * 1e6)) * kNsPerUs;
}
double to_s(std::int64_t ns) { return static_cast<double>(ns) / kNsPerS; }

// Smooth 0 → 1 over u in [0, 1] (half cosine).
double smooth(double u) {
  if (u <= 0.0) return 0.0;
  if (u >= 1.0) return 1.0;
  return 0.5 - 0.5 * std::cos(calib::kPi * u);
}

// splitmix64: derives independent seeds for the generators from one seed.
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Uniform in [0, 1) from the top 53 bits (portable, unlike std::uniform_real_distribution).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
double uniform(std::mt19937_64& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

// Box-Muller: two independent standard normal values.
std::pair<double, double> normal_pair(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]
  const double u2 = uniform01(rng);
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * calib::kPi * u2;
  return {r * std::cos(a), r * std::sin(a)};
}

}  // namespace

std::string_view to_string(FaultKind kind) {
  switch (kind) {
    case FaultKind::kBadCrc: return "bad_crc";
    case FaultKind::kCounterGap: return "counter_gap";
    case FaultKind::kRepeated: return "repeated";
    case FaultKind::kDropped: return "dropped";
    case FaultKind::kStuck: return "stuck";
    case FaultKind::kSaturated: return "saturated";
    case FaultKind::kMagnetLoss: return "magnet_loss";
  }
  return "unknown";
}

std::optional<FaultKind> parse_fault_kind(std::string_view name) {
  for (std::size_t i = 0; i < kFaultKindCount; ++i) {
    const auto kind = static_cast<FaultKind>(i);
    if (to_string(kind) == name) return kind;
  }
  return std::nullopt;
}

std::uint64_t FaultCounts::total() const {
  std::uint64_t sum = 0;
  for (std::uint64_t n : by_kind) sum += n;
  return sum;
}

Result<dbc::Database, Error> load_simulator_dbc(const std::filesystem::path& path) {
  auto db = path.empty() ? dbc::parse_string(dbc::embedded_anglegw_dbc(), {}, dbc::kEmbeddedDbcName)
                         : dbc::load_file(path);
  if (!db) return unexpected(dbc::to_error(db.error()));
  return std::move(db).value();
}

// ---------------------------------------------------------------------------------------------

struct Simulator::Impl {
  SimulatorConfig config;
  config::Binding binding;
  const protocol::ResolvedRoles* roles = nullptr;  // sensor config.sensor of `binding`

  // One written message of the binding: its slot and E2E.
  struct MessagePlan {
    protocol::MessageSlot slot = protocol::MessageSlot::kSensorRaw;
    const protocol::BoundMessage* bound = nullptr;
    E2eBinding e2e;
  };
  MessagePlan sensor;
  MessagePlan reference;

  std::mt19937_64 noise_rng;
  std::mt19937_64 motion_rng;

  std::int64_t end_ns = 0;
  std::int64_t ref_cycle_ns = 0;
  std::int64_t ref_latency_ns = 0;
  // Stepping bench, in ns.
  std::int64_t bench_period_ns = 0;
  std::int64_t bench_dwell_ns = 0;
  std::int64_t bench_settle_ns = 0;
  double bench_step_deg = 0.0;

  // Sensor stream.
  std::uint64_t slot = 0;
  std::int64_t next_sensor_ns = 0;
  std::uint8_t sensor_counter = 0;
  std::int16_t last_x = 0;
  std::int16_t last_y = 0;
  bool have_last = false;
  bool pending_repeat = false;
  SimFrame repeat_frame;

  // Reference stream.
  std::int64_t next_ref_cyclic_ns = kNever;
  std::int64_t next_ref_event_ns = kNever;
  bool ref_last_in_position = false;
  bool ref_sent_any = false;
  std::uint8_t ref_counter = 0;

  // Random steering state.
  struct Manoeuvre {
    std::int64_t start_ns = 0;
    std::int64_t move_end_ns = 0;
    std::int64_t hold_end_ns = -1;
    double from_deg = 0.0;
    double to_deg = 0.0;
  } manoeuvre;

  struct FaultState {
    FaultSpec spec;
    std::int64_t next_ns = kNever;
    std::uint32_t remaining_occurrences = 0;  // after the current one; UINT32_MAX: unbounded
    std::uint32_t active_frames = 0;
  };
  std::vector<FaultState> faults;

  FaultCounts counts;
  SimulatorSummary summary;

  std::int64_t slot_time_ns(std::uint64_t k) const {
    return static_cast<std::int64_t>(std::llround(static_cast<double>(k) * 1e6 / config.rate_hz)) * kNsPerUs;
  }

  // --- motion ---------------------------------------------------------------------------------
  double bench_angle(std::int64_t t) const {
    const BenchConfig& b = config.bench;
    if (t < 0) t = 0;
    if (b.mode == BenchMode::kContinuous) return b.start_deg + b.speed_deg_s * to_s(t);
    const std::int64_t k = t / bench_period_ns;
    const std::int64_t u = t - k * bench_period_ns;
    double position = static_cast<double>(k);
    if (u >= bench_dwell_ns)
      position += smooth(static_cast<double>(u - bench_dwell_ns) / static_cast<double>(bench_period_ns - bench_dwell_ns));
    return b.start_deg + position * bench_step_deg;
  }

  bool bench_in_position(std::int64_t t) const {
    if (config.bench.mode != BenchMode::kStepping) return false;
    const std::int64_t u = t % bench_period_ns;
    return u >= bench_settle_ns && u < bench_dwell_ns;
  }

  // The first time after `after` at which REF_IN_POSITION may change.
  std::int64_t next_bench_transition(std::int64_t after) const {
    if (config.bench.mode != BenchMode::kStepping) return kNever;
    const std::int64_t k = after / bench_period_ns;
    std::int64_t best = kNever;
    for (std::int64_t j = k; j <= k + 1; ++j) {
      for (std::int64_t c : {j * bench_period_ns + bench_settle_ns, j * bench_period_ns + bench_dwell_ns})
        if (c > after && c < best) best = c;
    }
    return best;
  }

  double random_angle(std::int64_t t) {
    const MotionConfig& m = config.motion;
    while (t >= manoeuvre.hold_end_ns) {
      const double from = manoeuvre.hold_end_ns < 0 ? m.start_deg : manoeuvre.to_deg;
      const std::int64_t start = manoeuvre.hold_end_ns < 0 ? 0 : manoeuvre.hold_end_ns;
      const double target = m.start_deg + uniform(motion_rng, -m.random_range_deg, m.random_range_deg);
      const double rate = uniform(motion_rng, m.random_rate_min_deg_s, m.random_rate_max_deg_s);
      const double hold = uniform(motion_rng, 0.0, m.random_hold_max_s);
      const double move = std::max(std::fabs(target - from) / rate, 0.01);
      manoeuvre.start_ns = start;
      manoeuvre.from_deg = from;
      manoeuvre.to_deg = target;
      manoeuvre.move_end_ns = start + to_ns_us(move);
      manoeuvre.hold_end_ns = manoeuvre.move_end_ns + std::max<std::int64_t>(to_ns_us(hold), kNsPerUs);
    }
    if (t >= manoeuvre.move_end_ns) return manoeuvre.to_deg;
    const double u = static_cast<double>(t - manoeuvre.start_ns) /
                     static_cast<double>(manoeuvre.move_end_ns - manoeuvre.start_ns);
    return manoeuvre.from_deg + (manoeuvre.to_deg - manoeuvre.from_deg) * smooth(u);
  }

  double angle(std::int64_t t) {
    if (config.bench.mode != BenchMode::kNone) return bench_angle(t);
    const MotionConfig& m = config.motion;
    const double ts = to_s(t);
    switch (m.kind) {
      case MotionKind::kStandstill: return m.start_deg;
      case MotionKind::kConstantSpeed: return m.start_deg + m.speed_deg_s * ts;
      case MotionKind::kSineSweep:
        return m.start_deg + m.sweep_turns * 360.0 * std::sin(2.0 * calib::kPi * ts / m.sweep_period_s);
      case MotionKind::kSteps: {
        const std::int64_t dwell_ns = std::max<std::int64_t>(to_ns_us(m.step_dwell_s), kNsPerUs);
        const std::int64_t transition_ns = to_ns_us(m.step_transition_s);
        const std::int64_t step_ns = dwell_ns + transition_ns;
        const std::int64_t j = t / step_ns;
        const std::int64_t u = t - j * step_ns;
        auto level = [&](std::int64_t i) {
          const std::int64_t cycle = 2 * static_cast<std::int64_t>(m.step_count);
          const std::int64_t r = i % cycle;
          return static_cast<double>(r <= m.step_count ? r : cycle - r);
        };
        double l = level(j);
        if (u >= dwell_ns) {
          const double s = transition_ns > 0 ? smooth(static_cast<double>(u - dwell_ns) / static_cast<double>(transition_ns)) : 1.0;
          l += (level(j + 1) - l) * s;
        }
        return m.start_deg + m.step_deg * l;
      }
      case MotionKind::kRandom: return random_angle(t);
    }
    return m.start_deg;
  }

  // --- temperature and drift ------------------------------------------------------------------
  double temperature(std::int64_t t) const {
    const TemperatureConfig& c = config.temperature;
    const double ts = to_s(t);
    switch (c.kind) {
      case TemperatureKind::kConstant: return c.constant_c;
      case TemperatureKind::kRamp: {
        if (ts <= c.ramp_start_s) return c.ramp_from_c;
        if (c.ramp_duration_s <= 0.0 || ts >= c.ramp_start_s + c.ramp_duration_s) return c.ramp_to_c;
        return c.ramp_from_c + (c.ramp_to_c - c.ramp_from_c) * (ts - c.ramp_start_s) / c.ramp_duration_s;
      }
      case TemperatureKind::kPlateaus: {
        const std::vector<double>& p = c.plateaus_c;
        const double seg = c.plateau_hold_s + c.plateau_transition_s;
        const auto i = static_cast<std::size_t>(std::floor(ts / seg));
        if (i + 1 >= p.size()) return p.back();
        const double u = ts - static_cast<double>(i) * seg;
        if (u < c.plateau_hold_s || c.plateau_transition_s <= 0.0) return p[i];
        return p[i] + (p[i + 1] - p[i]) * (u - c.plateau_hold_s) / c.plateau_transition_s;
      }
    }
    return c.constant_c;
  }

  calib::SensorParams params(double temperature_c) const {
    const DriftConfig& d = config.drift;
    const double dt = temperature_c - d.reference_c;
    calib::SensorParams p = config.sensor_model.params;
    p.offset_x += d.offset_x_per_c * dt;
    p.offset_y += d.offset_y_per_c * dt;
    p.amplitude_x *= 1.0 + d.amplitude_x_rel_per_c * dt;
    p.amplitude_y *= 1.0 + d.amplitude_y_rel_per_c * dt;
    p.phase_x_deg += d.phase_x_deg_per_c * dt;
    p.phase_y_deg += d.phase_y_deg_per_c * dt;
    if (d.harmonics_rel_per_c != 0.0) {
      const double k = 1.0 + d.harmonics_rel_per_c * dt;
      for (calib::HarmonicTerm& h : p.harmonics) {
        h.x_cos *= k;
        h.x_sin *= k;
        h.y_cos *= k;
        h.y_sin *= k;
      }
    }
    return p;
  }

  // --- ADC ------------------------------------------------------------------------------------
  std::int32_t adc_max() const { return (1 << (config.sensor_model.adc_bits - 1)) - 1; }
  std::int32_t adc_min() const { return -(1 << (config.sensor_model.adc_bits - 1)); }

  std::int16_t adc(double v) const {
    const double sat = config.sensor_model.saturation;
    if (sat > 0.0) v = std::clamp(v, -sat, sat);
    const double lo = adc_min();
    const double hi = adc_max();
    if (!(v >= lo)) v = lo;  // also NaN
    if (v > hi) v = hi;
    return static_cast<std::int16_t>(std::lround(v));
  }

  // --- frames ---------------------------------------------------------------------------------
  // Id, format, length and the start-value payload of the plan's message.
  void start_frame(const MessagePlan& plan, SimFrame& out, std::int64_t t) const {
    out.frame = protocol::Frame{};
    (void)roles->prepare(plan.slot, out.frame);
    out.frame.timestamp_ns = config.epoch_ns + t;
    out.time_ns = t;
    out.faulty = false;
    out.fault = FaultKind::kBadCrc;
  }

  void write(protocol::Role role, double value, SimFrame& out) const {
    (void)roles->write(role, value, out.frame.payload());
  }
  [[nodiscard]] double read(protocol::Role role, const SimFrame& out, double otherwise) const {
    double value = otherwise;
    return roles->read(role, out.frame.payload(), value) ? value : otherwise;
  }
  // Counter and checksum, by the message's E2E configuration.
  static void seal(const MessagePlan& plan, SimFrame& out, std::uint8_t counter) {
    protocol::seal(plan.e2e.config, out.frame.payload(), counter);
  }
  [[nodiscard]] std::uint8_t next_counter(const MessagePlan& plan, std::uint8_t counter, std::uint32_t step) const {
    const unsigned modulus = plan.e2e.config.counter_modulus();
    return modulus == 0 ? 0 : static_cast<std::uint8_t>((counter + step) % modulus);
  }
  // A checksum that no receiver accepts: the field's bits flipped by 0xA5 (within its width).
  static void corrupt_checksum(const MessagePlan& plan, SimFrame& out) {
    const protocol::ByteField& field = plan.e2e.config.checksum;
    const auto flip = static_cast<std::uint8_t>(0xA5u & ((1u << field.width) - 1u));
    field.write(out.frame.payload(), static_cast<std::uint8_t>(field.read(out.frame.payload()) ^ flip));
  }

  void count(FaultKind kind, SimFrame& out, std::uint64_t n = 1) {
    counts.by_kind[static_cast<std::size_t>(kind)] += n;
    out.faulty = true;
    out.fault = kind;
  }

  // Faults active for the slot at time t (and advances their schedules).
  std::uint32_t active_faults(std::int64_t t, std::uint32_t& gap) {
    std::uint32_t mask = 0;
    gap = 0;
    for (FaultState& f : faults) {
      if (f.active_frames == 0 && t >= f.next_ns) {
        f.active_frames = f.spec.kind == FaultKind::kCounterGap ? 1 : f.spec.count;
        if (f.remaining_occurrences > 0 && f.spec.every_s > 0.0) {
          if (f.remaining_occurrences != std::numeric_limits<std::uint32_t>::max()) --f.remaining_occurrences;
          f.next_ns += to_ns_us(f.spec.every_s);
          if (f.next_ns <= t) f.next_ns = t + 1;  // never twice in one slot
        } else {
          f.next_ns = kNever;
        }
      }
      if (f.active_frames > 0) {
        --f.active_frames;
        mask |= 1u << static_cast<unsigned>(f.spec.kind);
        if (f.spec.kind == FaultKind::kCounterGap) gap += f.spec.count;
      }
    }
    return mask;
  }

  // Builds the sensor frame of the current slot; false if it was dropped.
  bool make_sensor(SimFrame& out) {
    const std::int64_t t = next_sensor_ns;
    ++slot;
    next_sensor_ns = slot_time_ns(slot);

    start_frame(sensor, out, t);
    out.kind = SimFrameKind::kSensor;
    out.angle_deg = angle(t);
    const double temp = temperature(t);
    const calib::SensorParams p = params(temp);
    const double theta = out.angle_deg * calib::kRadPerDeg;
    calib::XY xy = calib::simulate_xy(p, theta);
    const auto [nx, ny] = normal_pair(noise_rng);  // drawn for every slot: streams stay aligned
    const double sigma = config.sensor_model.noise_sigma;

    std::uint32_t gap = 0;
    const std::uint32_t mask = active_faults(t, gap);
    auto has = [&](FaultKind k) { return (mask & (1u << static_cast<unsigned>(k))) != 0; };

    std::uint8_t status = kStatusOk;
    if (has(FaultKind::kMagnetLoss)) {
      xy.x = p.offset_x + 0.02 * (xy.x - p.offset_x);
      xy.y = p.offset_y + 0.02 * (xy.y - p.offset_y);
      status = kStatusMagnetLoss;
    }
    std::int16_t x = adc(xy.x + sigma * nx);
    std::int16_t y = adc(xy.y + sigma * ny);
    if (has(FaultKind::kSaturated)) {
      const double sat = config.sensor_model.saturation;
      x = y = sat > 0.0 ? adc(sat) : static_cast<std::int16_t>(adc_max());
      status = kStatusAdcSaturated;
    }
    if (has(FaultKind::kStuck) && have_last) {
      x = last_x;
      y = last_y;
    }
    last_x = x;
    last_y = y;
    have_last = true;

    if (gap > 0) sensor_counter = next_counter(sensor, sensor_counter, gap);
    out.counter = sensor_counter;
    sensor_counter = next_counter(sensor, sensor_counter, 1);

    write(protocol::Role::kRawX, x, out);
    write(protocol::Role::kRawY, y, out);
    write(protocol::Role::kSensorStatus, status, out);
    write(protocol::Role::kTemperature, temp, out);
    seal(sensor, out, out.counter);

    out.x_raw = x;
    out.y_raw = y;
    out.status = status;
    out.temperature_c = read(protocol::Role::kTemperature, out, temp);
    out.ref_angle_deg = 0.0;
    out.in_position = false;

    // Count in a fixed order; `fault` names the last one applied.
    if (has(FaultKind::kMagnetLoss)) count(FaultKind::kMagnetLoss, out);
    if (has(FaultKind::kSaturated)) count(FaultKind::kSaturated, out);
    if (has(FaultKind::kStuck)) count(FaultKind::kStuck, out);
    if (gap > 0) {
      count(FaultKind::kCounterGap, out);
      counts.counter_values_skipped += gap;
    }
    if (has(FaultKind::kBadCrc)) {
      corrupt_checksum(sensor, out);
      count(FaultKind::kBadCrc, out);
    }
    if (has(FaultKind::kDropped)) {
      count(FaultKind::kDropped, out);
      return false;
    }
    if (has(FaultKind::kRepeated)) {
      const bool was_faulty = out.faulty;
      const FaultKind was_fault = out.fault;
      count(FaultKind::kRepeated, out);
      out.faulty = was_faulty;  // the original is sound; the copy is the fault
      out.fault = was_fault;
      repeat_frame = out;
      repeat_frame.faulty = true;
      const std::int64_t half = (next_sensor_ns - t) / 2 / kNsPerUs * kNsPerUs;
      repeat_frame.time_ns = t + std::max<std::int64_t>(half, kNsPerUs);
      repeat_frame.frame.timestamp_ns = config.epoch_ns + repeat_frame.time_ns;
      repeat_frame.angle_deg = angle(repeat_frame.time_ns);
      repeat_frame.fault = FaultKind::kRepeated;
      pending_repeat = repeat_frame.time_ns < end_ns;
    }
    return true;
  }

  void make_reference(SimFrame& out, std::int64_t t) {
    start_frame(reference, out, t);
    out.kind = SimFrameKind::kReference;
    out.angle_deg = angle(t);
    const double reported = (ref_latency_ns > 0 ? angle(t - ref_latency_ns) : out.angle_deg) + config.bench.ref_offset_deg;
    double wrapped = std::fmod(reported, 360.0);
    if (wrapped < 0.0) wrapped += 360.0;
    const bool in_position = bench_in_position(t);

    out.counter = ref_counter;
    ref_counter = next_counter(reference, ref_counter, 1);
    // An angle that rounds to 360° at the signal's resolution is sent as 0°, not clamped below 360°.
    const protocol::WriteStatus status = roles->write(protocol::Role::kReferenceAngle, wrapped, out.frame.payload());
    if (status == protocol::WriteStatus::kSaturated || read(protocol::Role::kReferenceAngle, out, 0.0) >= 360.0)
      write(protocol::Role::kReferenceAngle, 0.0, out);
    write(protocol::Role::kReferenceInPosition, in_position ? 1.0 : 0.0, out);
    seal(reference, out, out.counter);
    out.ref_angle_deg = read(protocol::Role::kReferenceAngle, out, 0.0);
    out.in_position = in_position;
    out.x_raw = out.y_raw = 0;
    out.status = 0;
    out.temperature_c = temperature(t);
    ref_last_in_position = in_position;
    ref_sent_any = true;
  }

  bool next(SimFrame& out) {
    for (;;) {
      const std::int64_t repeat_ns = pending_repeat ? repeat_frame.time_ns : kNever;
      const std::int64_t sensor_ns = next_sensor_ns < end_ns ? next_sensor_ns : kNever;
      const std::int64_t cyclic_ns = next_ref_cyclic_ns < end_ns ? next_ref_cyclic_ns : kNever;
      const std::int64_t event_ns = next_ref_event_ns < end_ns ? next_ref_event_ns : kNever;
      const std::int64_t t = std::min({repeat_ns, sensor_ns, cyclic_ns, event_ns});
      if (t == kNever) return false;

      if (t == repeat_ns) {
        out = repeat_frame;
        pending_repeat = false;
      } else if (t == sensor_ns) {
        if (!make_sensor(out)) continue;
      } else if (t == cyclic_ns) {
        make_reference(out, t);
        next_ref_cyclic_ns += ref_cycle_ns;
        if (next_ref_event_ns == t) next_ref_event_ns = next_bench_transition(t);
      } else {
        // A change of REF_IN_POSITION between cyclic frames: sent at once, unless nothing changed
        // or it is a departure and the encoder sends none.
        const bool in_position = bench_in_position(t);
        const bool changed = !ref_sent_any || in_position != ref_last_in_position;
        next_ref_event_ns = next_bench_transition(t);
        if (!changed || (!in_position && !config.bench.ref_departure_frame)) continue;
        make_reference(out, t);
      }
      ++summary.frames;
      if (out.kind == SimFrameKind::kSensor)
        ++summary.sensor_frames;
      else
        ++summary.reference_frames;
      summary.end_time_ns = out.time_ns;
      return true;
    }
  }
};

namespace {

// The first value out of its range, named (a usage error: the values come from flags or a file
// whose syntax was already checked).
Result<void, Error> check_config(const SimulatorConfig& c) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!positive(c.rate_hz) || c.rate_hz > 100'000.0) return unexpected(Error::usage("rate_hz must be in (0, 100000]"));
  if (!finite(c.duration_s) || c.duration_s < 0.0 || c.duration_s > 1e7) return unexpected(Error::usage("duration_s must be in [0, 1e7]"));
  if (c.sensor != 1 && c.sensor != 2) return unexpected(Error::usage("sensor must be 1 or 2"));
  if (c.epoch_ns < 0 || c.epoch_ns > kMaxEpochNs) return unexpected(Error::usage("the epoch must lie in [0, 4e9] seconds (1970 to 2096)"));
  const SensorModelConfig& s = c.sensor_model;
  if (s.adc_bits < 2 || s.adc_bits > 16) return unexpected(Error::usage("adc_bits must be in 2..16"));
  if (!finite(s.noise_sigma) || s.noise_sigma < 0.0) return unexpected(Error::usage("noise_sigma must be >= 0"));
  if (!finite(s.saturation) || s.saturation < 0.0) return unexpected(Error::usage("saturation must be >= 0"));
  if (calib::validate(s.params) != calib::CalibStatus::kOk)
    return unexpected(Error::usage("sensor parameters invalid (amplitudes > 0, |phase| <= 360, |phase_y - phase_x| < 90)"));
  for (int h = 6; h <= calib::kMaxHarmonicOrder; ++h) {
    const calib::HarmonicTerm& t = s.params.harmonics[static_cast<std::size_t>(h)];
    if (t.x_cos != 0.0 || t.x_sin != 0.0 || t.y_cos != 0.0 || t.y_sin != 0.0)
      return unexpected(Error::usage("harmonics: orders 2 to 5 only"));
  }
  const MotionConfig& m = c.motion;
  if (!finite(m.start_deg) || !finite(m.speed_deg_s)) return unexpected(Error::usage("motion: start_deg and speed_deg_s must be finite"));
  if (m.kind == MotionKind::kSineSweep && (!positive(m.sweep_period_s) || !finite(m.sweep_turns)))
    return unexpected(Error::usage("motion: sweep_period_s must be > 0"));
  if (m.kind == MotionKind::kSteps &&
      (m.step_count < 1 || !positive(m.step_dwell_s) || !finite(m.step_transition_s) || m.step_transition_s < 0.0 ||
       !finite(m.step_deg)))
    return unexpected(Error::usage("motion: steps need step_count >= 1, step_dwell_s > 0, step_transition_s >= 0"));
  if (m.kind == MotionKind::kRandom &&
      (!positive(m.random_rate_min_deg_s) || m.random_rate_max_deg_s < m.random_rate_min_deg_s ||
       !finite(m.random_rate_max_deg_s) || !finite(m.random_range_deg) || m.random_range_deg < 0.0 ||
       !finite(m.random_hold_max_s) || m.random_hold_max_s < 0.0))
    return unexpected(Error::usage("motion: random needs 0 < random_rate_min_deg_s <= random_rate_max_deg_s, range and hold >= 0"));
  const BenchConfig& b = c.bench;
  if (b.mode != BenchMode::kNone) {
    if (!positive(b.ref_cycle_s)) return unexpected(Error::usage("bench: ref_cycle_s must be > 0"));
    if (!finite(b.ref_latency_s) || b.ref_latency_s < 0.0) return unexpected(Error::usage("bench: ref_latency_s must be >= 0"));
    if (!finite(b.start_deg) || !finite(b.ref_offset_deg)) return unexpected(Error::usage("bench: start_deg and ref_offset_deg must be finite"));
  }
  if (b.mode == BenchMode::kStepping) {
    if (b.positions < 1 || b.positions > 1'000'000) return unexpected(Error::usage("bench: positions must be in 1..1000000"));
    if (!positive(b.dwell_s) || !finite(b.move_s) || b.move_s < 0.0) return unexpected(Error::usage("bench: dwell_s > 0, move_s >= 0"));
    if (!finite(b.settle_s) || b.settle_s < 0.0 || b.settle_s >= b.dwell_s) return unexpected(Error::usage("bench: 0 <= settle_s < dwell_s"));
  }
  if (b.mode == BenchMode::kContinuous && !finite(b.speed_deg_s)) return unexpected(Error::usage("bench: speed_deg_s must be finite"));
  const TemperatureConfig& t = c.temperature;
  if (!finite(t.constant_c) || !finite(t.ramp_from_c) || !finite(t.ramp_to_c) || !finite(t.ramp_start_s) ||
      !finite(t.ramp_duration_s) || t.ramp_duration_s < 0.0)
    return unexpected(Error::usage("temperature: values must be finite, ramp_duration_s >= 0"));
  if (t.kind == TemperatureKind::kPlateaus &&
      (t.plateaus_c.empty() || !positive(t.plateau_hold_s) || !finite(t.plateau_transition_s) ||
       t.plateau_transition_s < 0.0))
    return unexpected(Error::usage("temperature: plateaus need at least one value, plateau_hold_s > 0, plateau_transition_s >= 0"));
  for (const FaultSpec& f : c.faults) {
    if (!finite(f.at_s) || f.at_s < 0.0 || !finite(f.every_s) || f.every_s < 0.0)
      return unexpected(Error::usage(fmt::format("fault {}: at_s and every_s must be >= 0", to_string(f.kind))));
    if (f.count == 0) return unexpected(Error::usage(fmt::format("fault {}: count must be >= 1", to_string(f.kind))));
    if (f.kind == FaultKind::kCounterGap && f.count > 15)
      return unexpected(Error::usage("fault counter_gap: count (values skipped) must be 1..15"));
  }
  return {};
}

// The written message of `slot` and the roles the simulator needs in it.
Result<void, Error> bind_plan(const protocol::ResolvedRoles& roles, protocol::MessageSlot slot,
                              std::initializer_list<protocol::Role> required, Simulator::Impl::MessagePlan& plan) {
  plan.slot = slot;
  plan.bound = roles.message(slot);
  if (plan.bound == nullptr) return unexpected(Error::bad_data(fmt::format("the binding has no {} message", protocol::to_string(slot))));
  const std::string& name = plan.bound->message->name;
  if (plan.bound->length == 0 || plan.bound->length > protocol::kMaxFdLength)
    return unexpected(Error::bad_data(fmt::format("{}: unsupported length {}", name, plan.bound->length)));
  for (protocol::Role role : required) {
    if (!roles.bound(role)) return unexpected(Error::bad_data(fmt::format("{}: role {} is not bound", name, protocol::to_string(role))));
  }
  plan.e2e.config = plan.bound->e2e;
  plan.e2e.crc_byte = plan.bound->e2e.checksum.byte;
  plan.e2e.data_id = plan.bound->e2e.data_id;
  plan.e2e.length = plan.bound->length;
  return {};
}

// Faults that need an E2E field the message does not have.
Result<void, Error> check_faults(const SimulatorConfig& c, const Simulator::Impl::MessagePlan& sensor) {
  for (const FaultSpec& f : c.faults) {
    if (f.kind == FaultKind::kBadCrc && !sensor.e2e.config.checksum.present())
      return unexpected(Error::usage(fmt::format("fault bad_crc: {} has no checksum", sensor.bound->message->name)));
    if (f.kind == FaultKind::kCounterGap && !sensor.e2e.config.counter.present())
      return unexpected(Error::usage(fmt::format("fault counter_gap: {} has no counter", sensor.bound->message->name)));
  }
  return {};
}

}  // namespace

Result<void, Error> validate(const SimulatorConfig& config) { return check_config(config); }

Result<Simulator, Error> Simulator::create(const SimulatorConfig& config, dbc::Database db) {
  auto binding = config::bind_default(dbc::adopt_dbc(std::move(db), "dbc"), config.sensor);
  if (!binding) return unexpected(binding.error());
  return create(config, std::move(binding.value()));
}

Result<Simulator, Error> Simulator::create(const SimulatorConfig& config, config::Binding binding) {
  if (auto valid = validate(config); !valid) return unexpected(valid.error());
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->config.epoch_ns = config.epoch_ns / kNsPerUs * kNsPerUs;
  impl->binding = std::move(binding);
  impl->roles = impl->binding.roles(config.sensor);
  if (impl->roles == nullptr) {
    return unexpected(Error::usage(fmt::format("the gateway configuration binds no sensor {}", config.sensor)));
  }
  using protocol::Role;
  if (auto bound = bind_plan(*impl->roles, protocol::MessageSlot::kSensorRaw, {Role::kRawX, Role::kRawY}, impl->sensor);
      !bound)
    return unexpected(bound.error());
  if (config.bench.mode != BenchMode::kNone) {
    if (auto bound = bind_plan(*impl->roles, protocol::MessageSlot::kReference, {Role::kReferenceAngle}, impl->reference);
        !bound)
      return unexpected(bound.error());
  }
  if (auto applicable = check_faults(config, impl->sensor); !applicable) return unexpected(applicable.error());

  const std::uint64_t seed = config.seed;
  impl->noise_rng.seed(splitmix64(seed ^ 0x6E6F697365ull));    // "noise"
  impl->motion_rng.seed(splitmix64(seed ^ 0x6D6F74696F6Eull));  // "motion"

  impl->end_ns = to_ns_us(config.duration_s);
  impl->next_sensor_ns = 0;
  const BenchConfig& b = config.bench;
  if (b.mode != BenchMode::kNone) {
    impl->ref_cycle_ns = std::max<std::int64_t>(to_ns_us(b.ref_cycle_s), kNsPerUs);
    impl->ref_latency_ns = to_ns_us(b.ref_latency_s);
    impl->next_ref_cyclic_ns = 0;
  }
  if (b.mode == BenchMode::kStepping) {
    impl->bench_dwell_ns = std::max<std::int64_t>(to_ns_us(b.dwell_s), kNsPerUs);
    impl->bench_period_ns = impl->bench_dwell_ns + to_ns_us(b.move_s);
    impl->bench_settle_ns = std::min(to_ns_us(b.settle_s), impl->bench_dwell_ns - kNsPerUs);
    impl->bench_step_deg = 360.0 / static_cast<double>(b.positions);
    impl->next_ref_event_ns = impl->next_bench_transition(0);
  }
  for (const FaultSpec& f : config.faults) {
    Impl::FaultState s;
    s.spec = f;
    s.next_ns = to_ns_us(f.at_s);
    if (f.every_s > 0.0)
      s.remaining_occurrences = f.occurrences == 0 ? std::numeric_limits<std::uint32_t>::max() : f.occurrences - 1;
    impl->faults.push_back(s);
  }
  return Simulator(std::move(impl));
}

Simulator::Simulator(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Simulator::Simulator(Simulator&&) noexcept = default;
Simulator& Simulator::operator=(Simulator&&) noexcept = default;
Simulator::~Simulator() = default;

bool Simulator::next(SimFrame& out) { return impl_->next(out); }
double Simulator::angle_at(std::int64_t time_ns) { return impl_->angle(time_ns); }
double Simulator::temperature_at(std::int64_t time_ns) const { return impl_->temperature(time_ns); }
calib::SensorParams Simulator::params_at(double temperature_c) const { return impl_->params(temperature_c); }
const SimulatorConfig& Simulator::config() const { return impl_->config; }
const FaultCounts& Simulator::fault_counts() const { return impl_->counts; }
SimulatorSummary Simulator::summary() const {
  SimulatorSummary s = impl_->summary;
  s.faults = impl_->counts;
  return s;
}
std::int64_t Simulator::period_ns() const { return impl_->slot_time_ns(1); }
std::string_view Simulator::sensor_message() const { return impl_->sensor.bound->message->name; }
std::string_view Simulator::reference_message() const {
  if (impl_->reference.bound != nullptr) return impl_->reference.bound->message->name;
  const protocol::BoundMessage* bound = impl_->roles->message(protocol::MessageSlot::kReference);
  return bound != nullptr ? std::string_view(bound->message->name) : std::string_view("-");
}
const E2eBinding& Simulator::sensor_e2e() const { return impl_->sensor.e2e; }
const E2eBinding& Simulator::reference_e2e() const { return impl_->reference.e2e; }

}  // namespace anglegw::sim
