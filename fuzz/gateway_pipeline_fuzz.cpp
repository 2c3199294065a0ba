// libFuzzer target: the gateway's pipeline (shipped DBC, real Gateway, no sockets) on frame
// sequences the input describes. SENSOR_RAW frames are sealed with a valid counter and CRC, so
// the fuzzer reaches the calibration, plausibility, online adaptation, turn and rate code instead
// of stopping at the E2E check; some records break the seal or the payload on purpose.
//
// Input: byte 0 picks the set-up (store with the truth calibration or none, event or cyclic
// output, online method); then 8-byte records:
//   kind, dt (µs, 16 bits), x (int16), y (int16), temperature/status byte.
// Invariants: no crash, no sanitizer report; never more frames than the output buffer holds;
// every ANGLE_OUT that says ANGLE_VALID = 1 carries a finite angle inside ANGLE's range.

#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/gateway/simulator.hpp"
#include "anglegw/protocol/roles.hpp"

namespace {

using namespace anglegw;

struct Fixture {
  std::unique_ptr<gateway::LoadedDbc> dbc;
  std::optional<protocol::ResolvedRoles> roles;
  std::filesystem::path dir;
  std::filesystem::path store;  // the simulator's truth at 25 °C
  double angle_min = 0.0, angle_max = 0.0;

  Fixture() {
    auto loaded = gateway::load_dbc("", false);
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

    std::string pattern = (std::filesystem::temp_directory_path() / "anglegw-fuzz-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    dir = pattern;
    store = dir / "calib.json";
    calib::SensorCalibration calibration;
    calibration.sensor_id = "1";
    calib::EolRecord record;
    record.method = "manual";
    record.temperature_c = 25.0;
    record.date = "2026-12-18T00:00:00Z";
    record.params = gateway::SensorModelConfig::default_params();
    calibration.eol.push_back(record);
    if (!calib::save_calibration(store, calibration)) std::abort();
  }
  ~Fixture() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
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

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1 || size > 8 * 4096 + 1) return 0;
  const Fixture& f = fixture();

  gateway::GatewayConfig config;
  const std::uint8_t setup = data[0];
  config.calib_path = (setup & 1) ? f.store.string() : (f.dir / "none.json").string();
  gateway::SensorConfig& sensor = config.sensors[0];
  sensor.mode = (setup & 2) ? gateway::OutputMode::kCyclic : gateway::OutputMode::kEvent;
  sensor.online = static_cast<gateway::OnlineMethod>((setup >> 2) % 3);
  sensor.stuck_frames = (setup & 0x20) ? 3 : 100;
  sensor.turn_unknown_policy = (setup & 0x40) ? gateway::TurnUnknownPolicy::kReset : gateway::TurnUnknownPolicy::kHold;
  auto created = gateway::Gateway::create(config, [](const std::string&, bool) {}, /*persist=*/false);
  if (!created) std::abort();  // the shipped DBC and a valid config always build
  gateway::Gateway& gw = *created.value();

  const protocol::ResolvedRoles& roles = *f.roles;
  protocol::E2eSealer sensor_sealer(roles.message(protocol::MessageSlot::kSensorRaw)->e2e);
  protocol::E2eSealer command_sealer(roles.message(protocol::MessageSlot::kCalibCmd)->e2e);
  std::int64_t now_ns = 1'700'000'000'000'000'000;
  gateway::OutputBuffer out;

  for (std::size_t at = 1; at + 8 <= size; at += 8) {
    const std::uint8_t* r = data + at;
    const std::uint8_t kind = r[0] & 7;
    now_ns += static_cast<std::int64_t>(r[1] | (r[2] << 8)) * 1000;
    const double x = read_i16(r + 3), y = read_i16(r + 5);
    const std::uint8_t extra = r[7];

    while (gw.next_deadline_ns() <= now_ns) {
      gw.tick(gw.next_deadline_ns(), out);
      check_outputs(f, out);
    }
    protocol::Frame frame;
    if (kind == 6) {  // CALIB_CMD: command and sequence from the record, a valid seal unless bit 7
      roles.prepare(protocol::MessageSlot::kCalibCmd, frame);
      roles.write(protocol::Role::kCommand, static_cast<double>(extra & 7), frame.payload());
      roles.write(protocol::Role::kCommandSequence, static_cast<double>(r[3]), frame.payload());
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
    gw.process(frame, out);
    check_outputs(f, out);
    gw.persist(now_ns);
  }
  return 0;
}
