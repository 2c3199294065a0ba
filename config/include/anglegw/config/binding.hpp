#pragma once
// The one way to bind signals to meaning. From a gateway configuration (`[gateway] dbc` and each
// `[[sensor]]`'s `[sensor.roles]` / `[sensor.e2e]`) it loads the DBCs, once each, and resolves
// every enabled sensor's role map against them. `run`, `calibrate`, `report` and
// `simulate --gateway-config` all read and write frames through this binding, so an OEM layout
// configured once is spoken by every command.
//
//   auto binding = config::bind(gateway_config);              // Result<Binding, Error>
//   const protocol::ResolvedRoles* roles = binding->roles(1);  // sensor 1, nullptr if not bound

#include <memory>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/dbc/loaded.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::config {

// The role map of a sensor: the shipped defaults for its number, then the config's overrides;
// without `own_frames` (iface_status = "") GW_STATUS, CALIB_PARAMS, CALIB_CMD, CALIB_ACK unbound.
[[nodiscard]] Result<protocol::RoleMap, Error> build_role_map(const SensorConfig& sensor, bool own_frames = true);

struct SensorBinding {
  int number = 1;
  std::unique_ptr<protocol::ResolvedRoles> roles;  // points into Binding::dbcs
};

struct Binding {
  std::vector<std::unique_ptr<dbc::LoadedDbc>> dbcs;  // the main DBC first
  std::vector<SensorBinding> sensors;                 // the enabled sensors, in config order
  std::vector<std::string> warnings;                  // the DBC parsers' warnings

  // nullptr when the sensor is not configured (or not enabled).
  [[nodiscard]] const protocol::ResolvedRoles* roles(int sensor_number) const noexcept;
};

// Loads and resolves every enabled sensor of `config`. Errors name the sensor and the key, e.g.
//   "sensor 1: roles.raw_x: ...", "sensor 2: role raw_x: signal 'X' not found in ...".
[[nodiscard]] Result<Binding, Error> bind(const GatewayConfig& config);
// The default binding of one sensor on an already loaded database (tests, the simulator's --dbc).
[[nodiscard]] Result<Binding, Error> bind_default(std::unique_ptr<dbc::LoadedDbc> dbc, int sensor_number);

}  // namespace anglegw::config
