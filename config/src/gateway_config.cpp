#include "anglegw/config/gateway_config.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "anglegw/config/toml_reader.hpp"

namespace anglegw::config {
namespace {

void read_sensor(TomlReader& reader, const toml::table& table, SensorConfig& sensor) {
  reader.check_keys(table, "sensor",
                    {"number", "enabled", "roles", "e2e", "mode", "cycle_ms", "stale_timeout_cycles",
                     "input_cycle_ms", "rate_window_ms", "max_rate_deg_s", "step_tolerance_deg", "stuck_frames",
                     "radius_min", "radius_max", "default_temperature_c", "online", "online_persist_interval_s",
                     "commands_enabled", "set_zero_max_rate_deg_s", "input_error_hold_ms", "counter_max_delta",
                     "turn_unknown_policy", "status_cycle_ms", "params_cycle_ms"});
  reader.read(table, "number", sensor.number, Range::closed(1, 2));
  reader.read(table, "enabled", sensor.enabled);
  reader.read(table, "roles", sensor.roles);
  reader.read(table, "e2e", sensor.e2e);
  reader.read_enum(table, "mode", sensor.mode, {{"event", OutputMode::kEvent}, {"cyclic", OutputMode::kCyclic}});
  reader.read(table, "cycle_ms", sensor.cycle_ms);
  reader.read(table, "stale_timeout_cycles", sensor.stale_timeout_cycles);
  reader.read(table, "input_cycle_ms", sensor.input_cycle_ms);
  reader.read(table, "rate_window_ms", sensor.rate_window_ms);
  reader.read(table, "max_rate_deg_s", sensor.max_rate_deg_s, Range::open_closed(0, 1e9));
  reader.read(table, "step_tolerance_deg", sensor.step_tolerance_deg);
  reader.read(table, "stuck_frames", sensor.stuck_frames);
  reader.read(table, "radius_min", sensor.radius_min);
  reader.read(table, "radius_max", sensor.radius_max);
  reader.read(table, "default_temperature_c", sensor.default_temperature_c);
  reader.read_enum(table, "online", sensor.online,
                   {{"rls", OnlineMethod::kRls}, {"minmax", OnlineMethod::kMinMax}, {"off", OnlineMethod::kOff}});
  reader.read(table, "online_persist_interval_s", sensor.online_persist_interval_s);
  reader.read(table, "commands_enabled", sensor.commands_enabled);
  reader.read(table, "set_zero_max_rate_deg_s", sensor.set_zero_max_rate_deg_s);
  reader.read(table, "input_error_hold_ms", sensor.input_error_hold_ms);
  reader.read(table, "counter_max_delta", sensor.counter_max_delta, Range::closed(1, 14));
  reader.read_enum(table, "turn_unknown_policy", sensor.turn_unknown_policy,
                   {{"hold", TurnUnknownPolicy::kHold}, {"reset", TurnUnknownPolicy::kReset}});
  reader.read(table, "status_cycle_ms", sensor.status_cycle_ms);
  reader.read(table, "params_cycle_ms", sensor.params_cycle_ms);
  if (!(sensor.radius_min > 0 && sensor.radius_min < sensor.radius_max)) {
    reader.fail(table, "radius_min must be > 0 and below radius_max");
  }
}

void read_gateway(TomlReader& reader, const toml::table& gateway, GatewayConfig& config) {
  reader.check_keys(gateway, "gateway",
                    {"dbc", "iface_in", "iface_out", "calib", "stats_interval_s", "log_level", "strict_dbc"});
  reader.read(gateway, "dbc", config.dbc_path);
  reader.read(gateway, "iface_in", config.iface_in);
  reader.read(gateway, "iface_out", config.iface_out);
  reader.read(gateway, "calib", config.calib_path);
  reader.read(gateway, "stats_interval_s", config.stats_interval_s);
  reader.read(gateway, "log_level", config.log_level);
  reader.read(gateway, "strict_dbc", config.strict_dbc);
}

void read_sensors(TomlReader& reader, const toml::table& root, GatewayConfig& config) {
  const toml::array* sensors = reader.array_of_tables(root, "sensor");
  if (sensors == nullptr) return;
  config.sensors.clear();
  for (const toml::node& element : *sensors) {
    SensorConfig sensor;
    sensor.number = static_cast<int>(config.sensors.size()) + 1;
    read_sensor(reader, *element.as_table(), sensor);
    config.sensors.push_back(sensor);
  }
  std::set<int> numbers;
  for (const auto& sensor : config.sensors) {
    if (!numbers.insert(sensor.number).second) {
      reader.fail(*root.get("sensor"), fmt::format("sensor {} configured twice", sensor.number));
    }
  }
}

}  // namespace

Result<GatewayConfig, Error> parse_config(std::string_view text, std::string_view name,
                                                const GatewayConfig& base) {
  TomlReader reader{std::string(name)};
  const auto root = reader.parse(text);
  if (!root) return unexpected(Error::bad_data(*reader.error()));
  GatewayConfig config = base;
  reader.check_keys(*root, "top level", {"gateway", "sensor"});
  if (const toml::table* gateway = reader.table(*root, "gateway")) read_gateway(reader, *gateway, config);
  read_sensors(reader, *root, config);
  if (reader.error()) return unexpected(Error::bad_data(*reader.error()));
  return config;
}

Result<GatewayConfig, Error> load_config(const std::filesystem::path& path, const GatewayConfig& base) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return unexpected(Error::io(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return unexpected(Error::io(fmt::format("{}: read error", path.string())));
  return parse_config(text.str(), path.string(), base);
}

}  // namespace anglegw::config
