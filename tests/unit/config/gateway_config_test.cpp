#include "anglegw/config/gateway_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "test_paths.hpp"

namespace anglegw::config {
namespace {

TEST(Config, ShippedExampleParsesToTheDefaults) {
  const auto config = load_config(test::source_dir() / "configs/gateway.toml");
  ASSERT_TRUE(config) << config.error().message;
  const GatewayConfig defaults;
  EXPECT_EQ(config->iface_in, defaults.iface_in);
  // A relative store path in a file is the file's folder's.
  EXPECT_EQ(config->calib_path, (test::source_dir() / "configs" / defaults.calib_path).lexically_normal().string());
  ASSERT_EQ(config->sensors.size(), 1u);
  EXPECT_EQ(config->sensors[0].number, 1);
  EXPECT_EQ(config->sensors[0].online, OnlineMethod::kRls);
  EXPECT_DOUBLE_EQ(config->sensors[0].max_rate_deg_s, defaults.sensors[0].max_rate_deg_s);
}

TEST(Config, FileOverridesBaseAndKeepsTheRest) {
  GatewayConfig base;
  base.iface_out = "vcan1";
  const auto config = parse_config(
      "[gateway]\niface_in = \"can0\"\n[[sensor]]\nnumber = 2\nmode = \"cyclic\"\nonline = \"minmax\"\n"
      "[sensor.roles]\nraw_x = \"MY_MSG.X\"\n",
      "test.toml", base);
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_EQ(config->iface_in, "can0");
  EXPECT_EQ(config->iface_out, "vcan1");
  ASSERT_EQ(config->sensors.size(), 1u);
  EXPECT_EQ(config->sensors[0].number, 2);
  EXPECT_EQ(config->sensors[0].mode, OutputMode::kCyclic);
  EXPECT_EQ(config->sensors[0].online, OnlineMethod::kMinMax);
  EXPECT_EQ(config->sensors[0].roles.at("raw_x"), "MY_MSG.X");
}

TEST(Config, ErrorsNameFileLineAndColumn) {
  const auto unknown = parse_config("[gateway]\niface_inn = \"can0\"\n", "typo.toml");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().message, "typo.toml:2:1: unknown key 'iface_inn' in [gateway]");

  const auto bad_type = parse_config("[[sensor]]\nmax_rate_deg_s = \"fast\"\n", "type.toml");
  ASSERT_FALSE(bad_type);
  EXPECT_NE(bad_type.error().message.find("type.toml:2:"), std::string::npos) << bad_type.error().message;

  const auto syntax = parse_config("[gateway\n", "syntax.toml");
  ASSERT_FALSE(syntax);
  EXPECT_EQ(syntax.error().message.rfind("syntax.toml:1:", 0), 0u) << syntax.error().message;

  const auto bad_enum = parse_config("[[sensor]]\nmode = \"sometimes\"\n", "enum.toml");
  ASSERT_FALSE(bad_enum);
  EXPECT_NE(bad_enum.error().message.find("event, cyclic"), std::string::npos);

  const auto twice = parse_config("[[sensor]]\nnumber = 1\n[[sensor]]\nnumber = 1\n", "twice.toml");
  ASSERT_FALSE(twice);

  // An integer key takes only an integer that fits: toml++ would cast a float (UB beyond int64,
  // found by gateway_config_fuzz) and a cast to int would wrap.
  for (const char* value : {"3.1e66", "100.0", "4294967296"}) {
    const auto wide = parse_config(std::string("[[sensor]]\nstuck_frames = ") + value + "\n", "int.toml");
    ASSERT_FALSE(wide) << value;
    EXPECT_NE(wide.error().message.find("'stuck_frames' must be an integer"), std::string::npos) << wide.error().message;
  }
}

// Every numeric key has a finite range, checked the same way in a file (file:line:col) and in a
// configuration made otherwise (validate(), which SensorPipeline::create calls): each key just
// beyond its range is refused, naming it; the defaults pass.
TEST(Config, EverySensorKeyHasARangeInFilesAndInCode) {
  struct Case {
    const char* key;
    const char* toml_value;
    void (*set)(SensorConfig&);
  };
  const Case cases[] = {
      {"number", "3", [](SensorConfig& s) { s.number = 3; }},
      {"cycle_ms", "60001.0", [](SensorConfig& s) { s.cycle_ms = 60001.0; }},
      {"stale_timeout_cycles", "0.0", [](SensorConfig& s) { s.stale_timeout_cycles = 0.0; }},
      {"input_cycle_ms", "-1.0", [](SensorConfig& s) { s.input_cycle_ms = -1.0; }},
      {"rate_window_ms", "0.0", [](SensorConfig& s) { s.rate_window_ms = 0.0; }},
      {"max_rate_deg_s", "0.0", [](SensorConfig& s) { s.max_rate_deg_s = 0.0; }},
      {"step_tolerance_deg", "361.0", [](SensorConfig& s) { s.step_tolerance_deg = 361.0; }},
      {"stuck_frames", "-1", [](SensorConfig& s) { s.stuck_frames = -1; }},
      {"radius_min", "0.0", [](SensorConfig& s) { s.radius_min = 0.0; }},
      {"radius_max", "101.0", [](SensorConfig& s) { s.radius_max = 101.0; }},
      {"default_temperature_c", "-300.0", [](SensorConfig& s) { s.default_temperature_c = -300.0; }},
      {"online_persist_interval_s", "-1.0", [](SensorConfig& s) { s.online_persist_interval_s = -1.0; }},
      {"set_zero_max_rate_deg_s", "-1.0", [](SensorConfig& s) { s.set_zero_max_rate_deg_s = -1.0; }},
      {"input_error_hold_ms", "-1.0", [](SensorConfig& s) { s.input_error_hold_ms = -1.0; }},
      {"counter_max_delta", "15", [](SensorConfig& s) { s.counter_max_delta = 15; }},
      {"status_cycle_ms", "-5.0", [](SensorConfig& s) { s.status_cycle_ms = -5.0; }},
      {"params_cycle_ms", "1e9", [](SensorConfig& s) { s.params_cycle_ms = 1e9; }},
  };
  EXPECT_TRUE(validate(SensorConfig{}));
  for (const Case& c : cases) {
    const auto parsed = parse_config(std::string("[[sensor]]\n") + c.key + " = " + c.toml_value + "\n", "range.toml");
    ASSERT_FALSE(parsed) << c.key;
    EXPECT_NE(parsed.error().message.find("range.toml:2:"), std::string::npos) << parsed.error().message;
    EXPECT_NE(parsed.error().message.find(std::string("'") + c.key + "' must be"), std::string::npos)
        << parsed.error().message;
    SensorConfig sensor;
    c.set(sensor);
    const auto valid = validate(sensor);
    ASSERT_FALSE(valid) << c.key;
    EXPECT_EQ(valid.error().kind, ErrorKind::kBadData);
    EXPECT_NE(valid.error().message.find(std::string("'") + c.key + "'"), std::string::npos) << valid.error().message;
  }
  SensorConfig nan_window;
  nan_window.rate_window_ms = std::nan("");
  EXPECT_FALSE(validate(nan_window)) << "NaN is outside every range";
  SensorConfig crossed;
  crossed.radius_min = 1.5;
  EXPECT_FALSE(validate(crossed)) << "radius_min must be below radius_max";
  EXPECT_FALSE(parse_config("[[sensor]]\nradius_min = 1.5\n", "order.toml"));
  const auto stats = parse_config("[gateway]\nstats_interval_s = -1.0\n", "stats.toml");
  ASSERT_FALSE(stats);
  EXPECT_NE(stats.error().message.find("'stats_interval_s' must be"), std::string::npos);
}

// Seen: `log_level = "verbose"` turned all logging off; `cycle_ms` 1e-9 or 1e300 fell back to
// 10 ms; `status_cycle_ms = 1e-6` hung the replay; `online_persist_interval_s = 0` was accepted.
// Every [gateway] key has a type and a range too, named with file:line:col.
TEST(Config, EveryGatewayKeyAndEveryPeriodHasARange) {
  struct Case {
    const char* text;
    const char* key;
  };
  const Case cases[] = {
      {"[gateway]\nlog_level = \"verbose\"\n", "log_level"},
      {"[gateway]\nlog_level = 3\n", "log_level"},
      {"[gateway]\niface_in = \"\"\n", "iface_in"},
      {"[gateway]\niface_out = \"an_interface_name_too_long\"\n", "iface_out"},
      {"[gateway]\niface_in = \"vcan0/x\"\n", "iface_in"},
      {"[gateway]\ncalib = \"\"\n", "calib"},
      {"[gateway]\nstats_interval_s = nan\n", "stats_interval_s"},
      {"[gateway]\nstats_interval_s = 1e300\n", "stats_interval_s"},
      {"[gateway]\nstrict_dbc = 1\n", "strict_dbc"},
      {"[gateway]\ndbc = 1\n", "dbc"},
      {"[[sensor]]\nstatus_cycle_ms = 1e-6\n", "status_cycle_ms"},
      {"[[sensor]]\nparams_cycle_ms = 0.01\n", "params_cycle_ms"},
      {"[[sensor]]\ncycle_ms = 1e-9\n", "cycle_ms"},
      {"[[sensor]]\ncycle_ms = 1e300\n", "cycle_ms"},
      {"[[sensor]]\ncycle_ms = nan\n", "cycle_ms"},
      {"[[sensor]]\ninput_cycle_ms = 1e-9\n", "input_cycle_ms"},
      {"[[sensor]]\nonline_persist_interval_s = 0.0\n", "online_persist_interval_s"},
      {"[[sensor]]\nonline_persist_interval_s = inf\n", "online_persist_interval_s"},
      {"[[sensor]]\nset_zero_max_rate_deg_s = nan\n", "set_zero_max_rate_deg_s"},
      {"[[sensor]]\ninput_error_hold_ms = -1.0\n", "input_error_hold_ms"},
  };
  for (const Case& c : cases) {
    const auto parsed = parse_config(c.text, "keys.toml");
    ASSERT_FALSE(parsed) << c.text;
    EXPECT_NE(parsed.error().message.find("keys.toml:2:"), std::string::npos) << parsed.error().message;
    EXPECT_NE(parsed.error().message.find(std::string("'") + c.key + "'"), std::string::npos) << parsed.error().message;
  }
  // The ends of the ranges pass: 0 (from the DBC) and 0.1 ms; every log level of the list.
  EXPECT_TRUE(parse_config("[[sensor]]\nstatus_cycle_ms = 0.0\nparams_cycle_ms = 0.1\ncycle_ms = 60000.0\n", "ok.toml"));
  for (const std::string_view level : kLogLevels)
    EXPECT_TRUE(parse_config("[gateway]\nlog_level = \"" + std::string(level) + "\"\n", "ok.toml")) << level;

  // A configuration made otherwise (flags, code) is checked the same way when a Gateway is built.
  GatewayConfig config;
  EXPECT_TRUE(validate(config));
  config.log_level = "verbose";
  const auto level = validate(config);
  ASSERT_FALSE(level);
  EXPECT_NE(level.error().message.find("'log_level' must be one of trace, debug"), std::string::npos)
      << level.error().message;
  config = GatewayConfig{};
  config.stats_interval_s = std::nan("");
  EXPECT_FALSE(validate(config));
  config = GatewayConfig{};
  config.sensors[0].status_cycle_ms = 1e-6;
  EXPECT_FALSE(validate(config));
}

}  // namespace
}  // namespace anglegw::config
