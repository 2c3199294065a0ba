#pragma once
// The gateway's configuration model: embedded defaults, then a TOML file (`--config`), then
// command-line flags. Read by the one TOML reader (toml_reader.hpp); every key is documented in
// docs/configuration.md and configs/gateway.toml.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string_view>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"

namespace anglegw::config {

enum class OutputMode : std::uint8_t {
  kEvent,   // one ANGLE_OUT per received sensor frame (default)
  kCyclic,  // ANGLE_OUT at its GenMsgCycleTime with the latest value
};

enum class OnlineMethod : std::uint8_t { kOff, kRls, kMinMax };

// What the gateway does when it cannot trust the multi-turn count (see gateway/turn_tracker.hpp).
enum class TurnUnknownPolicy : std::uint8_t {
  kHold,   // stay unknown until SET_ZERO
  kReset,  // start again at turn 0, as on a first start (flagged once with TURN_UNKNOWN)
};

// Sensors a gateway serves at most (numbers 1 and 2; the shipped DBC has messages for both).
inline constexpr int kMaxSensors = 2;

struct SensorConfig {
  int number = 1;  // 1 or 2: selects the shipped DBC's message names (suffix _2 for sensor 2)
  bool enabled = true;
  // Role bindings that replace the defaults: role name -> "MESSAGE.SIGNAL" (see docs/configuration.md).
  std::map<std::string, std::string> roles;
  // E2E algorithm per role message ("crc8h2f", "none", ...); empty: from the DBC / defaults.
  std::map<std::string, std::string> e2e;

  OutputMode mode = OutputMode::kEvent;
  double cycle_ms = 0.0;              // cyclic mode period; 0: ANGLE_OUT's GenMsgCycleTime
  double stale_timeout_cycles = 3.0;  // input cycles without a valid frame before INPUT_STALE
  double input_cycle_ms = 0.0;        // 0: SENSOR_RAW's GenMsgCycleTime
  double rate_window_ms = 20.0;       // ANGLE_RATE: least-squares slope over this window
  double max_rate_deg_s = 2000.0;     // plausibility: larger steps raise SIGNAL_FAULT
  double step_tolerance_deg = 1.0;    // noise allowance on top of the max-rate step
  int stuck_frames = 100;             // x and y both unchanged this many frames: SIGNAL_FAULT; 0 off
  double radius_min = 0.6;            // corrected radius band (signal quality)
  double radius_max = 1.4;
  // The ADC's rails in counts (both or neither); unset: each raw signal's DBC range. Samples at or
  // within 0.1 % of a rail are SIGNAL_FAULT (clipped: off the model's curve), counted as saturated.
  std::optional<double> adc_min, adc_max;
  double default_temperature_c = 25.0;  // when the input has no temperature role
  OnlineMethod online = OnlineMethod::kRls;
  double online_persist_interval_s = 60.0;
  bool commands_enabled = true;
  double set_zero_max_rate_deg_s = 5.0;
  double input_error_hold_ms = 100.0;
  int counter_max_delta = 3;
  TurnUnknownPolicy turn_unknown_policy = TurnUnknownPolicy::kHold;
  // After a clean stop, take the stored turn when the angle is within ±90° of the one saved at
  // shutdown (assumes the shaft does not turn while the gateway is off). Never after an unclean stop.
  bool restore_turn_after_clean_stop = false;
  // The sensor unit this sensor is (1 to 32 of A-Z a-z 0-9 . _ -); its store must record the same
  // (calibrate --unit-id). Empty: not configured (a store without an identity loads, with a warning).
  std::string unit_id;
  double status_cycle_ms = 0.0;       // GW_STATUS period; 0: its GenMsgCycleTime
  double params_cycle_ms = 0.0;       // CALIB_PARAMS period; 0: its GenMsgCycleTime
};

// The log levels `log_level` and --log-level take (spdlog's names).
inline constexpr std::string_view kLogLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
[[nodiscard]] std::string log_level_names();  // "trace, debug, ..., off"
// Longest interface name Linux allows (IFNAMSIZ - 1).
inline constexpr std::size_t kMaxInterfaceName = 15;
// stats_interval_s / --stats: 0 (off) or up to a day.
inline constexpr double kMaxStatsIntervalS = 86'400.0;

struct GatewayConfig {
  std::string dbc_path;  // empty: the embedded anglegw.dbc
  // `run --accept-foreign-store` (command line only): a store of another sensor unit is used, with
  // a warning, instead of refused.
  bool accept_foreign_store = false;
  std::string iface_in = "vcan0";
  std::string iface_out = "vcan0";
  // Where the gateway's own frames go (GW_STATUS, CALIB_PARAMS, CALIB_ACK) and CALIB_CMD is read:
  // unset = iface_out; "" = nowhere (an OEM emulation on a vehicle bus: ids there may be another
  // ECU's). Any other interface is refused for now (see docs/configuration.md).
  std::optional<std::string> iface_status;
  std::string calib_path = "anglegw-calib.json";
  // The 128-bit key that authenticates state-changing commands (32 hex digits, mode 0600/0640);
  // empty: no key, every command but NOP is refused (REFUSED_NO_KEY).
  std::string command_key_file;
  std::vector<SensorConfig> sensors{SensorConfig{}};
  double stats_interval_s = 0.0;  // --stats: one JSON line of counters per interval; 0 off
  std::string log_level = "info";
  bool strict_dbc = false;
};

// Every value of a sensor's configuration within its key's range (the ranges of
// docs/configuration.md); the error names the sensor and the key. The TOML reader checks the same
// ranges with file:line:col; this is for configurations made otherwise (flags, code).
[[nodiscard]] Result<void, Error> validate(const SensorConfig& sensor);
// The [gateway] keys (interfaces, store path, log level, stats interval) and every sensor.
[[nodiscard]] Result<void, Error> validate(const GatewayConfig& config);
// Whether GW_STATUS, CALIB_PARAMS and CALIB_ACK are sent and CALIB_CMD read (iface_status != "").
[[nodiscard]] inline bool sends_own_frames(const GatewayConfig& config) noexcept {
  return !config.iface_status || !config.iface_status->empty();
}

// Parses a TOML file on top of `base` (keys not in the file keep base's values). Errors: kIo when
// the file cannot be read, else kBadData with "file:line:col: message". Relative paths the file
// names ([gateway] dbc and calib, [sensor.roles] <slot>_dbc) resolve against its folder.
[[nodiscard]] Result<GatewayConfig, Error> load_config(const std::filesystem::path& path, const GatewayConfig& base = {});
// `relative_to`: the folder relative paths in `text` resolve against (empty: left as written).
[[nodiscard]] Result<GatewayConfig, Error> parse_config(std::string_view text, std::string_view name,
                                                        const GatewayConfig& base = {},
                                                        const std::filesystem::path& relative_to = {});

}  // namespace anglegw::config
