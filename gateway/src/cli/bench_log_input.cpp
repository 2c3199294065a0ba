// Shared set-up of the bench-log commands (calibrate, report).

#include "bench_log_input.hpp"

#include "anglegw/gateway/config.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {

SensorRoles resolve_sensor_roles(const std::string& dbc_path, int sensor) {
  auto dbc = gateway::load_dbc(dbc_path, false);
  if (!dbc) throw CliError(kExitBadData, (dbc_path.empty() ? std::string("embedded dbc") : dbc_path) + ": " + dbc.error());
  gateway::SensorConfig config;
  config.number = sensor;
  auto map = gateway::build_role_map(config);
  if (!map) throw CliError(kExitBadData, map.error());
  SensorRoles out;
  out.dbc = std::move(dbc.value());
  const protocol::DbcSource sources[] = {{out.dbc->name, &out.dbc->database, &out.dbc->codec}};
  auto roles = protocol::ResolvedRoles::resolve(map.value(), sources);
  if (!roles) throw CliError(kExitBadData, roles.error());
  out.roles = std::make_unique<protocol::ResolvedRoles>(std::move(roles.value()));
  return out;
}

void add_pairing_options(CLI::App& command, PairingFlags& flags) {
  command.add_option("--bench", flags.bench, "auto (default), stepping or continuous")
      ->check(CLI::IsMember({"auto", "stepping", "continuous"}));
  command.add_option("--pairing-window", flags.window_ms,
                     "stepping: largest age of the in-position REF_ANGLE frame, ms (default 20)");
  command.add_option("--ref-latency", flags.latency_ms,
                     "continuous: REF_ANGLE reports the angle this many ms late (default 0)");
  command.add_option("--max-ref-gap", flags.max_gap_ms,
                     "continuous: largest gap between two REF_ANGLE frames to interpolate, ms (default 50)");
}

gateway::PairingOptions pairing_options(const PairingFlags& flags) {
  gateway::PairingOptions options;
  options.bench = flags.bench == "stepping"     ? gateway::BenchKind::kStepping
                  : flags.bench == "continuous" ? gateway::BenchKind::kContinuous
                                                : gateway::BenchKind::kAuto;
  options.window_ms = flags.window_ms;
  options.latency_ms = flags.latency_ms;
  options.max_gap_ms = flags.max_gap_ms;
  return options;
}

std::filesystem::path sensor_store_path(const std::string& calib, int sensor) {
  gateway::GatewayConfig config;
  config.calib_path = calib;
  return gateway::store_path_for(config, sensor);
}

}  // namespace anglegw::cli
