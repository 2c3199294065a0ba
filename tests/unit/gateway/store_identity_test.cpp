// A store that does not belong is never used silently (issue 13, item 4): every stored parameter
// within the bounds the estimators accept (else refused naming file and key, and the last good
// backup tried), a store of another sensor number refused, a store of another sensor unit refused
// unless --accept-foreign-store, a store without an identity used only when no unit_id is
// configured (with a warning), stores of format version 1 loaded with the turn unknown.
// Seen: online corrections edited to ±1e15 were published valid with errors up to 542°; a store of
// another unit was used without a word; a store written for sensor 2 loaded for sensor 1.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "gateway_harness.hpp"
#include "ideal_sensor.hpp"

namespace anglegw::gateway {
namespace {

struct Started {
  Result<std::unique_ptr<Gateway>, Error> gateway;
  std::vector<std::string> log;
};

Started start(const config::GatewayConfig& config) {
  Started s{unexpected(Error::bad_data("not started")), {}};
  std::vector<std::string>* log = &s.log;
  s.gateway = Gateway::create(config, [log](const std::string& line, bool) { log->push_back(line); }, false);
  return s;
}

config::GatewayConfig on_store(const std::filesystem::path& store) {
  config::GatewayConfig config;
  config.calib_path = store.string();
  return config;
}

// A store written by hand (checksum and all): save_calibration never writes one that would not load.
void write_store(const std::filesystem::path& path, const calib::SensorCalibration& c) {
  test::write_text(path, calib::serialize_calibration(c));
}

bool mentions(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

std::string joined(const std::vector<std::string>& lines) {
  std::string all;
  for (const auto& l : lines) all += l + "\n";
  return all;
}

// Online corrections far outside what the estimators accept (±25 % A offset, ±30 % amplitude,
// ±10° phase from EOL), with a valid checksum: refused naming the file and the key.
TEST(StoreIdentity, OnlineCorrectionsBeyondTheEstimatorsBoundsAreRefusedNamingFileAndKey) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  calib::SensorCalibration bad = test::IdealSensor::store();
  bad.online.valid = true;
  bad.online.d_offset_x = 1e15;
  bad.online.d_amplitude_x = -1e15;
  write_store(store, bad);
  EXPECT_FALSE(calib::save_calibration(dir.path() / "other.json", bad)) << "never written by the store's own save";
  const Started s = start(on_store(store));
  ASSERT_FALSE(s.gateway) << "a store outside the bounds must not run";
  EXPECT_EQ(s.gateway.error().kind, ErrorKind::kBadData) << "exit 1";
  EXPECT_TRUE(mentions(s.gateway.error().message, store.string())) << s.gateway.error().message;
  EXPECT_TRUE(mentions(s.gateway.error().message, "online.d_offset_x")) << s.gateway.error().message;
}

// The same store with a good last copy beside it: the backup is used, with a warning naming why.
TEST(StoreIdentity, AStoreOutsideTheBoundsFallsBackToTheLastGoodCopy) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  write_store(calib::backup_path(store), test::IdealSensor::store());
  calib::SensorCalibration bad = test::IdealSensor::store();
  bad.online.valid = true;
  bad.online.d_phase_shift_deg = 45.0;  // 45° from EOL: the estimators stop at 10°
  write_store(store, bad);
  const Started s = start(on_store(store));
  ASSERT_TRUE(s.gateway) << s.gateway.error().message;
  const std::string log = joined(s.log);
  EXPECT_TRUE(mentions(log, "online.d_phase_shift_deg")) << log;
  EXPECT_TRUE(mentions(log, calib::backup_path(store).string())) << log;
}

// EOL parameters a sensor cannot have (offsets 1e15, a harmonic larger than the fundamental).
TEST(StoreIdentity, EolParametersNoSensorCanHaveAreRefused) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  calib::SensorCalibration bad = test::IdealSensor::store();
  bad.eol[0].params.offset_y = 1e15;
  write_store(store, bad);
  const Started s = start(on_store(store));
  ASSERT_FALSE(s.gateway);
  EXPECT_TRUE(mentions(s.gateway.error().message, "eol[0].params.offset_y")) << s.gateway.error().message;

  calib::SensorCalibration harmonic = test::IdealSensor::store();
  harmonic.eol[0].params.harmonics[3].x_cos = 3.0 * test::IdealSensor::kAmplitudeCounts;
  write_store(store, harmonic);
  const Started h = start(on_store(store));
  ASSERT_FALSE(h.gateway);
  EXPECT_TRUE(mentions(h.gateway.error().message, "eol[0].params.harmonics")) << h.gateway.error().message;
}

// A stored turn that is not the stored angle's (turn 40 at 12°).
TEST(StoreIdentity, ATurnCountThatIsNotTheStoredAnglesIsRefused) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  calib::SensorCalibration bad = test::IdealSensor::store();
  bad.has_turn_state = true;
  bad.turn_count = 40;
  bad.angle_deg = 12.0;
  write_store(store, bad);
  const Started s = start(on_store(store));
  ASSERT_FALSE(s.gateway);
  EXPECT_TRUE(mentions(s.gateway.error().message, "turn_count")) << s.gateway.error().message;
}

// Sensor 2's store copied to sensor 1's name.
TEST(StoreIdentity, AStoreOfAnotherSensorNumberIsRefused) {
  test::TempDir dir;
  const auto store1 = dir.path() / "calib.json";
  const auto store2 = calib::store_path_for(store1, 2);
  config::GatewayConfig config = on_store(store1);
  config.sensors.push_back(config::SensorConfig{});
  config.sensors[1].number = 2;
  {
    // Each gateway store written by the gateway itself: it records its sensor.
    ASSERT_TRUE(calib::save_calibration(store1, test::IdealSensor::store()));
    ASSERT_TRUE(calib::save_calibration(store2, test::IdealSensor::store()));
    auto g = Gateway::create(config, [](const std::string&, bool) {}, true);
    ASSERT_TRUE(g) << g.error().message;
    (*g)->start();  // the start records
  }
  std::filesystem::copy_file(store2, store1, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::remove(calib::backup_path(store1));
  const Started s = start(config);
  ASSERT_FALSE(s.gateway) << "sensor 2's store must not load for sensor 1";
  EXPECT_TRUE(mentions(s.gateway.error().message, "sensor_number")) << s.gateway.error().message;
  EXPECT_TRUE(mentions(s.gateway.error().message, store1.string())) << s.gateway.error().message;
}

calib::SensorCalibration of_unit(const std::string& unit) {
  calib::SensorCalibration c = test::IdealSensor::store();
  c.sensor_number = 1;
  c.unit_id = unit;
  return c;
}

// A store calibrated on unit A17 under a gateway configured for unit B02.
TEST(StoreIdentity, AStoreOfAnotherUnitIsRefusedUnlessAcceptedAsForeign) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  ASSERT_TRUE(calib::save_calibration(store, of_unit("A17")));
  config::GatewayConfig config = on_store(store);
  config.sensors[0].unit_id = "B02";
  const Started refused = start(config);
  ASSERT_FALSE(refused.gateway);
  EXPECT_EQ(refused.gateway.error().kind, ErrorKind::kBadData) << "exit 1";
  EXPECT_TRUE(mentions(refused.gateway.error().message, "unit_id")) << refused.gateway.error().message;
  EXPECT_TRUE(mentions(refused.gateway.error().message, "A17")) << refused.gateway.error().message;
  EXPECT_TRUE(mentions(refused.gateway.error().message, store.string())) << refused.gateway.error().message;

  config.accept_foreign_store = true;
  const Started accepted = start(config);
  ASSERT_TRUE(accepted.gateway) << accepted.gateway.error().message;
  EXPECT_TRUE(mentions(joined(accepted.log), "another sensor unit")) << joined(accepted.log);

  config.accept_foreign_store = false;
  config.sensors[0].unit_id = "A17";
  const Started own = start(config);
  ASSERT_TRUE(own.gateway) << own.gateway.error().message;
  EXPECT_FALSE(mentions(joined(own.log), "unit")) << "its own store: no word about units\n" << joined(own.log);
}

// No identity in the store: loads (with a warning) only when no unit_id is configured.
TEST(StoreIdentity, AStoreWithoutAnIdentityLoadsOnlyWithoutAConfiguredUnit) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  ASSERT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  const Started unset = start(on_store(store));
  ASSERT_TRUE(unset.gateway) << unset.gateway.error().message;
  EXPECT_TRUE(mentions(joined(unset.log), "records no sensor unit")) << joined(unset.log);
  config::GatewayConfig config = on_store(store);
  config.sensors[0].unit_id = "B02";
  const Started set = start(config);
  ASSERT_FALSE(set.gateway);
  EXPECT_TRUE(mentions(set.gateway.error().message, "calibrate --unit-id B02")) << set.gateway.error().message;
}

// The gateway's own saves keep the unit and record the sensor number (format version 2).
TEST(StoreIdentity, TheGatewaysSavesRecordTheSensorAndKeepTheUnit) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  calib::SensorCalibration c = test::IdealSensor::store();
  c.unit_id = "A17";
  ASSERT_TRUE(calib::save_calibration(store, c));
  config::GatewayConfig config = on_store(store);
  config.sensors[0].unit_id = "A17";
  {
    auto g = Gateway::create(config, [](const std::string&, bool) {}, true);
    ASSERT_TRUE(g) << g.error().message;
    (*g)->start();
  }
  const std::string text = test::read_text(store);
  const auto doc = nlohmann::json::parse(text);
  EXPECT_EQ(doc.at("version"), calib::kStoreSchemaVersion);
  EXPECT_EQ(doc.at("sensor_number"), 1);
  EXPECT_EQ(doc.at("unit_id"), "A17");
}

// A store of format version 1 (what the gateway wrote before): loads, turn unknown, no identity.
TEST(StoreIdentity, AVersionOneStoreLoadsWithTheTurnUnknown) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  calib::SensorCalibration c = test::IdealSensor::store();
  c.has_turn_state = false;  // even fresh from calibrate: version 1 has no start record to go by
  auto doc = nlohmann::json::parse(calib::serialize_calibration(c));
  doc["version"] = 1;
  doc.erase("sensor_number");
  doc.erase("unit_id");
  doc.erase("checksum");
  doc["sensor_id"] = "sensor2";
  // The checksum as version 1 computed it (CRC-32 of the compact dump without the field).
  auto parsed_v1 = [&] {
    std::string dump = doc.dump();
    std::uint32_t crc = 0xFFFFFFFFu;
    for (unsigned char ch : dump) {
      crc ^= ch;
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    char sum[24];
    std::snprintf(sum, sizeof sum, "crc32:%08x", static_cast<unsigned>(~crc));
    nlohmann::json with = doc;
    with["checksum"] = sum;
    return with.dump(2);
  };
  test::write_text(store, parsed_v1());
  const Started as_sensor1 = start(on_store(store));
  ASSERT_FALSE(as_sensor1.gateway) << "its sensor_id says sensor 2";
  EXPECT_TRUE(mentions(as_sensor1.gateway.error().message, "sensor_number")) << as_sensor1.gateway.error().message;

  doc["sensor_id"] = "1";
  test::write_text(store, parsed_v1());
  const Started s = start(on_store(store));
  ASSERT_TRUE(s.gateway) << s.gateway.error().message;
  EXPECT_TRUE(mentions(joined(s.log), "format version 1")) << joined(s.log);
  EXPECT_TRUE((*s.gateway)->pipelines()[0].turn_unknown());
}

TEST(StoreIdentity, AUnitIdMustBeOneTo32SafeCharacters) {
  for (const std::string& bad : std::vector<std::string>{"", "has space", "a/b", std::string(33, 'x'), "ümlaut"}) {
    config::GatewayConfig config;
    config.sensors[0].unit_id = bad;
    if (bad.empty()) {
      EXPECT_TRUE(config::validate(config)) << "empty: not configured";
      continue;
    }
    EXPECT_FALSE(config::validate(config)) << bad;
    auto parsed = config::parse_config("[[sensor]]\nunit_id = \"" + bad + "\"\n", "g.toml", config::GatewayConfig{});
    ASSERT_FALSE(parsed) << bad;
    EXPECT_TRUE(mentions(parsed.error().message, "g.toml:2:")) << parsed.error().message;
    EXPECT_TRUE(mentions(parsed.error().message, "unit_id")) << parsed.error().message;
  }
  EXPECT_TRUE(config::parse_config("[[sensor]]\nunit_id = \"SN-0042_rev.B\"\n", "g.toml", config::GatewayConfig{}));
}

}  // namespace
}  // namespace anglegw::gateway
