// anglegw simulate: the sensor ECU (and an EOL bench's reference encoder) in software.
// The Simulator (sim/) makes the frames; this file reads the flags, sends them to a SocketCAN
// interface in real time and/or writes them to a log (candump, ASC or BLF) as fast as it can, plus
// the truth CSV.

#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "anglegw/config/binding.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/sim/realtime.hpp"
#include "anglegw/sim/simulator.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

using sim::SimFrame;
using sim::Simulator;
using sim::SimulatorConfig;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

struct SimulateOptions {
  std::string config_file;
  std::string gateway_config;
  std::string dbc;
  std::uint64_t seed = 1;
  double rate_hz = 1000.0;
  double duration_s = 10.0;
  int sensor = 1;
  std::string iface;
  std::string output;
  LogFlags log_flags;
  std::string log_iface = "vcan0";
  double epoch_s = 0.0;
  std::string truth;
  bool json = false;
  std::string motion;
  double start_deg = 0.0;
  double speed_deg_s = 0.0;
  double sweep_turns = 0.0;
  double sweep_period_s = 0.0;
  std::string bench;
  int positions = 0;
  double dwell_s = 0.0;
  double move_s = 0.0;
  double bench_speed_deg_s = 0.0;
  std::string ref_departure_frame;
  double noise = 0.0;
  int adc_bits = 16;
  double offset_x = 0.0, offset_y = 0.0, amplitude_x = 0.0, amplitude_y = 0.0, phase_x = 0.0, phase_y = 0.0;
  double temperature_c = 25.0;
  std::vector<std::string> faults;
};

struct Flags {
  CLI::Option* dbc = nullptr;
  CLI::Option* seed = nullptr;
  CLI::Option* rate = nullptr;
  CLI::Option* duration = nullptr;
  CLI::Option* sensor = nullptr;
  CLI::Option* epoch = nullptr;
  CLI::Option* motion = nullptr;
  CLI::Option* start_deg = nullptr;
  CLI::Option* speed = nullptr;
  CLI::Option* sweep_turns = nullptr;
  CLI::Option* sweep_period = nullptr;
  CLI::Option* bench = nullptr;
  CLI::Option* positions = nullptr;
  CLI::Option* dwell = nullptr;
  CLI::Option* move = nullptr;
  CLI::Option* bench_speed = nullptr;
  CLI::Option* ref_departure_frame = nullptr;
  CLI::Option* noise = nullptr;
  CLI::Option* adc_bits = nullptr;
  CLI::Option* offset_x = nullptr;
  CLI::Option* offset_y = nullptr;
  CLI::Option* amplitude_x = nullptr;
  CLI::Option* amplitude_y = nullptr;
  CLI::Option* phase_x = nullptr;
  CLI::Option* phase_y = nullptr;
  CLI::Option* temperature = nullptr;
};

bool given(const CLI::Option* option) { return option != nullptr && option->count() > 0; }

SimulatorConfig build_config(const SimulateOptions& o, const Flags& f) {
  SimulatorConfig c;
  if (!o.config_file.empty()) {
    auto loaded = sim::load_simulator_config(o.config_file);
    if (!loaded) {
      throw CliError(loaded.error());
    }
    c = std::move(loaded).value();
  }
  auto usage = [](const std::string& why) { return CliError(Error::usage("simulate: " + why)); };
  if (given(f.dbc)) c.dbc_path = o.dbc;
  if (given(f.seed)) c.seed = o.seed;
  if (given(f.rate)) c.rate_hz = o.rate_hz;
  if (given(f.duration)) c.duration_s = o.duration_s;
  if (given(f.sensor)) c.sensor = o.sensor;
  if (given(f.epoch)) c.epoch_ns = static_cast<std::int64_t>(std::llround(o.epoch_s * 1e6)) * 1000;
  if (given(f.motion)) {
    using sim::MotionKind;
    if (o.motion == "standstill") c.motion.kind = MotionKind::kStandstill;
    else if (o.motion == "constant") c.motion.kind = MotionKind::kConstantSpeed;
    else if (o.motion == "sine") c.motion.kind = MotionKind::kSineSweep;
    else if (o.motion == "steps") c.motion.kind = MotionKind::kSteps;
    else if (o.motion == "random") c.motion.kind = MotionKind::kRandom;
    else throw usage("--motion must be standstill, constant, sine, steps or random");
  }
  if (given(f.start_deg)) c.motion.start_deg = c.bench.start_deg = o.start_deg;
  if (given(f.speed)) c.motion.speed_deg_s = o.speed_deg_s;
  if (given(f.sweep_turns)) c.motion.sweep_turns = o.sweep_turns;
  if (given(f.sweep_period)) c.motion.sweep_period_s = o.sweep_period_s;
  if (given(f.bench)) {
    using sim::BenchMode;
    if (o.bench == "none") c.bench.mode = BenchMode::kNone;
    else if (o.bench == "stepping") c.bench.mode = BenchMode::kStepping;
    else if (o.bench == "continuous") c.bench.mode = BenchMode::kContinuous;
    else throw usage("--bench must be none, stepping or continuous");
  }
  if (given(f.positions)) c.bench.positions = o.positions;
  if (given(f.dwell)) c.bench.dwell_s = o.dwell_s;
  if (given(f.move)) c.bench.move_s = o.move_s;
  if (given(f.bench_speed)) c.bench.speed_deg_s = o.bench_speed_deg_s;
  if (given(f.ref_departure_frame)) c.bench.ref_departure_frame = o.ref_departure_frame == "on";
  if (given(f.noise)) c.sensor_model.noise_sigma = o.noise;
  if (given(f.adc_bits)) c.sensor_model.adc_bits = o.adc_bits;
  if (given(f.offset_x)) c.sensor_model.params.offset_x = o.offset_x;
  if (given(f.offset_y)) c.sensor_model.params.offset_y = o.offset_y;
  if (given(f.amplitude_x)) c.sensor_model.params.amplitude_x = o.amplitude_x;
  if (given(f.amplitude_y)) c.sensor_model.params.amplitude_y = o.amplitude_y;
  if (given(f.phase_x)) c.sensor_model.params.phase_x_deg = o.phase_x;
  if (given(f.phase_y)) c.sensor_model.params.phase_y_deg = o.phase_y;
  if (given(f.temperature)) {
    c.temperature.kind = sim::TemperatureKind::kConstant;
    c.temperature.constant_c = o.temperature_c;
  }
  for (const std::string& text : o.faults) {
    auto spec = sim::parse_fault_spec(text);
    if (!spec) throw CliError(spec.error().with_context("simulate"));
    c.faults.push_back(*spec);
  }
  return c;
}

// Where frames go: an optional live transport, an optional log, an optional truth CSV.
class Sinks {
 public:
  explicit Sinks(const SimulateOptions& o) : options_(o) {}
  ~Sinks() {
    if (truth_ != nullptr) std::fclose(truth_);
  }
  Sinks(const Sinks&) = delete;
  Sinks& operator=(const Sinks&) = delete;

  void open() {
    if (!options_.output.empty()) {
      if (options_.log_iface.empty() || options_.log_iface.size() > protocol::kMaxInterfaceNameLength)
        throw CliError(Error::usage("simulate: --log-iface must be 1 to 15 characters"));
      auto w = protocol::LogWriter::open(options_.output, log_write_options(options_.log_flags));
      if (!w) throw cli_error(w.error(), "simulate");
      log_.emplace(std::move(w).value());
    }
    if (!options_.truth.empty()) {
      truth_ = std::fopen(options_.truth.c_str(), "w");
      if (truth_ == nullptr)
        throw CliError(Error::io(fmt::format("{}: {}", options_.truth, std::strerror(errno))));
      const std::string_view header = sim::truth_csv_header();
      std::fwrite(header.data(), 1, header.size(), truth_);
    }
  }

  void record(const SimFrame& f) {
    if (log_) {
      if (auto r = log_->write(f.frame, options_.log_iface); !r) throw cli_error(r.error(), "simulate");
    }
    if (truth_ != nullptr && f.kind == sim::SimFrameKind::kSensor) {
      std::array<char, 256> row{};
      const std::size_t n = sim::format_truth_row(f, row);
      if (std::fwrite(row.data(), 1, n, truth_) != n)
        throw CliError(Error::io(fmt::format("{}: write failed", options_.truth)));
    }
  }

  void close() {
    if (log_) {
      if (auto r = log_->close(); !r) throw cli_error(r.error(), "simulate");
    }
    if (truth_ != nullptr) {
      const bool failed = std::ferror(truth_) != 0;
      const bool close_failed = std::fclose(truth_) != 0;
      truth_ = nullptr;
      if (failed || close_failed) throw CliError(Error::io(fmt::format("{}: write failed", options_.truth)));
    }
  }

 private:
  const SimulateOptions& options_;
  std::optional<protocol::LogWriter> log_;
  std::FILE* truth_ = nullptr;
};

// The binding the frames are written through: --gateway-config's [gateway] dbc and [[sensor]]
// tables (--dbc overrides the DBC), else the shipped layout on --dbc / [simulator] dbc.
config::Binding make_binding(const SimulateOptions& o, const SimulatorConfig& c) {
  if (o.gateway_config.empty()) {
    auto db = sim::load_simulator_dbc(c.dbc_path);
    if (!db) throw CliError(db.error());
    auto binding = config::bind_default(dbc::adopt_dbc(std::move(db).value(), c.dbc_path.empty() ? "dbc" : c.dbc_path),
                                        c.sensor);
    if (!binding) throw CliError(binding.error().with_context("simulate"));
    return std::move(binding).value();
  }
  config::GatewayConfig gateway_config;
  gateway_config.sensors.front().number = c.sensor;
  auto loaded = config::load_config(o.gateway_config, gateway_config);
  if (!loaded) throw CliError(loaded.error());
  if (!c.dbc_path.empty()) loaded->dbc_path = c.dbc_path;
  auto binding = config::bind(loaded.value());
  if (!binding) throw CliError(binding.error().with_context("simulate"));
  return std::move(binding).value();
}

void run_simulate(const SimulateOptions& o, const Flags& f) {
  if (o.iface.empty() && o.output.empty())
    throw CliError(Error::usage("simulate: give --iface IF (real time) and/or --output FILE (log)"));
  SimulatorConfig config = build_config(o, f);
  if (!o.iface.empty() && !given(f.epoch)) config.epoch_ns = sim::realtime_now_ns() / 1000 * 1000;
  if (auto valid = sim::validate(config); !valid) throw CliError(valid.error().with_context("simulate"));
  auto created = Simulator::create(config, make_binding(o, config));
  if (!created) throw CliError(created.error().with_context("simulate"));
  Simulator simulator = std::move(created).value();

  Sinks sinks(o);
  sinks.open();
  sim::RealtimeStats live;
  if (!o.iface.empty()) {
    g_stop = 0;
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
    auto sent = sim::send_in_real_time(simulator, o.iface, [&](const SimFrame& frame) { sinks.record(frame); }, g_stop);
    if (!sent) throw CliError(sent.error().with_context("simulate"));
    live = sent.value();
  } else {
    SimFrame frame;
    while (simulator.next(frame)) sinks.record(frame);
  }
  sinks.close();

  const sim::SimulatorSummary summary = simulator.summary();
  std::FILE* report = o.output == "-" ? stderr : stdout;
  if (o.json) {
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(sim::summary_json(summary, simulator.config()));
    if (!o.iface.empty()) {
      j["sent"] = live.sent;
      j["send_dropped"] = live.send_dropped;
      j["interrupted"] = live.interrupted;
    }
    std::fprintf(report, "%s\n", j.dump().c_str());
  } else {
    std::fprintf(report, "simulate: %llu frames (%llu %.*s, %llu %.*s) over %.3f s simulated\n",
                 static_cast<unsigned long long>(summary.frames), static_cast<unsigned long long>(summary.sensor_frames),
                 static_cast<int>(simulator.sensor_message().size()), simulator.sensor_message().data(),
                 static_cast<unsigned long long>(summary.reference_frames),
                 static_cast<int>(simulator.reference_message().size()), simulator.reference_message().data(),
                 static_cast<double>(summary.end_time_ns) / 1e9);
    std::string faults;
    for (std::size_t i = 0; i < sim::kFaultKindCount; ++i)
      faults += fmt::format(" {}={}", sim::to_string(static_cast<sim::FaultKind>(i)), summary.faults.by_kind[i]);
    std::fprintf(report, "faults:%s (counter values skipped %llu)\n", faults.c_str(),
                 static_cast<unsigned long long>(summary.faults.counter_values_skipped));
    if (!o.iface.empty())
      std::fprintf(report, "%s: sent %llu, dropped %llu%s\n", o.iface.c_str(),
                   static_cast<unsigned long long>(live.sent), static_cast<unsigned long long>(live.send_dropped),
                   live.interrupted ? " (interrupted)" : "");
  }
}

void register_simulate(CLI::App& app, Outcome& /*outcome: success or an exception*/) {
  auto options = std::make_shared<SimulateOptions>();
  auto flags = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Simulate the sensor ECU (SENSOR_RAW) and, with --bench, an EOL bench's reference encoder (REF_ANGLE):\n"
      "to a SocketCAN interface in real time (--iface) and/or a log (candump, ASC or BLF) as fast as possible (--output).\n"
      "Settings come from --config FILE (TOML, see sim/configs/simulate-*.toml), then the flags.");
  SimulateOptions& o = *options;
  Flags& f = *flags;
  cmd->add_option("--config", o.config_file, "the simulator's model file (TOML, sim/configs/simulate-*.toml)");
  cmd->add_option("--gateway-config", o.gateway_config,
                  "gateway configuration: write the layout its [gateway] dbc and [[sensor]] bindings read");
  f.dbc = cmd->add_option("--dbc", o.dbc, "DBC file (default: the gateway configuration's, else the embedded anglegw.dbc)");
  f.seed = cmd->add_option("--seed", o.seed, "random seed (default 1)");
  f.rate = cmd->add_option("--rate", o.rate_hz, "SENSOR_RAW rate in Hz (default 1000)")
      ->check(in_range(0.001, 100000));
  f.duration = cmd->add_option("--duration", o.duration_s, "simulated seconds (default 10)")
      ->check(in_range(0, 1e7));
  f.sensor = cmd->add_option("--sensor", o.sensor, "sensor 1 or 2 (selects SENSOR_RAW/REF_ANGLE or the _2 messages)")
      ->check(in_range(1, 2));
  cmd->add_option("--iface", o.iface, "send to this SocketCAN interface in real time");
  cmd->add_option("--output", o.output,
                  "write a log (-: stdout), as fast as possible: candump, or ASC/BLF for .asc/.blf names or --output-format");
  add_log_output_options(*cmd, o.log_flags, true);
  cmd->add_option("--log-iface", o.log_iface, "interface name written in the log (default vcan0)");
  f.epoch = cmd->add_option("--epoch", o.epoch_s,
                            "timestamp of t = 0 in seconds since 1970 (default 1700000000 for logs, now for --iface)")
      ->check(in_range(0, static_cast<double>(sim::kMaxEpochNs) * 1e-9));
  cmd->add_option("--truth", o.truth, "write the truth CSV: timestamp_s,angle_deg,x_raw,y_raw,temperature_c,...");
  cmd->add_flag("--json", o.json, "print the summary as one JSON line");
  f.motion = cmd->add_option("--motion", o.motion, "standstill|constant|sine|steps|random");
  f.start_deg = cmd->add_option("--start-deg", o.start_deg, "angle at t = 0 (deg)")
      ->check(in_range(-1e6, 1e6));
  f.speed = cmd->add_option("--speed", o.speed_deg_s, "constant motion speed (deg/s)")
      ->check(in_range(-1e6, 1e6));
  f.sweep_turns = cmd->add_option("--sweep-turns", o.sweep_turns, "sine sweep amplitude (turns, +-N)")
      ->check(in_range(-1e4, 1e4));
  f.sweep_period = cmd->add_option("--sweep-period", o.sweep_period_s, "sine sweep period (s)")
      ->check(in_range(0, 1e6));
  f.bench = cmd->add_option("--bench", o.bench, "EOL bench: none|stepping|continuous (adds REF_ANGLE)");
  f.positions = cmd->add_option("--positions", o.positions, "stepping bench: positions per turn")
      ->check(in_range(1, 1e6));
  f.dwell = cmd->add_option("--dwell", o.dwell_s, "stepping bench: rest at each position (s)")
      ->check(in_range(0, 1e6));
  f.move = cmd->add_option("--move", o.move_s, "stepping bench: move time between positions (s)")
      ->check(in_range(0, 1e6));
  f.bench_speed = cmd->add_option("--bench-speed", o.bench_speed_deg_s, "continuous bench: speed (deg/s)")
      ->check(in_range(-1e6, 1e6));
  f.ref_departure_frame =
      cmd->add_option("--ref-departure-frame", o.ref_departure_frame,
                      "stepping bench: on (default) sends REF_ANGLE at once when the table starts moving; off sends "
                      "only cyclically and on arrival, as many real encoders do")
          ->check(CLI::IsMember({"on", "off"}));
  f.noise = cmd->add_option("--noise", o.noise, "white noise sigma (counts)")
      ->check(in_range(0, 1e5));
  f.adc_bits = cmd->add_option("--adc-bits", o.adc_bits, "ADC resolution, 2..16 bits")
      ->check(in_range(2, 16));
  f.offset_x = cmd->add_option("--offset-x", o.offset_x, "X offset (counts)")
      ->check(in_range(-1e6, 1e6));
  f.offset_y = cmd->add_option("--offset-y", o.offset_y, "Y offset (counts)")
      ->check(in_range(-1e6, 1e6));
  f.amplitude_x = cmd->add_option("--amplitude-x", o.amplitude_x, "X amplitude (counts)")
      ->check(in_range(0, 1e6));
  f.amplitude_y = cmd->add_option("--amplitude-y", o.amplitude_y, "Y amplitude (counts)")
      ->check(in_range(0, 1e6));
  f.phase_x = cmd->add_option("--phase-x", o.phase_x, "phi_x (deg)")
      ->check(in_range(-360, 360));
  f.phase_y = cmd->add_option("--phase-y", o.phase_y, "phi_y (deg); delta-phi = phi_y - phi_x")
      ->check(in_range(-360, 360));
  f.temperature = cmd->add_option("--temperature", o.temperature_c, "constant temperature (degC)")
      ->check(in_range(-273.15, 1000));
  cmd->add_option("--fault", o.faults,
                  "inject a fault: KIND@AT[:COUNT][/EVERY[*N]], KIND one of bad_crc, counter_gap, repeated, dropped,\n"
                  "stuck, saturated, magnet_loss (repeatable)");
  cmd->callback([options, flags]() { run_simulate(*options, *flags); });
}

const CommandRegistration registration(30, &register_simulate);

}  // namespace
}  // namespace anglegw::cli
