// anglegw run: the gateway daemon (live on SocketCAN) or its offline replay over a CAN log.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/gateway/live.hpp"
#include "anglegw/gateway/replay.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

struct RunFlags {
  std::string config_path;
  std::optional<std::string> dbc, iface_in, iface_out, calib, command_key, mode, online, log_level;
  std::vector<int> sensors;
  std::string replay, output = "-";
  bool merge = false;
  LogFlags log;
  double stats_s = 0.0;
  double duration_s = 0.0;
  bool no_persist = false;
  bool accept_foreign_store = false;
};

// Embedded defaults, then the file, then the flags (two passes, so SIGHUP re-applies the flags).
Result<config::GatewayConfig, Error> resolve_config(const RunFlags& flags) {
  config::GatewayConfig config;
  if (!flags.config_path.empty()) {
    auto loaded = config::load_config(flags.config_path, config);
    if (!loaded) return unexpected(loaded.error());
    config = loaded.value();
  }
  if (flags.dbc) config.dbc_path = *flags.dbc;
  if (flags.iface_in) config.iface_in = *flags.iface_in;
  if (flags.iface_out) config.iface_out = *flags.iface_out;
  if (flags.calib) config.calib_path = *flags.calib;
  if (flags.command_key) config.command_key_file = *flags.command_key;
  if (flags.log_level) config.log_level = *flags.log_level;
  config.accept_foreign_store = flags.accept_foreign_store;
  if (flags.stats_s > 0) config.stats_interval_s = flags.stats_s;
  if (!flags.sensors.empty()) {
    std::vector<config::SensorConfig> selected;
    for (int number : flags.sensors) {
      config::SensorConfig sensor;
      sensor.number = number;
      for (const auto& configured : config.sensors)
        if (configured.number == number) sensor = configured;
      sensor.enabled = true;
      selected.push_back(sensor);
    }
    config.sensors = selected;
  }
  for (auto& sensor : config.sensors) {
    if (flags.mode) sensor.mode = *flags.mode == "cyclic" ? config::OutputMode::kCyclic : config::OutputMode::kEvent;
    if (flags.online) {
      sensor.online = *flags.online == "off"      ? config::OnlineMethod::kOff
                      : *flags.online == "minmax" ? config::OnlineMethod::kMinMax
                                                  : config::OnlineMethod::kRls;
    }
  }
  return config;
}

void setup_logging(const std::string& level) {
  auto logger = spdlog::stderr_color_mt("anglegw");
  logger->set_pattern("anglegw: [%l] %v");
  logger->set_level(spdlog::level::from_str(level));
  spdlog::set_default_logger(logger);
}

void run_command(const RunFlags& flags) {
  auto config = resolve_config(flags);
  if (!config) throw CliError(config.error());
  const bool replay = !flags.replay.empty();
  if (spdlog::get("anglegw") == nullptr) setup_logging(config->log_level);
  auto log = [](const std::string& message, bool error) {
    if (error) spdlog::warn("{}", message);
    else spdlog::info("{}", message);
  };
  // Replays never write the store unless asked (a bench's store must not change by analysis).
  auto gw = gateway::Gateway::create(config.value(), log, !flags.no_persist && !replay);
  if (!gw) throw CliError(gw.error());

  if (replay) {
    gateway::ReplayOptions options;
    options.input_path = flags.replay;
    options.output_path = flags.output;
    options.iface_out = config->iface_out;
    options.merge = flags.merge;
    options.read = log_read_options(flags.log);
    options.write = log_write_options(flags.log);
    auto summary = gateway::run_replay(*gw.value(), options);
    if (!summary) throw cli_error(summary.error(), "replay");
    for (const auto& error : summary->first_errors) spdlog::warn("{}", error);
    for (const auto& note : summary->first_time_notes) spdlog::warn("replay: {}", note);
    if (summary->time_jumps > 0 || summary->backward_timestamps > 0)
      spdlog::warn("replay: {} time jumps forward, {} records dated before the previous one", summary->time_jumps,
                   summary->backward_timestamps);
    // Skipped records and lines are never silent: the count goes out at warning level.
    const auto level = summary->malformed_lines > 0 || summary->skipped_lines > 0 ? spdlog::level::warn : spdlog::level::info;
    spdlog::log(level, "replay: {}: {}; {} output frames", flags.replay, summary->input_summary, summary->output_frames);
    if (summary->clamped_outputs > 0)
      spdlog::warn("replay: {} output frames earlier than the output log's start were written at its start",
                   summary->clamped_outputs);
    if (flags.stats_s > 0) std::printf("%s\n", gw.value()->stats_json(0).c_str());
    return;
  }
  gateway::LiveOptions options;
  options.duration_s = flags.duration_s;
  options.reload_config = [flags]() { return resolve_config(flags); };
  auto summary = gateway::run_live(*gw.value(), options);
  if (!summary) throw CliError(summary.error());
  spdlog::info("stopped: {} frames received, {} sent, {} dropped", summary->received, summary->sent,
               summary->dropped);
}

void register_run(CLI::App& app, Outcome& /*outcome: success or an exception*/) {
  auto flags = std::make_shared<RunFlags>();
  CLI::App* run = app.add_subcommand(
      "run",
      "Run the gateway: sensor frames in, calibrated ANGLE_OUT frames out. With no arguments: the embedded "
      "anglegw.dbc, vcan0 in and out, sensor 1, store ./anglegw-calib.json. With --replay: the same pipeline "
      "over a CAN log (candump, Vector ASC or BLF), as fast as it can.");
  run->add_option("--config", flags->config_path, "TOML configuration (configs/gateway.toml documents every key)");
  run->add_option("--dbc", flags->dbc, "DBC file (default: the embedded anglegw.dbc)");
  run->add_option("--iface-in", flags->iface_in, "interface the sensor frames arrive on (default vcan0)");
  run->add_option("--iface-out", flags->iface_out, "interface the gateway sends on (default vcan0)");
  run->add_option("--calib", flags->calib, "calibration store of sensor 1 (default ./anglegw-calib.json)");
  run->add_option("--command-key", flags->command_key,
                  "key file of the authenticated commands ([gateway] command_key_file; none: commands refused)");
  run->add_option("--sensor", flags->sensors, "sensor(s) to serve, 1 and/or 2 (repeatable)")
      ->check(CLI::Range(1, 2));
  run->add_option("--mode", flags->mode, "ANGLE_OUT mode: event (one per input frame) or cyclic")
      ->check(CLI::IsMember({"event", "cyclic"}));
  run->add_option("--online", flags->online, "online adaptation: rls, minmax or off")
      ->check(CLI::IsMember({"rls", "minmax", "off"}));
  run->add_option("--replay", flags->replay,
                  "replay this log (candump, ASC or BLF, recognised from the content) instead of reading a socket "
                  "('-' = stdin)");
  run->add_option("--output", flags->output,
                  "replay: write the output frames to this log ('-' = stdout; .asc and .blf names write those formats)");
  run->add_flag("--merge", flags->merge, "replay: write the input frames too");
  add_log_input_options(*run, flags->log);
  add_log_output_options(*run, flags->log, false);
  run->add_option("--stats", flags->stats_s, "print counters as one JSON line every S seconds")
      ->check(in_range(0, config::kMaxStatsIntervalS));
  run->add_option("--duration", flags->duration_s, "live: stop after S seconds")
      ->check(in_range(0, gateway::kMaxLiveDurationS));
  run->add_flag("--no-persist", flags->no_persist, "never write the calibration store");
  run->add_flag("--accept-foreign-store", flags->accept_foreign_store,
                "use a store whose unit_id is another sensor unit's than [[sensor]] unit_id (with a warning)");
  run->add_option("--log-level", flags->log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  run->callback([flags]() { run_command(*flags); });
}

const CommandRegistration kRegistration{10, &register_run};

}  // namespace
}  // namespace anglegw::cli
