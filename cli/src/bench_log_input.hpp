#pragma once
// What `calibrate` and `report` share: the gateway configuration they read the bench through
// (`--config`, `--dbc`), the sensor's resolved roles, the bench-pairing flags and the sensor's
// store path. Errors are CliErrors with the exit code they deserve.

#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>
#include <string>

#include "anglegw/calib/saturation.hpp"
#include "anglegw/config/binding.hpp"
#include "anglegw/eol/pairing.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::cli {

// --config FILE and --dbc FILE as the bench-log commands spell them.
struct BindingFlags {
  std::string config;  // gateway configuration: only [gateway] dbc and the [[sensor]] bindings matter
  std::string dbc;     // overrides the configuration's [gateway] dbc
};
void add_binding_options(CLI::App& command, BindingFlags& flags);

// The binding of `sensor`: the config file's (or the defaults') DBC and role tables. A config
// that does not list the sensor is an error; with no config file the sensor's default binding.
struct SensorRoles {
  config::Binding binding;  // keeps the DBCs alive: the roles point into them
  const protocol::ResolvedRoles* roles = nullptr;
  std::string unit_id;      // the config's [[sensor]] unit_id (empty: none)
};
[[nodiscard]] SensorRoles resolve_sensor_roles(const BindingFlags& flags, int sensor);

// --bench, --pairing-window, --ref-latency, --max-ref-gap as both commands spell them.
struct PairingFlags {
  std::string bench = "auto";
  double window_ms = 20.0, latency_ms = 0.0, max_gap_ms = 50.0;
};
void add_pairing_options(CLI::App& command, PairingFlags& flags);
[[nodiscard]] eol::PairingOptions pairing_options(const PairingFlags& flags);

// --adc-range MIN,MAX: the ADC's rails (default: each channel's DBC signal range).
void add_adc_range_option(CLI::App& command, std::string& text);
[[nodiscard]] std::optional<calib::AdcRange> adc_range(const std::string& text);

}  // namespace anglegw::cli
