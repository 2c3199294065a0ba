#pragma once
// Writes calibration stores off the frame path: the pipeline posts small snapshots, a worker
// thread merges them into the sensor's store content and saves atomically (calib::save_calibration).
// Only the newest snapshot per sensor is kept, so a burst of changes costs one write.

#include <condition_variable>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/gateway/pipeline.hpp"

namespace anglegw::gateway {

class StoreWriter {
 public:
  using LogFunction = std::function<void(const std::string& message, bool error)>;

  // One slot per sensor: its store path and the content it starts from.
  StoreWriter(std::vector<std::filesystem::path> paths, std::vector<calib::SensorCalibration> initial,
              LogFunction log);
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;
  ~StoreWriter();  // writes what is pending, then stops

  // Queues the pipeline's state for slot `index` (no allocation, no I/O on the caller's thread).
  void post(std::size_t index, const PersistState& state);
  // Replaces a slot's whole content (e.g. after SIGHUP reload); queued like post().
  void replace(std::size_t index, const calib::SensorCalibration& calibration);
  // Writes slot `index` now on the caller's thread (the SAVE command); true when it was saved.
  bool save_now(std::size_t index, const calib::SensorCalibration& calibration);
  // Blocks until every queued write is done.
  void flush();

  [[nodiscard]] std::size_t writes() const;
  [[nodiscard]] std::size_t failures() const;

 private:
  struct Slot {
    std::filesystem::path path;
    calib::SensorCalibration content;
    PersistState pending;
    bool dirty = false;
    bool replaced = false;  // content was set whole (replace): written as given
    std::uint64_t written_generation = 0;
  };
  void run();
  static std::optional<std::string> write_file(const std::filesystem::path& path,
                                               const calib::SensorCalibration& content);
  void count(const std::optional<std::string>& error);  // under mutex_

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::vector<Slot> slots_;
  LogFunction log_;
  bool stopping_ = false;
  bool busy_ = false;
  std::size_t writes_ = 0;
  std::size_t failures_ = 0;
  std::thread worker_;
};

}  // namespace anglegw::gateway
