// The store writer's thread (issue 14, *read*): whatever a save throws is a counted failure, never
// std::terminate on the worker; its log lines wait for the owner's thread (take_messages), so no
// callback runs on two threads; flush() returns on a store that keeps failing.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "anglegw/gateway/store_writer.hpp"
#include "ideal_sensor.hpp"
#include "test_files.hpp"

namespace anglegw::gateway {
namespace {

TEST(StoreWriter, ASaveThatThrowsIsAFailureNotTerminate) {
  test::TempDir dir;
  calib::SensorCalibration content = test::IdealSensor::store();
  content.sensor_id = "\xff\xfe";  // not UTF-8: the JSON library throws while serialising
  StoreWriter writer({dir.path() / "calib.json"}, {content});
  PersistState state;
  state.generation = 1;
  writer.post(0, state);
  writer.flush();
  // One attempt for the post, unless the worker took it before the flush: then the flush makes its
  // own last attempt, back-off or not (as at a clean stop). Either way counted, never terminate.
  EXPECT_GE(writer.failures(0), 1u);
  EXPECT_LE(writer.failures(0), 2u);
  EXPECT_EQ(writer.writes(0), 0u);
  ASSERT_TRUE(writer.has_messages());
  const auto messages = writer.take_messages();
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_TRUE(messages[0].error);
  EXPECT_NE(messages[0].text.find("saving the calibration store failed"), std::string::npos) << messages[0].text;
  EXPECT_FALSE(writer.has_messages());
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "calib.json"));
}

TEST(StoreWriter, FlushReturnsOnAStoreThatKeepsFailing) {
  test::TempDir dir;
  StoreWriter writer({dir.path() / "no" / "such" / "dir" / "calib.json"}, {test::IdealSensor::store()});
  for (std::uint64_t generation = 1; generation <= 3; ++generation) {
    PersistState state;
    state.generation = generation;
    writer.post(0, state);
    writer.flush();  // one attempt each, back-off or not
  }
  EXPECT_GE(writer.failures(0), 3u);
  EXPECT_EQ(writer.take_messages().size(), 1u) << "the first failure logged; the next ones within the minute counted";
}

}  // namespace
}  // namespace anglegw::gateway
