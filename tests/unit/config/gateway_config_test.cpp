#include "anglegw/config/gateway_config.hpp"

#include <gtest/gtest.h>

#include "test_paths.hpp"

namespace anglegw::config {
namespace {

TEST(Config, ShippedExampleParsesToTheDefaults) {
  const auto config = load_config(test::source_dir() / "configs/gateway.toml");
  ASSERT_TRUE(config) << config.error().message;
  const GatewayConfig defaults;
  EXPECT_EQ(config->iface_in, defaults.iface_in);
  EXPECT_EQ(config->calib_path, defaults.calib_path);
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

}  // namespace
}  // namespace anglegw::config
