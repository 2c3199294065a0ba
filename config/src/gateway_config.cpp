#include "anglegw/config/gateway_config.hpp"

#include "anglegw/common/unit_id.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include "anglegw/common/regular_file.hpp"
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
// A period: 0 (from the DBC's GenMsgCycleTime), else from 0.1 ms (an 8-byte classic frame takes
// ~0.11 ms at 1 Mbit/s: no bus carries a shorter cycle, and a timer that fires faster would only
// spin) to a minute (longer is no cycle of a CAN frame).
constexpr Range kPeriodMs = Range::zero_or(0.1, 60'000.0);
const DoubleKey kDoubleKeys[] = {
    {"cycle_ms", &SensorConfig::cycle_ms, kPeriodMs},
    {"stale_timeout_cycles", &SensorConfig::stale_timeout_cycles, Range::open_closed(0, 1000)},
    {"input_cycle_ms", &SensorConfig::input_cycle_ms, kPeriodMs},
    {"rate_window_ms", &SensorConfig::rate_window_ms, Range::open_closed(0, 10'000)},
    {"max_rate_deg_s", &SensorConfig::max_rate_deg_s, Range::open_closed(0, 1e9)},
    {"step_tolerance_deg", &SensorConfig::step_tolerance_deg, Range::closed(0, 360)},
    {"radius_min", &SensorConfig::radius_min, Range::open_closed(0, 100)},
    {"radius_max", &SensorConfig::radius_max, Range::open_closed(0, 100)},
    {"default_temperature_c", &SensorConfig::default_temperature_c, Range::closed(-273.15, 1000)},
    {"online_persist_interval_s", &SensorConfig::online_persist_interval_s, Range::closed(10, 86'400)},
    {"set_zero_max_rate_deg_s", &SensorConfig::set_zero_max_rate_deg_s, Range::closed(0, 1e9)},
    {"input_error_hold_ms", &SensorConfig::input_error_hold_ms, Range::closed(0, 1e7)},
    {"status_cycle_ms", &SensorConfig::status_cycle_ms, kPeriodMs},
    {"params_cycle_ms", &SensorConfig::params_cycle_ms, kPeriodMs},
};
const IntKey kIntKeys[] = {
    {"number", &SensorConfig::number, Range::closed(1, kMaxSensors)},
    {"stuck_frames", &SensorConfig::stuck_frames, Range::closed(0, 1'000'000)},
    {"counter_max_delta", &SensorConfig::counter_max_delta, Range::closed(1, 14)},
};
constexpr std::string_view kRadiusOrder = "radius_min must be below radius_max";
constexpr Range kAdcCounts = Range::closed(-1e9, 1e9);
constexpr std::string_view kUnitIdRule = "must be 1 to 32 of A-Z a-z 0-9 . _ -";
constexpr std::string_view kAdcPair = "adc_min and adc_max go together, adc_min below adc_max";

bool adc_pair_ok(const SensorConfig& sensor) {
  if (sensor.adc_min.has_value() != sensor.adc_max.has_value()) return false;
  return !sensor.adc_min || *sensor.adc_min < *sensor.adc_max;
}

void read_optional(TomlReader& reader, const toml::table& table, std::string_view key, std::optional<double>& out) {
  if (!table.contains(key)) return;
  double value = 0.0;
  reader.read(table, key, value, kAdcCounts);
  out = value;
}

void read_sensor(TomlReader& reader, const toml::table& table, SensorConfig& sensor) {
  reader.check_keys(table, "sensor",
                    {"number", "enabled", "roles", "e2e", "mode", "cycle_ms", "stale_timeout_cycles",
                     "input_cycle_ms", "rate_window_ms", "max_rate_deg_s", "step_tolerance_deg", "stuck_frames",
                     "radius_min", "radius_max", "adc_min", "adc_max", "default_temperature_c", "online", "online_persist_interval_s",
                     "commands_enabled", "set_zero_max_rate_deg_s", "input_error_hold_ms", "counter_max_delta",
                     "turn_unknown_policy", "restore_turn_after_clean_stop", "unit_id", "status_cycle_ms", "params_cycle_ms"});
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
  read_optional(reader, table, "adc_min", sensor.adc_min);
  read_optional(reader, table, "adc_max", sensor.adc_max);
  if (!adc_pair_ok(sensor)) reader.fail(table, kAdcPair);
  reader.read(table, "unit_id", sensor.unit_id);
  if (table.contains("unit_id") && !is_valid_unit_id(sensor.unit_id)) reader.fail_key(*table.get("unit_id"), "unit_id", kUnitIdRule);
}

constexpr Range kStatsIntervalRange = Range::closed(0, kMaxStatsIntervalS);

// A string key's check: the reason it is refused, or nothing.
using StringCheck = std::optional<std::string> (*)(std::string_view value);

std::optional<std::string> check_interface(std::string_view name) {
  if (name.empty() || name.size() > kMaxInterfaceName) return fmt::format("must be 1 to {} characters", kMaxInterfaceName);
  for (const char c : name) {
    if (c == '/' || c == ':' || c <= ' ' || c > '~') return "must be an interface name (no '/', ':', spaces or control characters)";
  }
  return std::nullopt;
}

std::optional<std::string> check_store_path(std::string_view path) {
  if (path.empty()) return "must name a file";
  return std::nullopt;
}

std::optional<std::string> check_log_level(std::string_view level) {
  for (const std::string_view known : kLogLevels)
    if (level == known) return std::nullopt;
  return "must be one of " + log_level_names();
}

// "" (not sent) or iface_out: a third interface for the gateway's own frames is not supported yet.
std::optional<std::string> check_iface_status(std::string_view value, std::string_view iface_out) {
  if (value.empty() || value == iface_out) return std::nullopt;
  if (const auto why = check_interface(value)) return why;
  return fmt::format("must be \"\" (the gateway's own frames not sent) or iface_out (\"{}\"): another interface for "
                     "them is not supported yet", iface_out);
}

struct StringKey {
  std::string_view name;
  std::string GatewayConfig::*member;
  StringCheck check;  // nullptr: any string
};
const StringKey kStringKeys[] = {
    {"dbc", &GatewayConfig::dbc_path, nullptr},  // empty: the embedded anglegw.dbc
    {"iface_in", &GatewayConfig::iface_in, check_interface},
    {"iface_out", &GatewayConfig::iface_out, check_interface},
    {"calib", &GatewayConfig::calib_path, check_store_path},
    {"command_key_file", &GatewayConfig::command_key_file, nullptr},  // empty: no key
    {"log_level", &GatewayConfig::log_level, check_log_level},
};

void read_gateway(TomlReader& reader, const toml::table& gateway, GatewayConfig& config) {
  reader.check_keys(gateway, "gateway",
                    {"dbc", "iface_in", "iface_out", "iface_status", "calib", "command_key_file", "stats_interval_s",
                     "log_level", "strict_dbc"});
  for (const StringKey& key : kStringKeys) {
    reader.read(gateway, key.name, config.*key.member);
    if (key.check == nullptr) continue;
    if (const auto why = key.check(config.*key.member); why && gateway.get(key.name) != nullptr)
      reader.fail_key(*gateway.get(key.name), key.name, *why);
  }
  reader.read(gateway, "stats_interval_s", config.stats_interval_s, kStatsIntervalRange);
  reader.read(gateway, "strict_dbc", config.strict_dbc);
  if (const toml::node* status = gateway.get("iface_status")) {
    std::string value;
    reader.read(gateway, "iface_status", value);
    if (const auto why = check_iface_status(value, config.iface_out)) reader.fail_key(*status, "iface_status", *why);
    config.iface_status = value;
  }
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
  for (const auto& bound : {sensor.adc_min, sensor.adc_max}) {
    if (bound && (!std::isfinite(*bound) || !kAdcCounts.contains(*bound)))
      return unexpected(Error::bad_data(fmt::format("sensor {}: adc_min and adc_max must be {}", sensor.number,
                                                    kAdcCounts.describe())));
  }
  if (!adc_pair_ok(sensor)) return unexpected(Error::bad_data(fmt::format("sensor {}: {}", sensor.number, kAdcPair)));
  if (!sensor.unit_id.empty() && !is_valid_unit_id(sensor.unit_id))
    return unexpected(Error::bad_data(fmt::format("sensor {}: 'unit_id' {}", sensor.number, kUnitIdRule)));
  return {};
}

std::string log_level_names() {
  std::string names;
  for (const std::string_view level : kLogLevels) names += (names.empty() ? "" : ", ") + std::string(level);
  return names;
}

Result<void, Error> validate(const GatewayConfig& config) {
  for (const StringKey& key : kStringKeys) {
    if (key.check == nullptr) continue;
    if (const auto why = key.check(config.*key.member))
      return unexpected(Error::bad_data(fmt::format("[gateway] '{}' {}", key.name, *why)));
  }
  if (config.iface_status) {
    if (const auto why = check_iface_status(*config.iface_status, config.iface_out))
      return unexpected(Error::bad_data(fmt::format("[gateway] 'iface_status' {}", *why)));
  }
  if (!std::isfinite(config.stats_interval_s) || !kStatsIntervalRange.contains(config.stats_interval_s))
    return unexpected(Error::bad_data("[gateway] 'stats_interval_s' must be " + kStatsIntervalRange.describe()));
  for (const SensorConfig& sensor : config.sensors) {
    if (auto valid = validate(sensor); !valid) return valid;
  }
  return {};
}

namespace {

// A relative path the file names is its folder's (`relative_to`), so a config runs from anywhere:
// [gateway] dbc and calib, and the <slot>_dbc roles of the sensors the file lists.
void resolve_file_paths(const toml::table& root, const std::filesystem::path& relative_to, GatewayConfig& config) {
  if (relative_to.empty()) return;
  const auto resolve = [&](std::string& path) {
    if (!path.empty() && std::filesystem::path(path).is_relative()) path = (relative_to / path).lexically_normal().string();
  };
  if (const toml::table* gateway = root["gateway"].as_table()) {
    if (gateway->contains("dbc")) resolve(config.dbc_path);
    if (gateway->contains("calib")) resolve(config.calib_path);
  }
  if (root.contains("sensor")) {
    for (auto& sensor : config.sensors)
      for (auto& [key, value] : sensor.roles)
        if (key.ends_with("_dbc")) resolve(value);
  }
}

}  // namespace

Result<GatewayConfig, Error> parse_config(std::string_view text, std::string_view name,
                                                const GatewayConfig& base, const std::filesystem::path& relative_to) {
  TomlReader reader{std::string(name)};
  const auto root = reader.parse(text);
  if (!root) return unexpected(Error::bad_data(*reader.error()));
  GatewayConfig config = base;
  reader.check_keys(*root, "top level", {"gateway", "sensor"});
  if (const toml::table* gateway = reader.table(*root, "gateway")) read_gateway(reader, *gateway, config);
  read_sensors(reader, *root, config);
  if (reader.error()) return unexpected(Error::bad_data(*reader.error()));
  resolve_file_paths(*root, relative_to, config);
  return config;
}

Result<GatewayConfig, Error> load_config(const std::filesystem::path& path, const GatewayConfig& base) {
  if (const auto what = not_a_regular_file(path))
    return unexpected(Error::io(fmt::format("{}: {}", path.string(), *what)));
  std::ifstream in(path, std::ios::binary);
  if (!in) return unexpected(Error::io(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return unexpected(Error::io(fmt::format("{}: read error", path.string())));
  const std::filesystem::path folder = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  return parse_config(text.str(), path.string(), base, folder);
}

}  // namespace anglegw::config
