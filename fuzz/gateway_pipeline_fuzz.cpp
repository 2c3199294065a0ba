// libFuzzer target: one sensor's pipeline (shipped DBC, real SensorPipeline, no sockets or files)
// with a calibration store and a frame sequence the input describes. SENSOR_RAW frames are sealed
// with a valid counter and CRC, so the fuzzer reaches the calibration, plausibility, online
// adaptation, turn and rate code instead of stopping at the E2E check; some records break the
// seal or the payload on purpose. The store content is anything parse_calibration() accepts:
// built from the input, written and parsed back, so odd but storable values (tiny amplitudes,
// huge offsets and harmonics, online deltas, turn states) reach the pipeline as a real store would.
//
// Input: byte 0 picks the set-up (store or none, event or cyclic output, online method, stuck
// detection, turn policy); with a store, a 96-byte calibration block follows; then 8-byte records:
//   kind, dt (µs, 16 bits), x (int16), y (int16), temperature/status byte.
// Invariants: no crash, no sanitizer report; never more frames than the output buffer holds;
// every ANGLE_OUT that says ANGLE_VALID = 1 carries a finite angle inside ANGLE's range.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/gateway/pipeline.hpp"
#include "anglegw/protocol/command_frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace {

using namespace anglegw;

struct Fixture {
  std::unique_ptr<dbc::LoadedDbc> dbc;
  std::optional<protocol::ResolvedRoles> roles;
  double angle_min = 0.0, angle_max = 0.0;

  Fixture() {
    auto loaded = dbc::load_dbc("", false);
    if (!loaded) std::abort();
    dbc = std::move(loaded.value());
    auto resolved = protocol::ResolvedRoles::resolve(
        protocol::default_role_map(1), std::vector<protocol::DbcSource>{{"anglegw.dbc", &dbc->database, &dbc->codec}});
    if (!resolved) std::abort();
    roles.emplace(std::move(resolved.value()));
    const dbc::Signal* angle = nullptr;
    for (const auto& m : dbc->database.messages)
      if (m.name == "ANGLE_OUT")
        for (const auto& s : m.signals)
          if (s.name == "ANGLE") angle = &s;
    if (angle == nullptr) std::abort();
    angle_min = angle->minimum;
    angle_max = angle->maximum;
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void check_outputs(const Fixture& f, gateway::OutputBuffer& out) {
  if (out.count > gateway::OutputBuffer::kCapacity) std::abort();
  const auto* angle_out = f.roles->message(protocol::MessageSlot::kAngleOut);
  for (std::size_t i = 0; i < out.count; ++i) {
    const protocol::Frame& frame = out.frames[i];
    if (frame.id != angle_out->id) continue;
    if (f.roles->read(protocol::Role::kAngleValid, frame.payload()).value_or(0) == 0) continue;
    const double angle = f.roles->read(protocol::Role::kAngle, frame.payload()).value_or(NAN);
    if (!std::isfinite(angle) || angle < f.angle_min || angle > f.angle_max) std::abort();
  }
  out.clear();
}

std::int16_t read_i16(const std::uint8_t* p) {
  std::int16_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Reads the calibration block: every number from a few bytes, over magnitudes from 2^-40 to 2^40.
class BlockReader {
 public:
  explicit BlockReader(const std::uint8_t* bytes) : p_(bytes) {}
  double scaled() {  // int16 mantissa · 2^(exponent byte mod 81 − 40)
    const double m = read_i16(p_);
    const int e = static_cast<int>(p_[2] % 81) - 40;
    p_ += 3;
    return std::ldexp(m, e);
  }
  double small(double unit) {  // int16 · unit
    const double v = read_i16(p_) * unit;
    p_ += 2;
    return v;
  }
  std::uint8_t byte() { return *p_++; }

 private:
  const std::uint8_t* p_;
};

constexpr std::size_t kCalibrationBlock = 96;

// A storable calibration from the block, or nullopt when parse_calibration() refuses it.
std::optional<calib::SensorCalibration> calibration_from(const std::uint8_t* block) {
  BlockReader in(block);
  calib::SensorCalibration c;
  c.sensor_id = "1";
  const int sets = 1 + in.byte() % 3;
  for (int i = 0; i < sets; ++i) {  // 1 + 3 · 23 bytes
    calib::EolRecord r;
    r.method = "manual";
    r.date = "2026-12-18T00:00:00Z";
    r.temperature_c = static_cast<double>(static_cast<std::int8_t>(in.byte()));
    r.params.offset_x = in.scaled();
    r.params.offset_y = in.scaled();
    r.params.amplitude_x = std::fabs(in.scaled());
    r.params.amplitude_y = std::fabs(in.scaled());
    r.params.phase_x_deg = in.small(0.01);
    r.params.phase_y_deg = in.small(0.01);
    r.params.harmonics[2].x_cos = in.scaled();
    r.params.harmonics[3].y_sin = in.scaled();
    c.eol.push_back(r);
  }
  c.online.valid = (in.byte() & 1) != 0;  // 16 bytes
  c.online.temperature_c = static_cast<double>(static_cast<std::int8_t>(in.byte()));
  c.online.d_offset_x = in.scaled();
  c.online.d_offset_y = in.scaled();
  c.online.d_amplitude_x = in.scaled();
  c.online.d_amplitude_y = in.scaled();
  c.online.d_phase_shift_deg = in.small(0.003);
  c.has_turn_state = (in.byte() & 1) != 0;  // 10 bytes
  c.turn_count = static_cast<std::int64_t>(in.small(1.0));
  c.angle_deg = in.small(0.1);
  c.zero_offset_deg = in.small(0.1);
  auto parsed = calib::parse_calibration(calib::serialize_calibration(c));
  if (!parsed) return std::nullopt;
  return std::move(parsed.value());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > 8 * 4096 + 1 + kCalibrationBlock) return 0;
  const Fixture& f = fixture();
  const std::uint8_t setup = data[0];
  std::size_t at = 1;
  std::optional<calib::SensorCalibration> stored;
  if (setup & 1) {
    if (size < at + kCalibrationBlock) return 0;
    stored = calibration_from(data + at);
    if (!stored) return 0;  // not a store the gateway could ever load
    at += kCalibrationBlock;
  }

  config::SensorConfig sensor;
  sensor.mode = (setup & 2) ? config::OutputMode::kCyclic : config::OutputMode::kEvent;
  sensor.online = static_cast<config::OnlineMethod>((setup >> 2) % 3);
  sensor.stuck_frames = (setup & 0x20) ? 3 : 100;
  sensor.turn_unknown_policy = (setup & 0x40) ? config::TurnUnknownPolicy::kReset : config::TurnUnknownPolicy::kHold;
  const protocol::ResolvedRoles& roles = *f.roles;
  auto created = gateway::SensorPipeline::create(sensor, roles, stored);
  if (!created) return 0;  // a refused store is reported at start-up, not run
  gateway::SensorPipeline& pipeline = created.value();
  // Keyed, so commands reach their guards and effects (no command writer: they run at once).
  static const protocol::CommandAuthenticator authenticator =
      protocol::CommandAuthenticator::create(protocol::CommandKey{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16})
          .value();
  pipeline.set_authenticator(&authenticator);

  protocol::E2eSealer sensor_sealer(roles.message(protocol::MessageSlot::kSensorRaw)->e2e);
  protocol::E2eSealer command_sealer(roles.message(protocol::MessageSlot::kCalibCmd)->e2e);
  std::int64_t now_ns = 1'700'000'000'000'000'000;
  gateway::OutputBuffer out;

  for (; at + 8 <= size; at += 8) {
    const std::uint8_t* r = data + at;
    const std::uint8_t kind = r[0] & 7;
    now_ns += static_cast<std::int64_t>(r[1] | (r[2] << 8)) * 1000;
    const double x = read_i16(r + 3), y = read_i16(r + 5);
    const std::uint8_t extra = r[7];

    while (pipeline.next_deadline_ns() <= now_ns) {
      pipeline.on_tick(pipeline.next_deadline_ns(), out);
      check_outputs(f, out);
    }
    protocol::Frame frame;
    if (kind == 6) {  // CALIB_CMD: command and sequence from the record, a valid seal unless bit 7,
                      // the next freshness and a valid MAC unless bit 6 (then the record's freshness)
      const std::uint32_t freshness = (extra & 0x40) ? r[4] : pipeline.command_freshness() + 1;
      if (!protocol::write_command(roles, &authenticator, static_cast<std::uint8_t>(extra & 7), r[3], freshness, frame)) {
        __builtin_trap();
      }
      if (extra & 0x40) frame.data[5] ^= r[5];
      command_sealer.seal(frame.payload());
      if (extra & 0x80) frame.data[0] ^= 0x01;
    } else if (kind == 7) {  // raw bytes under the sensor's id (length from the record)
      roles.prepare(protocol::MessageSlot::kSensorRaw, frame);
      frame.length = static_cast<std::uint8_t>(extra % 9);
      std::memcpy(frame.data.data(), r + 1, 7);
    } else {
      roles.prepare(protocol::MessageSlot::kSensorRaw, frame);
      roles.write(protocol::Role::kRawX, x, frame.payload());
      roles.write(protocol::Role::kRawY, y, frame.payload());
      roles.write(protocol::Role::kTemperature, static_cast<double>(static_cast<std::int8_t>(extra)), frame.payload());
      roles.write(protocol::Role::kSensorStatus, kind == 5 ? static_cast<double>(extra & 3) : 0.0, frame.payload());
      sensor_sealer.seal(frame.payload());
      if (kind == 4 && (extra & 0x80)) sensor_sealer.set_next_counter(static_cast<std::uint8_t>(extra & 0x0F));
    }
    frame.timestamp_ns = now_ns;
    if (!pipeline.accepts(frame)) std::abort();  // every frame built here is the sensor's input
    pipeline.on_frame(frame, out);
    check_outputs(f, out);
  }
  return 0;
}
