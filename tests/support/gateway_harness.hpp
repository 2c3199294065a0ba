#pragma once
// In-process gateway harness for tests: the simulator's frames through a real Gateway (shipped
// DBC, real stores in a temporary folder), outputs decoded with the real codec. No mocks.

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "anglegw/gateway/gateway.hpp"
#include "anglegw/protocol/command_frame.hpp"
#include "anglegw/sim/simulator.hpp"
#include "anglegw/protocol/roles.hpp"
#include "test_files.hpp"

namespace anglegw::test {

// One decoded ANGLE_OUT.
struct AngleOut {
  std::int64_t timestamp_ns = 0;
  double angle_deg = 0.0;
  double rate_deg_s = 0.0;
  bool valid = false, calibrated = false, online_active = false, signal_fault = false, input_stale = false,
       input_error = false, turn_unknown = false;
  std::uint8_t counter = 0;
  std::uint8_t crc = 0;
  double truth_deg = std::nan("");  // the simulator's angle for the input frame that caused it
  bool input_faulty = false;
};

// Independent CRC-8H2F (poly 0x2F, init 0xFF, xorout 0xFF), bit by bit: checks the gateway's E2E.
inline std::uint8_t reference_crc8h2f(const std::uint8_t* data, std::size_t length, std::uint8_t data_id) {
  std::uint8_t crc = 0xFF;
  auto feed = [&crc](std::uint8_t byte) {
    crc ^= byte;
    for (int bit = 0; bit < 8; ++bit) crc = static_cast<std::uint8_t>((crc & 0x80) ? (crc << 1) ^ 0x2F : crc << 1);
  };
  for (std::size_t i = 0; i < length; ++i) feed(data[i]);
  feed(data_id);
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

// The key the harness's tester uses (and writes, mode 0600, when the configuration names none).
inline constexpr const char* kTestKeyHex = "2b7e151628aed2a6abf7158809cf4f3c";

// Writes `hex` as a command key file with `mode` (0600 by default).
inline std::filesystem::path write_key_file(const std::filesystem::path& path, const std::string& hex = kTestKeyHex,
                                            mode_t mode = 0600) {
  std::ofstream(path) << hex << "\n";
  ::chmod(path.c_str(), mode);
  return path;
}

// The tester's authenticator for kTestKeyHex.
inline protocol::CommandAuthenticator test_authenticator() {
  auto created = protocol::CommandAuthenticator::create(*protocol::parse_command_key(kTestKeyHex));
  EXPECT_TRUE(created);
  return std::move(created.value());
}

// COMMAND and RESULT values as the harness's frames carry them.
inline constexpr int kSetZero = static_cast<int>(gateway::Command::kSetZero);
inline constexpr int kClearZero = static_cast<int>(gateway::Command::kClearZero);
inline constexpr int kResetOnline = static_cast<int>(gateway::Command::kResetOnline);
inline constexpr int kSave = static_cast<int>(gateway::Command::kSave);
inline constexpr int kDone = static_cast<int>(gateway::CommandResult::kDone);

class GatewayHarness {
 public:
  // `with_key`: a configuration without command_key_file gets the test key (commands work as a
  // keyed bench's do); false keeps it keyless.
  explicit GatewayHarness(config::GatewayConfig config, bool persist = true, bool with_key = true)
      : config_(std::move(config)) {
    if (with_key && config_.command_key_file.empty()) {
      config_.command_key_file = write_key_file(key_dir_.path() / "command.key").string();
    }
    authenticator_ = std::make_unique<protocol::CommandAuthenticator>(test_authenticator());
    auto dbc = dbc::load_dbc("", false);
    EXPECT_TRUE(dbc) << (dbc ? "" : dbc.error().message);
    dbc_ = std::move(dbc.value());
    auto gw = gateway::Gateway::create(config_, [this](const std::string& m, bool) { log_.push_back(m); }, persist);
    if (!gw) {
      ADD_FAILURE() << "Gateway::create: " << gw.error();
      return;
    }
    gateway_ = std::move(gw.value());
    for (int sensor = 1; sensor <= 2; ++sensor) {
      auto roles = protocol::ResolvedRoles::resolve(
          protocol::default_role_map(sensor),
          std::vector<protocol::DbcSource>{{"anglegw.dbc", &dbc_->database, &dbc_->codec}});
      EXPECT_TRUE(roles);
      roles_[static_cast<std::size_t>(sensor - 1)] = std::make_unique<protocol::ResolvedRoles>(std::move(roles.value()));
    }
  }

  [[nodiscard]] bool ok() const { return gateway_ != nullptr; }
  // `config` with this harness's key file when it names none (a reload keeps the bench keyed).
  [[nodiscard]] config::GatewayConfig keyed(config::GatewayConfig config) const {
    if (config.command_key_file.empty()) config.command_key_file = config_.command_key_file;
    return config;
  }
  gateway::Gateway& gateway() { return *gateway_; }
  [[nodiscard]] const protocol::ResolvedRoles& roles(int sensor = 1) const { return *roles_[static_cast<std::size_t>(sensor - 1)]; }
  [[nodiscard]] const std::vector<std::string>& log() const { return log_; }

  // Feeds one input frame (and the cyclic ticks due before it); decodes what came out.
  void feed(const protocol::Frame& frame, double truth_deg = std::nan(""), bool faulty = false) {
    gateway::OutputBuffer out;
    while (gateway_->next_deadline_ns() <= frame.timestamp_ns) {
      gateway_->tick(gateway_->next_deadline_ns(), out);
      collect(out, std::nan(""), false);
    }
    gateway_->process(frame, out);
    collect(out, truth_deg, faulty);
    // As a replay does: a command's write is waited for and answered at the command's time.
    if (gateway_->commands_in_flight()) {
      gateway_->wait_for_commands();
      gateway_->answer_commands(frame.timestamp_ns, out);
      collect(out, std::nan(""), false);
    }
    gateway_->persist(frame.timestamp_ns);
  }
  void tick_until(std::int64_t now_ns) {
    gateway::OutputBuffer out;
    if (gateway_->next_deadline_ns() == std::numeric_limits<std::int64_t>::max()) gateway_->tick(now_ns, out);
    while (gateway_->next_deadline_ns() <= now_ns) {
      gateway_->tick(gateway_->next_deadline_ns(), out);
      collect(out, std::nan(""), false);
    }
  }

  // Runs a whole simulation through the gateway.
  void run(sim::Simulator& simulator) {
    sim::SimFrame sim;
    while (simulator.next(sim)) feed(sim.frame, sim.kind == sim::SimFrameKind::kSensor ? sim.angle_deg : std::nan(""), sim.faulty);
  }

  // A CALIB_CMD frame, sealed like a tester would (own counter per sensor) and, with
  // `authenticate`, with the test key's MAC over the freshness after the gateway's last one (what
  // a NOP would have taught it). Without: MAC and freshness 0, as a stranger without the key.
  protocol::Frame command(int sensor, int command, int sequence, std::int64_t timestamp_ns, bool corrupt_crc = false,
                          bool authenticate = true) {
    const auto& r = roles(sensor);
    std::uint32_t last = 0;
    for (const auto& pipeline : gateway_->pipelines()) {
      if (pipeline.sensor_number() == sensor) last = pipeline.command_freshness();
    }
    protocol::Frame frame;
    EXPECT_TRUE(protocol::write_command(r, authenticate ? authenticator_.get() : nullptr,
                                        static_cast<std::uint8_t>(command), static_cast<std::uint8_t>(sequence),
                                        last + 1, frame));
    auto& sealer = command_sealers_[static_cast<std::size_t>(sensor - 1)];
    if (!sealer) sealer.emplace(r.message(protocol::MessageSlot::kCalibCmd)->e2e);
    sealer->seal(frame.payload());
    if (corrupt_crc) frame.data[0] ^= 0x5A;
    frame.timestamp_ns = timestamp_ns;
    return frame;
  }

  struct Ack {
    int command = -1, sequence = -1, result = -1;
    std::int64_t freshness = -1;
  };

  std::vector<AngleOut> angles[2];
  std::vector<Ack> acks[2];
  std::vector<protocol::Frame> other_frames;  // GW_STATUS, CALIB_PARAMS
  std::vector<protocol::Frame> outputs;       // every output frame, in the order produced
  int crc_failures = 0;
  int counter_failures = 0;

 private:
  void collect(gateway::OutputBuffer& out, double truth_deg, bool faulty) {
    for (std::size_t i = 0; i < out.count; ++i) {
      const protocol::Frame& frame = out.frames[i];
      outputs.push_back(frame);
      bool matched = false;
      for (int sensor = 1; sensor <= 2 && !matched; ++sensor) {
        const auto& r = roles(sensor);
        const auto* angle_out = r.message(protocol::MessageSlot::kAngleOut);
        const auto* ack_out = r.message(protocol::MessageSlot::kCalibAck);
        const auto index = static_cast<std::size_t>(sensor - 1);
        if (frame.id == angle_out->id) {
          matched = true;
          check_e2e(frame, angle_out->e2e.data_id, last_angle_counter_[index]);
          AngleOut a;
          a.timestamp_ns = frame.timestamp_ns;
          a.angle_deg = r.read(protocol::Role::kAngle, frame.payload()).value_or(NAN);
          a.rate_deg_s = r.read(protocol::Role::kAngleRate, frame.payload()).value_or(NAN);
          auto flag = [&](protocol::Role role) { return r.read(role, frame.payload()).value_or(0) != 0; };
          a.valid = flag(protocol::Role::kAngleValid);
          a.calibrated = flag(protocol::Role::kCalibrated);
          a.online_active = flag(protocol::Role::kOnlineActive);
          a.signal_fault = flag(protocol::Role::kSignalFault);
          a.input_stale = flag(protocol::Role::kInputStale);
          a.input_error = flag(protocol::Role::kInputError);
          a.turn_unknown = flag(protocol::Role::kTurnUnknown);
          a.counter = static_cast<std::uint8_t>(frame.data[1] & 0x0F);
          a.crc = frame.data[0];
          a.truth_deg = truth_deg;
          a.input_faulty = faulty;
          angles[index].push_back(a);
        } else if (frame.id == ack_out->id) {
          matched = true;
          check_e2e(frame, ack_out->e2e.data_id, last_ack_counter_[index]);
          acks[index].push_back({static_cast<int>(r.read(protocol::Role::kAckCommand, frame.payload()).value_or(-1)),
                                 static_cast<int>(r.read(protocol::Role::kAckSequence, frame.payload()).value_or(-1)),
                                 static_cast<int>(r.read(protocol::Role::kAckResult, frame.payload()).value_or(-1)),
                                 static_cast<std::int64_t>(r.read(protocol::Role::kAckFreshness, frame.payload()).value_or(-1))});
        }
      }
      if (!matched) other_frames.push_back(frame);
    }
    out.clear();
  }
  void check_e2e(const protocol::Frame& frame, std::uint8_t data_id, int& last_counter) {
    if (reference_crc8h2f(frame.data.data() + 1, frame.length - 1u, data_id) != frame.data[0]) ++crc_failures;
    const int counter = frame.data[1] & 0x0F;
    if (last_counter >= 0 && counter != (last_counter + 1) % 16) ++counter_failures;
    last_counter = counter;
  }

  TempDir key_dir_;
  config::GatewayConfig config_;
  std::unique_ptr<protocol::CommandAuthenticator> authenticator_;
  std::unique_ptr<dbc::LoadedDbc> dbc_;
  std::vector<std::string> log_;  // before gateway_: outlives the gateway's last log line (its destructor's)
  std::unique_ptr<gateway::Gateway> gateway_;
  std::array<std::unique_ptr<protocol::ResolvedRoles>, 2> roles_;
  std::array<std::optional<protocol::E2eSealer>, 2> command_sealers_;
  int last_angle_counter_[2] = {-1, -1};
  int last_ack_counter_[2] = {-1, -1};
};

// A simulator on the shipped DBC.
inline sim::Simulator make_simulator(const sim::SimulatorConfig& config) {
  auto db = sim::load_simulator_dbc("");
  EXPECT_TRUE(db) << (db ? "" : db.error().message);
  auto simulator = sim::Simulator::create(config, std::move(db.value()));
  EXPECT_TRUE(simulator) << (simulator ? "" : simulator.error().message);
  return std::move(simulator.value());
}

// An EOL store with one set per temperature, its parameters `params_at(temperature)`.
template <typename ParamsAt>
calib::SensorCalibration eol_calibration(std::initializer_list<double> temperatures_c, ParamsAt params_at) {
  calib::SensorCalibration calibration;
  calibration.sensor_id = "1";
  for (double temperature : temperatures_c) {
    calib::EolRecord record;
    record.method = "manual";
    record.temperature_c = temperature;
    record.date = "2026-12-13T00:00:00Z";
    record.params = params_at(temperature);
    calibration.eol.push_back(record);
  }
  return calibration;
}

// An EOL store whose parameters are the simulator's truth at the given temperatures.
inline calib::SensorCalibration truth_calibration(const sim::Simulator& simulator,
                                                  std::initializer_list<double> temperatures_c) {
  return eol_calibration(temperatures_c, [&](double t) { return simulator.params_at(t); });
}

struct ErrorStats {
  double mean = 0, rms = 0, peak = 0;  // of (angle − truth) over the selected outputs
  std::size_t count = 0;
};

inline ErrorStats error_stats(const std::vector<AngleOut>& outputs, std::size_t from, std::size_t to,
                              bool about_mean = false) {
  ErrorStats stats;
  std::vector<double> errors;
  for (std::size_t i = from; i < std::min(to, outputs.size()); ++i) {
    if (!outputs[i].valid || std::isnan(outputs[i].truth_deg)) continue;
    errors.push_back(outputs[i].angle_deg - outputs[i].truth_deg);
  }
  stats.count = errors.size();
  if (errors.empty()) return stats;
  for (double e : errors) stats.mean += e;
  stats.mean /= static_cast<double>(errors.size());
  for (double e : errors) {
    const double d = about_mean ? e - stats.mean : e;
    stats.rms += d * d;
    stats.peak = std::max(stats.peak, std::fabs(d));
  }
  stats.rms = std::sqrt(stats.rms / static_cast<double>(errors.size()));
  return stats;
}

}  // namespace anglegw::test
