// The store's write budget (issue 13, item 3): an hour of log time of continuous sweeping writes a
// store only at online_persist_interval_s (plus the start record and the clean stop), never per
// 30° of shaft motion; saves that fail are counted (GW_STATUS page 6, --stats), retried with
// back-off and logged rate-limited, and the angle keeps flowing. Frames from the independent ideal
// sensor (tests/support/ideal_sensor.hpp).

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "gateway_harness.hpp"
#include "ideal_sensor.hpp"

namespace anglegw::gateway {
namespace {

constexpr std::int64_t kEpochNs = 1'700'000'000'000'000'000;
constexpr std::int64_t kCycleNs = 10'000'000;  // SENSOR_RAW every 10 ms

double sweep_deg(std::int64_t k) {  // ±1.5 turns, 8 s period (peak 424 °/s), frame k
  return 540.0 * std::sin(2.0 * std::numbers::pi * static_cast<double>(k) * 0.01 / 8.0);
}

std::uint64_t stat(const Gateway& gateway, const char* key) {
  return nlohmann::json::parse(gateway.stats_json(0)).at(key).get<std::uint64_t>();
}

// A configuration on `store`, written with the ideal sensor's EOL set, for its 10 ms frames.
config::GatewayConfig on_ideal_store(const std::filesystem::path& store) {
  EXPECT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  config::GatewayConfig config;
  config.calib_path = store.string();
  config.sensors[0].input_cycle_ms = 10.0;
  return config;
}

TEST(StoreBudget, AnHourOfSweepingWritesAtTheIntervalOnly) {
  test::TempDir dir;
  const config::GatewayConfig config = on_ideal_store(dir.path() / "calib.json");
  test::IdealSensor sensor;
  ASSERT_TRUE(sensor.open());
  auto gateway = Gateway::create(config, [](const std::string&, bool) {}, true);
  ASSERT_TRUE(gateway) << gateway.error();
  OutputBuffer out;
  constexpr std::int64_t kFrames = 3600 * 100;  // one hour
  for (std::int64_t k = 0; k < kFrames; ++k) {
    const protocol::Frame frame = sensor.frame(sweep_deg(k), kEpochNs + k * kCycleNs);
    gateway.value()->process(frame, out);
    out.clear();
    gateway.value()->persist(frame.timestamp_ns);
  }
  gateway.value()->flush_stores();
  const std::uint64_t writes = stat(*gateway.value(), "store_writes");
  const std::uint64_t online_updates =
      nlohmann::json::parse(gateway.value()->stats_json(0)).at("sensors").at(0).at("online_updates").get<std::uint64_t>();
  // Posts are the writes asked for: a replay runs faster than the disk, and the writer keeps only
  // the newest state, so live every post is a write.
  const std::uint64_t posts = stat(*gateway.value(), "store_posts");
  std::printf("one hour of ±1.5-turn sweeps at 10 ms: %llu writes asked for, %llu store writes (online updates %llu)\n",
              static_cast<unsigned long long>(posts), static_cast<unsigned long long>(writes),
              static_cast<unsigned long long>(online_updates));
  EXPECT_LE(posts, 3600u / 60u) << "one periodic write per online_persist_interval_s (60 s)";
  EXPECT_GT(online_updates, 0u) << "the online state changed all along";
  EXPECT_LE(writes, 3600u / 60u + 2u) << "periodic (online_persist_interval_s = 60) + start + clean stop";
  EXPECT_GE(posts, 30u) << "the online state is written at its interval";
  EXPECT_GE(writes, 2u) << "the start record and the clean stop at least (the writer keeps only the newest post)";
  EXPECT_EQ(stat(*gateway.value(), "store_failures"), 0u);
}

// GW_STATUS page 6 of the harness's frames: the last STORE_WRITES and STORE_FAILURES seen.
struct StorePage {
  int pages = 0;
  double writes = -1, failures = -1;
};
StorePage last_store_page(const test::GatewayHarness& h) {
  StorePage page;
  const auto& roles = h.roles(1);
  const auto* status = roles.message(protocol::MessageSlot::kGwStatus);
  for (const protocol::Frame& frame : h.other_frames) {
    if (frame.id != status->id) continue;
    if (roles.read(protocol::Role::kStatusPage, frame.payload()).value_or(-1) != 6) continue;
    ++page.pages;
    page.writes = roles.read(protocol::Role::kStoreWrites, frame.payload()).value_or(-1);
    page.failures = roles.read(protocol::Role::kStoreFailures, frame.payload()).value_or(-1);
  }
  return page;
}

std::size_t failure_lines(const std::vector<std::string>& log) {
  std::size_t n = 0;
  for (const auto& line : log) n += line.find("saving the calibration store failed") != std::string::npos;
  return n;
}

TEST(StoreBudget, FailedSavesAreCountedRetriedAndTheAngleFlows) {
  test::TempDir dir;
  const auto state = dir.path() / "state";
  std::filesystem::create_directory(state);
  const auto store = state / "calib.json";
  config::GatewayConfig config = on_ideal_store(store);
  config.sensors[0].online_persist_interval_s = 10.0;
  test::IdealSensor sensor;
  ASSERT_TRUE(sensor.open());
  test::GatewayHarness h(config);
  ASSERT_TRUE(h.ok());
  h.gateway().start();  // the start record, while the directory is there
  // A file where the store's directory should be: every save fails from now on (root or not).
  std::filesystem::rename(state, dir.path() / "state.moved");
  std::ofstream(state) << "not a directory\n";
  constexpr std::int64_t kFrames = 1800 * 100;  // half an hour of log time
  for (std::int64_t k = 0; k < kFrames; ++k) h.feed(sensor.frame(sweep_deg(k), kEpochNs + k * kCycleNs), sweep_deg(k));
  const auto& angles = h.angles[0];
  ASSERT_EQ(angles.size(), static_cast<std::size_t>(kFrames));
  std::size_t invalid = 0;
  for (const auto& a : angles) invalid += !a.valid || std::fabs(a.angle_deg - a.truth_deg) > 0.05;
  EXPECT_EQ(invalid, 0u) << "the angle flows while the store cannot be written";
  const std::uint64_t failures = stat(h.gateway(), "store_failures");
  EXPECT_GE(failures, 1u);
  EXPECT_EQ(stat(h.gateway(), "store_writes"), 1u) << "the start record only";
  EXPECT_LE(failure_lines(h.log()), 2u) << "rate-limited: not one warning per failed save";
  const StorePage page = last_store_page(h);
  EXPECT_GT(page.pages, 0) << "GW_STATUS page 6 is in the rotation";
  EXPECT_EQ(page.writes, 1.0);
  EXPECT_GE(page.failures, 1.0);
  std::printf("half an hour with an unwritable store: %llu failed attempts (back-off), %zu log lines\n",
              static_cast<unsigned long long>(failures), failure_lines(h.log()));
  // The directory comes back: the clean stop's write succeeds, and says so.
  std::filesystem::remove(state);
  std::filesystem::rename(dir.path() / "state.moved", state);
  h.gateway().flush_stores();
  EXPECT_EQ(stat(h.gateway(), "store_writes"), 2u);
  bool recovered = false;
  for (const auto& line : h.log()) recovered = recovered || line.find("saving works again") != std::string::npos;
  EXPECT_TRUE(recovered);
  auto loaded = calib::load_calibration(store);
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_TRUE(loaded->calibration.clean_stop);
}

}  // namespace
}  // namespace anglegw::gateway
