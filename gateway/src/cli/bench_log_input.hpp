#pragma once
// What `calibrate` and `report` share: one sensor's roles resolved on a DBC, the bench-pairing
// flags, and the sensor's store path. Errors are CliErrors with the exit code they deserve.

#include <CLI/CLI.hpp>

#include <filesystem>
#include <memory>
#include <string>

#include "anglegw/gateway/eol_pairing.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::cli {

// The DBC (kept alive: the roles point into it) and the sensor's resolved roles.
struct SensorRoles {
  std::unique_ptr<gateway::LoadedDbc> dbc;
  std::unique_ptr<protocol::ResolvedRoles> roles;
};
[[nodiscard]] SensorRoles resolve_sensor_roles(const std::string& dbc_path, int sensor);

// --bench, --pairing-window, --ref-latency, --max-ref-gap as both commands spell them.
struct PairingFlags {
  std::string bench = "auto";
  double window_ms = 20.0, latency_ms = 0.0, max_gap_ms = 50.0;
};
void add_pairing_options(CLI::App& command, PairingFlags& flags);
[[nodiscard]] gateway::PairingOptions pairing_options(const PairingFlags& flags);

// The store of `sensor` for --calib PATH (sensor 2: <stem>.sensor2<ext>).
[[nodiscard]] std::filesystem::path sensor_store_path(const std::string& calib, int sensor);

}  // namespace anglegw::cli
