// Shared set-up of the bench-log commands (calibrate, report).

#include "bench_log_input.hpp"

#include <cmath>
#include <stdexcept>

#include "anglegw/config/gateway_config.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {

void add_binding_options(CLI::App& command, BindingFlags& flags) {
  command.add_option("--config", flags.config,
                     "gateway configuration whose [gateway] dbc and [[sensor]] role bindings the bench speaks");
  command.add_option("--dbc", flags.dbc, "DBC file (default: the configuration's, else the embedded anglegw.dbc)");
}

SensorRoles resolve_sensor_roles(const BindingFlags& flags, int sensor) {
  config::GatewayConfig gateway_config;
  gateway_config.sensors.front().number = sensor;
  if (!flags.config.empty()) {
    auto loaded = config::load_config(flags.config, gateway_config);
    if (!loaded) throw CliError(loaded.error());
    gateway_config = std::move(loaded.value());
  }
  if (!flags.dbc.empty()) gateway_config.dbc_path = flags.dbc;
  auto binding = config::bind(gateway_config);
  if (!binding) throw CliError(binding.error());
  SensorRoles out;
  out.binding = std::move(binding.value());
  out.roles = out.binding.roles(sensor);
  if (out.roles == nullptr)
    throw CliError(Error::usage(flags.config + ": no enabled [[sensor]] with number = " + std::to_string(sensor)));
  for (const auto& configured : gateway_config.sensors)
    if (configured.number == sensor) out.unit_id = configured.unit_id;
  return out;
}

void add_pairing_options(CLI::App& command, PairingFlags& flags) {
  command.add_option("--bench", flags.bench, "auto (default), stepping or continuous")
      ->check(CLI::IsMember({"auto", "stepping", "continuous"}));
  command.add_option("--pairing-window", flags.window_ms,
                     "stepping: largest age of the in-position REF_ANGLE frame, ms (default 20)")
      ->check(in_range(0, 60000));
  command.add_option("--ref-latency", flags.latency_ms,
                     "continuous: REF_ANGLE reports the angle this many ms late (default 0)")
      ->check(in_range(0, 60000));
  command.add_option("--max-ref-gap", flags.max_gap_ms,
                     "continuous: largest gap between two REF_ANGLE frames to interpolate, ms (default 50)")
      ->check(in_range(0, 60000));
}

eol::PairingOptions pairing_options(const PairingFlags& flags) {
  eol::PairingOptions options;
  options.bench = flags.bench == "stepping"     ? eol::BenchKind::kStepping
                  : flags.bench == "continuous" ? eol::BenchKind::kContinuous
                                                : eol::BenchKind::kAuto;
  options.window_ms = flags.window_ms;
  options.latency_ms = flags.latency_ms;
  options.max_gap_ms = flags.max_gap_ms;
  return options;
}

void add_adc_range_option(CLI::App& command, std::string& text) {
  command.add_option("--adc-range", text,
                     "the ADC's rails MIN,MAX in counts: samples at or near them are counted as saturated and not used "
                     "(default: the X_RAW/Y_RAW signal ranges of the DBC)");
}

std::optional<calib::AdcRange> adc_range(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const auto comma = text.find(',');
  calib::AdcRange range;
  try {
    if (comma == std::string::npos) throw std::invalid_argument(text);
    std::size_t used_min = 0, used_max = 0;
    range.min = std::stod(text.substr(0, comma), &used_min);
    range.max = std::stod(text.substr(comma + 1), &used_max);
    if (used_min != comma || used_max != text.size() - comma - 1) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    throw CliError(Error::usage("--adc-range: '" + text + "' is not MIN,MAX (counts)"));
  }
  if (!std::isfinite(range.min) || !std::isfinite(range.max) || !(range.max > range.min))
    throw CliError(Error::usage("--adc-range: MIN must be below MAX, both finite"));
  return range;
}

}  // namespace anglegw::cli
