#include "anglegw/config/gateway_config.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "anglegw/config/toml_reader.hpp"

namespace anglegw::config {
namespace {

// Every numeric key of a [[sensor]] with its range: the TOML reader checks a file against it
// (file:line:col), validate() any SensorConfig however it was made (flags, code).
struct DoubleKey {
  std::string_view name;
  double SensorConfig::*member;
  Range range;
};
struct IntKey {
  std::string_view name;
  int SensorConfig::*member;
  Range range;
};
constexpr double kMaxPeriodMs = 60'000.0;  // a minute: longer is no cycle of a CAN frame
const DoubleKey kDoubleKeys[] = {
    {"cycle_ms", &SensorConfig::cycle_ms, Range::closed(0, kMaxPeriodMs)},
    {"stale_timeout_cycles", &SensorConfig::stale_timeout_cycles, Range::open_closed(0, 1000)},
    {"input_cycle_ms", &SensorConfig::input_cycle_ms, Range::closed(0, kMaxPeriodMs)},
    {"rate_window_ms", &SensorConfig::rate_window_ms, Range::open_closed(0, 10'000)},
    {"max_rate_deg_s", &SensorConfig::max_rate_deg_s, Range::open_closed(0, 1e9)},
    {"step_tolerance_deg", &SensorConfig::step_tolerance_deg, Range::closed(0, 360)},
    {"radius_min", &SensorConfig::radius_min, Range::open_closed(0, 100)},
    {"radius_max", &SensorConfig::radius_max, Range::open_closed(0, 100)},
    {"default_temperature_c", &SensorConfig::default_temperature_c, Range::closed(-273.15, 1000)},
    {"online_persist_interval_s", &SensorConfig::online_persist_interval_s, Range::closed(10, 86'400)},
    {"set_zero_max_rate_deg_s", &SensorConfig::set_zero_max_rate_deg_s, Range::closed(0, 1e9)},
    {"input_error_hold_ms", &SensorConfig::input_error_hold_ms, Range::closed(0, 1e7)},
    {"status_cycle_ms", &SensorConfig::status_cycle_ms, Range::closed(0, kMaxPeriodMs)},
    {"params_cycle_ms", &SensorConfig::params_cycle_ms, Range::closed(0, kMaxPeriodMs)},
};
const IntKey kIntKeys[] = {
    {"number", &SensorConfig::number, Range::closed(1, kMaxSensors)},
    {"stuck_frames", &SensorConfig::stuck_frames, Range::closed(0, 1'000'000)},
    {"counter_max_delta", &SensorConfig::counter_max_delta, Range::closed(1, 14)},
};
constexpr std::string_view kRadiusOrder = "radius_min must be below radius_max";

void read_sensor(TomlReader& reader, const toml::table& table, SensorConfig& sensor) {
  reader.check_keys(table, "sensor",
                    {"number", "enabled", "roles", "e2e", "mode", "cycle_ms", "stale_timeout_cycles",
                     "input_cycle_ms", "rate_window_ms", "max_rate_deg_s", "step_tolerance_deg", "stuck_frames",
                     "radius_min", "radius_max", "default_temperature_c", "online", "online_persist_interval_s",
                     "commands_enabled", "set_zero_max_rate_deg_s", "input_error_hold_ms", "counter_max_delta",
                     "turn_unknown_policy", "restore_turn_after_clean_stop", "status_cycle_ms", "params_cycle_ms"});
  for (const IntKey& key : kIntKeys) reader.read(table, key.name, sensor.*key.member, key.range);
  for (const DoubleKey& key : kDoubleKeys) reader.read(table, key.name, sensor.*key.member, key.range);
  reader.read(table, "enabled", sensor.enabled);
  reader.read(table, "roles", sensor.roles);
  reader.read(table, "e2e", sensor.e2e);
  reader.read_enum(table, "mode", sensor.mode, {{"event", OutputMode::kEvent}, {"cyclic", OutputMode::kCyclic}});
  reader.read_enum(table, "online", sensor.online,
                   {{"rls", OnlineMethod::kRls}, {"minmax", OnlineMethod::kMinMax}, {"off", OnlineMethod::kOff}});
  reader.read(table, "commands_enabled", sensor.commands_enabled);
  reader.read(table, "restore_turn_after_clean_stop", sensor.restore_turn_after_clean_stop);
  reader.read_enum(table, "turn_unknown_policy", sensor.turn_unknown_policy,
                   {{"hold", TurnUnknownPolicy::kHold}, {"reset", TurnUnknownPolicy::kReset}});
  if (!(sensor.radius_min < sensor.radius_max)) reader.fail(table, kRadiusOrder);
}

constexpr Range kStatsInterval = Range::closed(0, 86'400);

void read_gateway(TomlReader& reader, const toml::table& gateway, GatewayConfig& config) {
  reader.check_keys(gateway, "gateway",
                    {"dbc", "iface_in", "iface_out", "calib", "stats_interval_s", "log_level", "strict_dbc"});
  reader.read(gateway, "dbc", config.dbc_path);
  reader.read(gateway, "iface_in", config.iface_in);
  reader.read(gateway, "iface_out", config.iface_out);
  reader.read(gateway, "calib", config.calib_path);
  reader.read(gateway, "stats_interval_s", config.stats_interval_s, kStatsInterval);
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

Result<void, Error> validate(const SensorConfig& sensor) {
  const auto fail = [&sensor](std::string_view key, const Range& range) {
    return unexpected(Error::bad_data(fmt::format("sensor {}: '{}' must be {}", sensor.number, key, range.describe())));
  };
  for (const IntKey& key : kIntKeys) {
    if (!key.range.contains(sensor.*key.member)) return fail(key.name, key.range);
  }
  for (const DoubleKey& key : kDoubleKeys) {
    if (!std::isfinite(sensor.*key.member) || !key.range.contains(sensor.*key.member)) return fail(key.name, key.range);
  }
  if (!(sensor.radius_min < sensor.radius_max)) {
    return unexpected(Error::bad_data(fmt::format("sensor {}: {}", sensor.number, kRadiusOrder)));
  }
  return {};
}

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
