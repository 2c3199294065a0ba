#include "anglegw/gateway/config.hpp"

#include <toml++/toml.h>

#include <fmt/format.h>

#include <limits>
#include <optional>
#include <set>

#include "toml_integer.hpp"

namespace anglegw::gateway {
namespace {

// Reads the TOML tables into the config, rejecting unknown keys so typos never pass silently.
class ConfigReader {
 public:
  explicit ConfigReader(std::string_view name) : name_(name) {}

  void fail(const toml::source_region& source, const std::string& message) {
    if (error_) return;
    error_ = fmt::format("{}:{}:{}: {}", name_, source.begin.line, source.begin.column, message);
  }
  void fail(const toml::node& node, const std::string& message) { fail(node.source(), message); }
  [[nodiscard]] const std::optional<std::string>& error() const { return error_; }

  void check_keys(const toml::table& table, std::string_view section, std::initializer_list<std::string_view> keys) {
    const std::set<std::string_view> known(keys);
    for (const auto& [key, node] : table) {
      (void)node;
      if (!known.contains(key.str())) fail(key.source(), fmt::format("unknown key '{}' in [{}]", key.str(), section));
    }
  }

  void read(const toml::table& table, std::string_view key, std::string& out) {
    if (const auto* node = table.get(key)) {
      if (auto value = node->value<std::string>()) out = *value;
      else fail(*node, fmt::format("'{}' must be a string", key));
    }
  }
  void read(const toml::table& table, std::string_view key, double& out) {
    if (const auto* node = table.get(key)) {
      if (auto value = node->value<double>()) out = *value;
      else fail(*node, fmt::format("'{}' must be a number", key));
    }
  }
  void read(const toml::table& table, std::string_view key, bool& out) {
    if (const auto* node = table.get(key)) {
      if (auto value = node->value<bool>()) out = *value;
      else fail(*node, fmt::format("'{}' must be true or false", key));
    }
  }
  void read(const toml::table& table, std::string_view key, int& out) {
    if (const auto* node = table.get(key)) {
      const auto value = integer_of(*node);
      if (value && *value >= std::numeric_limits<int>::min() && *value <= std::numeric_limits<int>::max())
        out = static_cast<int>(*value);
      else
        fail(*node, fmt::format("'{}' must be an integer", key));
    }
  }
  template <typename Enum>
  void read_enum(const toml::table& table, std::string_view key, Enum& out,
                 std::initializer_list<std::pair<std::string_view, Enum>> choices) {
    const auto* node = table.get(key);
    if (!node) return;
    const auto value = node->value<std::string>();
    if (value) {
      for (const auto& [text, choice] : choices) {
        if (*value == text) {
          out = choice;
          return;
        }
      }
    }
    std::string names;
    for (const auto& choice : choices) names += (names.empty() ? "" : ", ") + std::string(choice.first);
    fail(*node, fmt::format("'{}' must be one of {}", key, names));
  }
  void read_string_map(const toml::table& table, std::string_view key, std::map<std::string, std::string>& out) {
    const auto* node = table.get(key);
    if (!node) return;
    const auto* sub = node->as_table();
    if (!sub) return fail(*node, fmt::format("'{}' must be a table", key));
    for (const auto& [name, value] : *sub) {
      if (auto text = value.value<std::string>()) out[std::string(name.str())] = *text;
      else fail(value, fmt::format("'{}.{}' must be a string", key, name.str()));
    }
  }

  void read_sensor(const toml::table& table, SensorConfig& sensor) {
    check_keys(table, "sensor",
               {"number", "enabled", "roles", "e2e", "mode", "cycle_ms", "stale_timeout_cycles", "input_cycle_ms",
                "rate_window_ms", "max_rate_deg_s", "step_tolerance_deg", "stuck_frames", "radius_min", "radius_max",
                "default_temperature_c", "online", "online_persist_interval_s", "commands_enabled",
                "set_zero_max_rate_deg_s", "input_error_hold_ms", "counter_max_delta", "turn_unknown_policy",
                "status_cycle_ms", "params_cycle_ms"});
    read(table, "number", sensor.number);
    read(table, "enabled", sensor.enabled);
    read_string_map(table, "roles", sensor.roles);
    read_string_map(table, "e2e", sensor.e2e);
    read_enum(table, "mode", sensor.mode, {{"event", OutputMode::kEvent}, {"cyclic", OutputMode::kCyclic}});
    read(table, "cycle_ms", sensor.cycle_ms);
    read(table, "stale_timeout_cycles", sensor.stale_timeout_cycles);
    read(table, "input_cycle_ms", sensor.input_cycle_ms);
    read(table, "rate_window_ms", sensor.rate_window_ms);
    read(table, "max_rate_deg_s", sensor.max_rate_deg_s);
    read(table, "step_tolerance_deg", sensor.step_tolerance_deg);
    read(table, "stuck_frames", sensor.stuck_frames);
    read(table, "radius_min", sensor.radius_min);
    read(table, "radius_max", sensor.radius_max);
    read(table, "default_temperature_c", sensor.default_temperature_c);
    read_enum(table, "online", sensor.online,
              {{"rls", OnlineMethod::kRls}, {"minmax", OnlineMethod::kMinMax}, {"off", OnlineMethod::kOff}});
    read(table, "online_persist_interval_s", sensor.online_persist_interval_s);
    read(table, "commands_enabled", sensor.commands_enabled);
    read(table, "set_zero_max_rate_deg_s", sensor.set_zero_max_rate_deg_s);
    read(table, "input_error_hold_ms", sensor.input_error_hold_ms);
    read(table, "counter_max_delta", sensor.counter_max_delta);
    read_enum(table, "turn_unknown_policy", sensor.turn_unknown_policy,
              {{"hold", TurnUnknownPolicy::kHold}, {"reset", TurnUnknownPolicy::kReset}});
    read(table, "status_cycle_ms", sensor.status_cycle_ms);
    read(table, "params_cycle_ms", sensor.params_cycle_ms);
    if (sensor.number != 1 && sensor.number != 2) {
      if (const auto* node = table.get("number")) fail(*node, "'number' must be 1 or 2");
    }
    if (!(sensor.radius_min > 0 && sensor.radius_min < sensor.radius_max)) {
      fail(table, "radius_min must be > 0 and below radius_max");
    }
    if (!(sensor.max_rate_deg_s > 0)) fail(table, "max_rate_deg_s must be > 0");
    if (sensor.counter_max_delta < 1 || sensor.counter_max_delta > 14) fail(table, "counter_max_delta must be 1..14");
  }

 private:
  std::string name_;
  std::optional<std::string> error_;
};

}  // namespace

Result<GatewayConfig, ConfigError> parse_config(std::string_view text, std::string_view name,
                                                const GatewayConfig& base) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& error) {
    const auto& source = error.source();
    return unexpected(ConfigError{fmt::format("{}:{}:{}: {}", name, source.begin.line, source.begin.column,
                                              error.description())});
  }
  GatewayConfig config = base;
  ConfigReader reader(name);
  reader.check_keys(root, "top level", {"gateway", "sensor"});
  if (const auto* gateway = root["gateway"].as_table()) {
    reader.check_keys(*gateway, "gateway",
                      {"dbc", "iface_in", "iface_out", "calib", "stats_interval_s", "log_level", "strict_dbc"});
    reader.read(*gateway, "dbc", config.dbc_path);
    reader.read(*gateway, "iface_in", config.iface_in);
    reader.read(*gateway, "iface_out", config.iface_out);
    reader.read(*gateway, "calib", config.calib_path);
    reader.read(*gateway, "stats_interval_s", config.stats_interval_s);
    reader.read(*gateway, "log_level", config.log_level);
    reader.read(*gateway, "strict_dbc", config.strict_dbc);
  }
  if (const auto* node = root.get("sensor")) {
    const auto* sensors = node->as_array();
    if (!sensors) {
      reader.fail(*node, "'sensor' must be an array of tables: write [[sensor]]");
    } else {
      config.sensors.clear();
      for (const auto& element : *sensors) {
        const auto* table = element.as_table();
        if (!table) {
          reader.fail(element, "each [[sensor]] must be a table");
          continue;
        }
        SensorConfig sensor;
        sensor.number = static_cast<int>(config.sensors.size()) + 1;
        reader.read_sensor(*table, sensor);
        config.sensors.push_back(sensor);
      }
      std::set<int> numbers;
      for (const auto& sensor : config.sensors) {
        if (!numbers.insert(sensor.number).second) reader.fail(*node, fmt::format("sensor {} configured twice", sensor.number));
      }
    }
  }
  if (reader.error()) return unexpected(ConfigError{*reader.error()});
  return config;
}

Result<GatewayConfig, ConfigError> load_config(const std::filesystem::path& path, const GatewayConfig& base) {
  std::string text;
  {
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (!file) return unexpected(ConfigError{fmt::format("{}: cannot open", path.string())});
    char buffer[4096];
    std::size_t count = 0;
    while ((count = std::fread(buffer, 1, sizeof buffer, file)) > 0) text.append(buffer, count);
    std::fclose(file);
  }
  return parse_config(text, path.string(), base);
}

std::filesystem::path store_path_for(const GatewayConfig& config, int sensor_number) {
  std::filesystem::path path = config.calib_path;
  if (sensor_number == 1) return path;
  const std::string stem = path.stem().string();
  return path.replace_filename(fmt::format("{}.sensor{}{}", stem, sensor_number, path.extension().string()));
}

}  // namespace anglegw::gateway
