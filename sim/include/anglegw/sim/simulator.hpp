#pragma once
// Sensor-ECU simulator: a Hall-effect angle sensor (and, on demand, the reference encoder of an
// EOL bench) in software. The core is a generator with no I/O: Simulator::next() yields the
// frames in timestamp order, each with the truth it was made from, so tests, the gateway's tests
// and `anglegw simulate` drive the same code. The CLI wires it to a SocketCAN transport (real
// time) or a candump log writer (as fast as it can).
//
//   auto db = anglegw::sim::load_simulator_dbc("");                 // the embedded anglegw.dbc
//   anglegw::sim::SimulatorConfig config;                            // defaults: 1 kHz, 10 s, sensor 1
//   config.motion.kind = anglegw::sim::MotionKind::kSineSweep;
//   auto sim = anglegw::sim::Simulator::create(config, std::move(db.value()));
//   anglegw::sim::SimFrame f;
//   while (sim->next(f)) send(f.frame);                              // f.angle_deg: the truth
//   sim->fault_counts();                                             // what was injected
//
// Frames are written through the same signal binding the gateway reads (config/binding.hpp):
// create(config, database) binds the shipped layout of `config.sensor` on that database;
// create(config, binding) takes a binding built from a gateway configuration, so the simulator
// speaks whatever layout (ids, signals, E2E) the gateway is configured for.
//
// Signals: x, y from calib::simulate_xy (x = Ax·cos(θ + φx) + Ox + harmonics, y = Ay·sin(θ + φy)
// + Oy + harmonics, Δφ = φy − φx) with the parameters drifted to the current temperature, plus
// white Gaussian noise, clipped at the saturation level, rounded to integer ADC counts and clamped
// to the ADC range. Times are integer nanoseconds, always whole microseconds (the resolution of
// candump logs), so live and replayed runs see the same timestamps. Random numbers: one
// std::mt19937_64 per purpose (noise, motion) seeded from `seed`, with the project's own uniform
// and Box-Muller normal transforms (portable across standard libraries).

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/calib/model.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/binding.hpp"
#include "anglegw/dbc/database.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::sim {

// ---------------------------------------------------------------------------------------------
// Configuration

enum class MotionKind : std::uint8_t {
  kStandstill,     // θ = start_deg
  kConstantSpeed,  // θ = start_deg + speed_deg_s·t
  kSineSweep,      // θ = start_deg + sweep_turns·360°·sin(2πt / sweep_period_s): lock to lock
  kSteps,          // staircase: step_count steps of step_deg up, then down again, repeated
  kRandom,         // random steering manoeuvres: smooth moves to random targets, random holds
};

struct MotionConfig {
  MotionKind kind = MotionKind::kConstantSpeed;
  double start_deg = 0.0;
  double speed_deg_s = 90.0;      // kConstantSpeed
  double sweep_turns = 1.5;       // kSineSweep: amplitude in turns (±N turns)
  double sweep_period_s = 8.0;    // kSineSweep
  double step_deg = 30.0;         // kSteps
  double step_dwell_s = 0.5;      // kSteps: time at rest on each step
  double step_transition_s = 0.05;  // kSteps: smooth transition time (0: an instantaneous jump)
  int step_count = 6;             // kSteps: steps up before turning back
  double random_range_deg = 540.0;      // kRandom: targets uniform in start ± range
  double random_rate_min_deg_s = 30.0;  // kRandom: mean speed of a manoeuvre, uniform in [min, max]
  double random_rate_max_deg_s = 360.0;
  double random_hold_max_s = 1.0;       // kRandom: hold uniform in [0, max] after each manoeuvre
};

// EOL bench: when active it replaces the motion profile and adds REF_ANGLE frames.
enum class BenchMode : std::uint8_t {
  kNone,        // no reference encoder, no REF_ANGLE frames
  kStepping,    // N equally spaced positions per turn, dwell at each (REF_IN_POSITION = 1 at rest)
  kContinuous,  // the table turns at speed_deg_s (REF_IN_POSITION = 0)
};

struct BenchConfig {
  BenchMode mode = BenchMode::kNone;
  int positions = 36;          // kStepping: positions per turn (360°/positions apart), stepping on
                               // in the same direction turn after turn
  double dwell_s = 0.2;        // kStepping: time at rest at each position (including settle_s)
  double move_s = 0.05;        // kStepping: smooth move to the next position
  double settle_s = 0.0;       // kStepping: REF_IN_POSITION becomes 1 this long after arrival
  double speed_deg_s = 36.0;   // kContinuous
  double start_deg = 0.0;      // angle at t = 0
  double ref_cycle_s = 0.010;  // REF_ANGLE period (also sent at once whenever REF_IN_POSITION changes)
  // Also a frame at once when the table starts moving (REF_IN_POSITION 1 -> 0). A real encoder
  // often sends only cyclically and on arrival: false reproduces it (the next cyclic frame is the
  // first to say the table moves).
  bool ref_departure_frame = true;
  double ref_latency_s = 0.0;  // REF_ANGLE reports the angle this long before its timestamp
  double ref_offset_deg = 0.0; // REF_ANGLE = wrap360(θ + ref_offset_deg)
};

enum class TemperatureKind : std::uint8_t {
  kConstant,  // constant_c
  kRamp,      // ramp_from_c until ramp_start_s, linear to ramp_to_c over ramp_duration_s, then held
  kPlateaus,  // plateaus_c[0] for plateau_hold_s, linear over plateau_transition_s to the next, ...
};

struct TemperatureConfig {
  TemperatureKind kind = TemperatureKind::kConstant;
  double constant_c = 25.0;
  double ramp_from_c = 25.0;
  double ramp_to_c = 85.0;
  double ramp_start_s = 0.0;
  double ramp_duration_s = 10.0;
  std::vector<double> plateaus_c{-20.0, 25.0, 85.0};
  double plateau_hold_s = 5.0;
  double plateau_transition_s = 1.0;
};

// Per-parameter drift, linear in (T − reference_c).
struct DriftConfig {
  double reference_c = 25.0;           // temperature at which SensorModelConfig::params hold
  double offset_x_per_c = 0.0;         // counts / °C
  double offset_y_per_c = 0.0;
  double amplitude_x_rel_per_c = 0.0;  // relative: A(T) = A·(1 + k·(T − reference_c))
  double amplitude_y_rel_per_c = 0.0;
  double phase_x_deg_per_c = 0.0;      // ° / °C
  double phase_y_deg_per_c = 0.0;
  double harmonics_rel_per_c = 0.0;    // relative, every harmonic coefficient
};

struct SensorModelConfig {
  // Offsets, amplitudes and harmonics in ADC counts; harmonics[2..5] (the simulator accepts
  // orders 2 to 5; the model's higher orders must stay zero).
  calib::SensorParams params = default_params();
  double noise_sigma = 2.0;  // white Gaussian noise on x and y, counts (0: none)
  int adc_bits = 16;         // 2..16: codes −2^(bits−1) .. 2^(bits−1) − 1
  double saturation = 0.0;   // |x|, |y| clipped here before the ADC (counts); 0: ADC full scale

  static calib::SensorParams default_params() {
    calib::SensorParams p;
    p.offset_x = 150.0;
    p.offset_y = -90.0;
    p.amplitude_x = 10000.0;
    p.amplitude_y = 9800.0;
    p.phase_x_deg = 0.0;
    p.phase_y_deg = 1.0;
    return p;
  }
};

// Faults, injected into SENSOR_RAW only.
enum class FaultKind : std::uint8_t {
  kBadCrc,      // `count` frames with a wrong CRC (per frame)
  kCounterGap,  // one frame whose COUNTER skips `count` values (per event; frame otherwise valid)
  kRepeated,    // an extra copy of a frame (same payload and counter) half a period later (per copy)
  kDropped,     // `count` frames not sent; the counter advances as if they had been (per frame)
  kStuck,       // x and y frozen at the last values for `count` frames; status OK (per frame)
  kSaturated,   // x and y at the ADC's upper limit, SENSOR_STATUS = ADC_SATURATED (per frame)
  kMagnetLoss,  // amplitudes collapse to 2 %, SENSOR_STATUS = MAGNET_LOSS (per frame)
};
inline constexpr std::size_t kFaultKindCount = 7;
[[nodiscard]] std::string_view to_string(FaultKind kind);  // "bad_crc", "counter_gap", ...
[[nodiscard]] std::optional<FaultKind> parse_fault_kind(std::string_view name);

struct FaultSpec {
  FaultKind kind = FaultKind::kBadCrc;
  double at_s = 1.0;        // first occurrence (simulated time; the first frame at or after it)
  std::uint32_t count = 1;  // frames affected per occurrence; kCounterGap: counter values skipped
  double every_s = 0.0;     // > 0: repeat with this period
  std::uint32_t occurrences = 1;  // with every_s > 0: how many times (0: until the end)
};
// "KIND@AT[:COUNT][/EVERY[*OCCURRENCES]]", e.g. "bad_crc@1.5", "dropped@2:3", "repeated@1/0.5*4".
[[nodiscard]] Result<FaultSpec, Error> parse_fault_spec(std::string_view text);

// SENSOR_STATUS values of the shipped DBC.
enum SensorStatus : std::uint8_t {
  kStatusOk = 0,
  kStatusMagnetLoss = 3,
  kStatusAdcSaturated = 4,
};

// The latest epoch a simulation may start at (2096): the longest run (1e7 s) after it still fits
// the int64 nanosecond timestamps.
inline constexpr std::int64_t kMaxEpochNs = 4'000'000'000'000'000'000;

struct SimulatorConfig {
  std::uint64_t seed = 1;
  double rate_hz = 1000.0;    // SENSOR_RAW rate
  double duration_s = 10.0;   // simulated seconds: frames with t < duration_s
  int sensor = 1;             // 1: SENSOR_RAW / REF_ANGLE, 2: SENSOR_RAW_2 / REF_ANGLE_2
  std::int64_t epoch_ns = 1'700'000'000'000'000'000;  // timestamp of t = 0 (rounded to µs), <= kMaxEpochNs
  std::string dbc_path;       // empty: the embedded anglegw.dbc (used by load_simulator_dbc)
  SensorModelConfig sensor_model;
  TemperatureConfig temperature;
  DriftConfig drift;
  MotionConfig motion;
  BenchConfig bench;
  std::vector<FaultSpec> faults;
};

// Checks every value of a configuration (Simulator::create does too): the error names the key.
[[nodiscard]] Result<void, Error> validate(const SimulatorConfig& config);

// Reads a TOML config (every key optional; see sim/configs/simulate-*.toml) on top of `base`.
[[nodiscard]] Result<SimulatorConfig, Error> parse_simulator_config(std::string_view toml_text,
                                                                          const SimulatorConfig& base = {},
                                                                          std::string_view source = "<string>");
[[nodiscard]] Result<SimulatorConfig, Error> load_simulator_config(const std::filesystem::path& path,
                                                                         const SimulatorConfig& base = {});
// Loads `path`, or the embedded anglegw.dbc when empty.
[[nodiscard]] Result<dbc::Database, Error> load_simulator_dbc(const std::filesystem::path& path);

// ---------------------------------------------------------------------------------------------
// Output

enum class SimFrameKind : std::uint8_t { kSensor, kReference };

// One frame and the truth behind it.
struct SimFrame {
  protocol::Frame frame;          // id, length, payload (sealed), timestamp_ns = epoch + t
  SimFrameKind kind = SimFrameKind::kSensor;
  std::int64_t time_ns = 0;       // simulated time since t = 0
  double angle_deg = 0.0;         // true angle at time_ns, unwrapped
  // kSensor: the values encoded in the frame.
  std::int16_t x_raw = 0;
  std::int16_t y_raw = 0;
  double temperature_c = 0.0;     // as encoded (0.01 °C steps)
  std::uint8_t status = 0;        // SENSOR_STATUS
  // kReference: the values encoded in the frame.
  double ref_angle_deg = 0.0;     // [0, 360), as encoded (0.00001° steps)
  bool in_position = false;       // REF_IN_POSITION
  std::uint8_t counter = 0;       // COUNTER as sent
  bool faulty = false;            // a fault was injected into this frame
  FaultKind fault = FaultKind::kBadCrc;  // which (the last applied), when faulty
};

struct FaultCounts {
  std::array<std::uint64_t, kFaultKindCount> by_kind{};  // index: FaultKind; units per FaultKind
  std::uint64_t counter_values_skipped = 0;              // sum of kCounterGap counts
  [[nodiscard]] std::uint64_t operator[](FaultKind kind) const { return by_kind[static_cast<std::size_t>(kind)]; }
  [[nodiscard]] std::uint64_t total() const;
};

struct SimulatorSummary {
  std::uint64_t frames = 0;            // all frames yielded
  std::uint64_t sensor_frames = 0;     // SENSOR_RAW yielded (repeated copies included, dropped not)
  std::uint64_t reference_frames = 0;  // REF_ANGLE yielded
  std::int64_t end_time_ns = 0;        // simulated time of the last frame
  FaultCounts faults;
};

// The E2E data of one message as the binding resolved it (for the shipped DBC: CRC-8H2F with the
// message's BA_ "DataID", the CRC and COUNTER fields where the DBC puts them). Frames are sealed
// with protocol/'s E2E.
struct E2eBinding {
  std::size_t crc_byte = 0;       // byte holding the checksum field
  std::uint8_t data_id = 0;       // the data id (BA_ "DataID" unless configured)
  std::size_t length = 8;         // payload bytes
  protocol::E2eConfig config;     // what a receiver's E2eChecker needs for this message
};

class Simulator {
 public:
  // Validates `config` and binds the shipped layout of sensor `config.sensor` on `db` (kept inside).
  [[nodiscard]] static Result<Simulator, Error> create(const SimulatorConfig& config, dbc::Database db);
  // Validates `config` and writes sensor `config.sensor` of `binding` (kept inside): its sensor
  // input message (raw_x, raw_y, temperature, sensor_status) and, with a bench, its reference
  // message (reference_angle, reference_in_position).
  [[nodiscard]] static Result<Simulator, Error> create(const SimulatorConfig& config, config::Binding binding);

  Simulator(Simulator&&) noexcept;
  Simulator& operator=(Simulator&&) noexcept;
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;
  ~Simulator();

  // The next frame in timestamp order; false when the duration is over. No heap allocation.
  [[nodiscard]] bool next(SimFrame& out);

  // True angle (unwrapped, degrees) and temperature at simulated time t, without advancing.
  // (kRandom motion: valid for times not before the last frame yielded.)
  [[nodiscard]] double angle_at(std::int64_t time_ns);
  [[nodiscard]] double temperature_at(std::int64_t time_ns) const;
  // Sensor parameters drifted to temperature_c.
  [[nodiscard]] calib::SensorParams params_at(double temperature_c) const;

  [[nodiscard]] const SimulatorConfig& config() const;
  [[nodiscard]] const FaultCounts& fault_counts() const;
  [[nodiscard]] SimulatorSummary summary() const;
  [[nodiscard]] std::int64_t period_ns() const;  // SENSOR_RAW period (µs-rounded slots)
  [[nodiscard]] std::string_view sensor_message() const;     // e.g. "SENSOR_RAW" or "SENSOR_RAW_2"
  [[nodiscard]] std::string_view reference_message() const;  // "REF_ANGLE" or "REF_ANGLE_2"
  [[nodiscard]] const E2eBinding& sensor_e2e() const;
  [[nodiscard]] const E2eBinding& reference_e2e() const;

  struct Impl;

 private:
  explicit Simulator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Truth CSV: one row per SENSOR_RAW frame yielded. Columns:
//   timestamp_s,angle_deg,x_raw,y_raw,temperature_c,counter,status,fault
// timestamp_s as in candump logs (seconds, 6 decimals), angle_deg unwrapped with 6 decimals,
// temperature_c with 2 (as encoded), fault empty or the FaultKind name.
[[nodiscard]] std::string_view truth_csv_header();  // with the trailing newline
// Formats one row (with newline) into `out`; returns its length (0 if `out` is too small; 160 suffice).
std::size_t format_truth_row(const SimFrame& frame, std::span<char> out);

// {"frames":N,"sensor_frames":N,"reference_frames":N,"duration_s":S,"seed":N,"sensor":N,
//  "faults":{"bad_crc":N,...,"magnet_loss":N},"counter_values_skipped":N}
[[nodiscard]] std::string summary_json(const SimulatorSummary& summary, const SimulatorConfig& config);

}  // namespace anglegw::sim
