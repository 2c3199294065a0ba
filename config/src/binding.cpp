#include "anglegw/config/binding.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace anglegw::config {
namespace {

std::vector<protocol::DbcSource> sources_of(const std::vector<std::unique_ptr<dbc::LoadedDbc>>& dbcs) {
  std::vector<protocol::DbcSource> sources;
  for (const auto& dbc : dbcs) sources.push_back({dbc->name, &dbc->database, &dbc->codec});
  return sources;
}

// DBCs named by the roles (OEM output messages) load beside the main one, once each.
Result<void, Error> load_referenced(const protocol::RoleMap& map, bool strict, Binding& binding) {
  for (const std::string& name : protocol::referenced_dbcs(map)) {
    const bool loaded = std::any_of(binding.dbcs.begin(), binding.dbcs.end(),
                                    [&](const auto& dbc) { return dbc->name == name; });
    if (loaded) continue;
    auto extra = dbc::load_dbc(name, strict, &binding.warnings);
    if (!extra) return unexpected(extra.error());
    binding.dbcs.push_back(std::move(extra.value()));
  }
  return {};
}

Result<void, Error> bind_sensor(const SensorConfig& sensor, const protocol::RoleMap& map, Binding& binding) {
  const auto sources = sources_of(binding.dbcs);
  auto resolved = protocol::ResolvedRoles::resolve(map, sources);
  if (!resolved) return unexpected(resolved.error().with_context(fmt::format("sensor {}", sensor.number)));
  binding.sensors.push_back({sensor.number, std::make_unique<protocol::ResolvedRoles>(std::move(resolved.value()))});
  return {};
}

}  // namespace

Result<protocol::RoleMap, Error> build_role_map(const SensorConfig& sensor, bool own_frames) {
  protocol::RoleMap map = protocol::default_role_map(sensor.number);
  for (const auto& [key, spec] : sensor.roles) {
    if (auto applied = protocol::apply_role_spec(map, key, spec); !applied) {
      return unexpected(applied.error().with_context(fmt::format("sensor {}: roles.{}", sensor.number, key)));
    }
  }
  // iface_status = "": the gateway's own messages are unbound, so none is sent or read.
  if (!own_frames) {
    for (const char* slot : {"gw_status_message", "calib_params_message", "calib_ack_message", "calib_cmd_message"}) {
      if (auto applied = protocol::apply_role_spec(map, slot, ""); !applied) return unexpected(applied.error());
    }
  }
  for (const auto& [key, spec] : sensor.e2e) {
    if (auto applied = protocol::apply_e2e_spec(map, key, spec); !applied) {
      return unexpected(applied.error().with_context(fmt::format("sensor {}: e2e.{}", sensor.number, key)));
    }
  }
  return map;
}

const protocol::ResolvedRoles* Binding::roles(int sensor_number) const noexcept {
  for (const SensorBinding& sensor : sensors) {
    if (sensor.number == sensor_number) return sensor.roles.get();
  }
  return nullptr;
}

Result<Binding, Error> bind(const GatewayConfig& config) {
  Binding binding;
  auto main_dbc = dbc::load_dbc(config.dbc_path, config.strict_dbc, &binding.warnings);
  if (!main_dbc) return unexpected(main_dbc.error());
  binding.dbcs.push_back(std::move(main_dbc.value()));
  for (const SensorConfig& sensor : config.sensors) {
    if (!sensor.enabled) continue;
    auto map = build_role_map(sensor, sends_own_frames(config));
    if (!map) return unexpected(map.error());
    if (auto loaded = load_referenced(map.value(), config.strict_dbc, binding); !loaded) {
      return unexpected(loaded.error());
    }
    if (auto bound = bind_sensor(sensor, map.value(), binding); !bound) return unexpected(bound.error());
  }
  return binding;
}

Result<Binding, Error> bind_default(std::unique_ptr<dbc::LoadedDbc> dbc, int sensor_number) {
  Binding binding;
  binding.dbcs.push_back(std::move(dbc));
  SensorConfig sensor;
  sensor.number = sensor_number;
  auto map = build_role_map(sensor);
  if (!map) return unexpected(map.error());
  if (auto bound = bind_sensor(sensor, map.value(), binding); !bound) return unexpected(bound.error());
  return binding;
}

}  // namespace anglegw::config
