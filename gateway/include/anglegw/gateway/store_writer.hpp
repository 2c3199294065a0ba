#pragma once
// Writes calibration stores off the frame path: the pipeline posts small snapshots, a worker
// thread merges them into the sensor's store content and saves atomically (calib::save_calibration).
// Only the newest snapshot per sensor is kept, so a burst of changes costs one write. A failed
// write is retried with back-off (1 s doubling to 5 min; a newer snapshot waits for the retry), and
// counted. The worker never calls out: its log lines wait in a queue the owner drains on its own
// thread (take_messages), so no callback runs on two threads.
//
// Commands: post_command() queues a sensor's new command freshness (and for SAVE its state); the
// worker writes the freshness file first, then the store, and publishes the outcome lock-free
// (command_done / command_ok) and by a write to the owner's eventfd, which wakes its event loop.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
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
  struct Message {
    std::string text;
    bool error = false;
  };

  // One slot per sensor: its store path and the content it starts from. `done_fd`: an eventfd the
  // worker writes 1 to after each command write (-1: none).
  StoreWriter(std::vector<std::filesystem::path> paths, std::vector<calib::SensorCalibration> initial,
              int done_fd = -1);
  StoreWriter(const StoreWriter&) = delete;
  StoreWriter& operator=(const StoreWriter&) = delete;
  ~StoreWriter();  // tries what is pending once more, then stops

  // Queues the pipeline's state for slot `index` (no allocation, no I/O on the caller's thread).
  void post(std::size_t index, const PersistState& state);
  // Replaces a slot's whole content (a clean stop, a SIGHUP reload); written as given.
  void replace(std::size_t index, const calib::SensorCalibration& calibration);
  // Writes slot `index` now on the caller's thread (the start record, SAVE); true when saved. The
  // mutex is not held during the write.
  bool save_now(std::size_t index, const calib::SensorCalibration& calibration);
  // Queues slot `index`'s command write: its freshness file ("<store>.freshness") with `freshness`,
  // then, with `save`, the store with `save` merged (SAVE). Returns its ticket (command_done()).
  // No I/O on the caller's thread; a write is not retried (the command fails, FAILED_STORE).
  std::uint64_t post_command(std::size_t index, std::uint32_t freshness, const PersistState* save);
  // The ticket of slot `index`'s last finished command write and whether all of it was written
  // (lock-free, for the owner's event loop).
  [[nodiscard]] std::uint64_t command_done(std::size_t index) const noexcept {
    return commands_[index].done.load(std::memory_order_acquire);
  }
  [[nodiscard]] bool command_ok(std::size_t index) const noexcept { return commands_[index].ok.load(std::memory_order_acquire); }
  // Blocks until slot `index`'s command writes are all done (a replay, which has no event loop).
  void wait_for_command(std::size_t index);
  // Writes made on any thread but the worker (the start records of save_now) since creation.
  [[nodiscard]] std::uint64_t writes_off_worker() const noexcept { return writes_off_worker_.load(std::memory_order_relaxed); }
  // Tries every pending slot once, back-off or not, and waits for it (a failing store does not
  // make it wait longer).
  void flush();
  // The worker's log lines since the last call; failures are rate-limited (the first of a run of
  // failures, then one line a minute with the count, and one when saving works again).
  [[nodiscard]] std::vector<Message> take_messages();
  // Whether take_messages() has anything (lock-free: the owner asks after every frame).
  [[nodiscard]] bool has_messages() const noexcept { return has_messages_.load(std::memory_order_acquire); }

  [[nodiscard]] std::uint64_t writes() const;
  [[nodiscard]] std::uint64_t failures() const;
  // Per store: what GW_STATUS page 6 carries. Lock-free (the frame path's owner reads it often).
  [[nodiscard]] std::uint64_t writes(std::size_t index) const { return counts_[2 * index].load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t failures(std::size_t index) const {
    return counts_[2 * index + 1].load(std::memory_order_relaxed);
  }

 private:
  using Clock = std::chrono::steady_clock;
  struct Slot {
    std::filesystem::path path;
    calib::SensorCalibration content;
    PersistState pending;
    bool dirty = false;
    bool replaced = false;        // content was set whole (replace): written as given
    bool tried_in_flush = false;  // this flush's attempt was made
    std::uint64_t written_generation = 0;
    Clock::duration backoff{};    // zero while writes succeed
    Clock::time_point retry_at{};
    std::uint64_t failures_in_row = 0;
    std::uint64_t failures_unlogged = 0;
    Clock::time_point last_failure_log{};
    std::filesystem::path freshness_path;
    bool command_pending = false;  // a command write waits (before any other write of the slot)
    bool command_save = false;
    std::uint32_t command_freshness = 0;
    std::uint64_t command_ticket = 0;
  };
  struct CommandOutcome {
    std::atomic<std::uint64_t> done{0};
    std::atomic<bool> ok{false};
  };
  void run();
  // Writes slot `index` with the lock released during the I/O; counts the outcome.
  bool write_slot(std::size_t index, std::unique_lock<std::mutex>& lock, bool final_pass);
  void write_command(std::size_t index, std::unique_lock<std::mutex>& lock);
  static std::optional<std::string> write_file(const std::filesystem::path& path,
                                               const calib::SensorCalibration& content) noexcept;
  void record(std::size_t index, const std::optional<std::string>& error);  // under mutex_
  void queue_message(std::string text, bool error);                         // under mutex_

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable idle_;
  std::vector<Slot> slots_;
  std::vector<std::atomic<std::uint64_t>> counts_;  // writes, failures per slot
  std::vector<CommandOutcome> commands_;            // per slot
  std::atomic<std::uint64_t> writes_off_worker_{0};
  std::thread::id worker_id_;  // set by the worker under mutex_ (record() runs under it)
  std::uint64_t next_ticket_ = 0;
  int done_fd_ = -1;
  std::vector<Message> messages_;
  std::atomic<bool> has_messages_{false};
  std::uint64_t messages_dropped_ = 0;
  bool stopping_ = false;
  bool busy_ = false;  // a write is in flight (worker or save_now): one at a time, in order
  std::uint64_t flush_requested_ = 0;
  std::uint64_t flush_done_ = 0;
  std::thread worker_;
};

}  // namespace anglegw::gateway
