// One store, one gateway (issue 13, item 5): a second gateway on a store another holds refuses to
// start naming the holder's pid (exit 3, an I/O error: the system said no), and a reload keeps the
// locks it has. Seen: two gateways on one store both published, and 87 saves failed.

#include <gtest/gtest.h>

#include <unistd.h>

#include <string>

#include "anglegw/calib/store.hpp"
#include "anglegw/calib/store_lock.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "gateway_harness.hpp"
#include "ideal_sensor.hpp"

namespace anglegw::gateway {
namespace {

config::GatewayConfig on_store(const std::filesystem::path& store) {
  config::GatewayConfig config;
  config.calib_path = store.string();
  return config;
}

TEST(StoreLock, ASecondGatewayOnTheStoreRefusesToStartNamingThePid) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  ASSERT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  auto first = Gateway::create(on_store(store), [](const std::string&, bool) {}, true);
  ASSERT_TRUE(first) << first.error();
  const std::string before = test::read_text(store);
  auto second = Gateway::create(on_store(store), [](const std::string&, bool) {}, true);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().kind, ErrorKind::kIo);
  EXPECT_NE(second.error().message.find("in use by process " + std::to_string(::getpid())), std::string::npos)
      << second.error().message;
  EXPECT_EQ(test::read_text(store), before) << "the refused gateway wrote nothing";
  // A replay (no persistence) reads the store without the lock.
  EXPECT_TRUE(Gateway::create(on_store(store), [](const std::string&, bool) {}, false));
  first.value().reset();
  EXPECT_TRUE(Gateway::create(on_store(store), [](const std::string&, bool) {}, true)) << "free once the first stopped";
}

TEST(StoreLock, AReloadKeepsItsLocks) {
  test::TempDir dir;
  const auto store = dir.path() / "calib.json";
  ASSERT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  auto gateway = Gateway::create(on_store(store), [](const std::string&, bool) {}, true);
  ASSERT_TRUE(gateway) << gateway.error();
  config::GatewayConfig changed = on_store(store);
  changed.sensors[0].max_rate_deg_s = 1500.0;
  auto reloaded = gateway.value()->reload(changed);
  EXPECT_TRUE(reloaded) << reloaded.error();
  EXPECT_FALSE(calib::StoreLock::acquire(store)) << "still held after the reload";
}

}  // namespace
}  // namespace anglegw::gateway
