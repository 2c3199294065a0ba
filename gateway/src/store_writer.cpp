#include "anglegw/gateway/store_writer.hpp"

#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <exception>

#include "anglegw/gateway/freshness_file.hpp"

namespace anglegw::gateway {

namespace {
constexpr auto kFirstRetry = std::chrono::seconds(1);
constexpr auto kLongestRetry = std::chrono::minutes(5);
constexpr auto kFailureLogInterval = std::chrono::minutes(1);
constexpr std::size_t kMaxQueuedMessages = 64;
}  // namespace

StoreWriter::StoreWriter(std::vector<std::filesystem::path> paths, std::vector<calib::SensorCalibration> initial,
                         int done_fd)
    : counts_(2 * paths.size()), commands_(paths.size()), done_fd_(done_fd) {
  slots_.resize(paths.size());
  for (std::size_t i = 0; i < paths.size(); ++i) {
    slots_[i].freshness_path = freshness_path(paths[i]);
    slots_[i].path = std::move(paths[i]);
    if (i < initial.size()) slots_[i].content = std::move(initial[i]);
  }
  // The worker never takes a signal: it starts with all of them blocked (a thread inherits the
  // mask), whatever the caller blocked, so SIGTERM/SIGINT/SIGHUP reach the event loop's signalfd.
  sigset_t all, previous;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, &previous);
  worker_ = std::thread([this] { run(); });
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
}

StoreWriter::~StoreWriter() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

void StoreWriter::post(std::size_t index, const PersistState& state) {
  {
    std::lock_guard lock(mutex_);
    Slot& slot = slots_.at(index);
    if (state.generation == slot.written_generation && !slot.dirty) return;
    slot.pending = state;
    slot.dirty = true;
    slot.replaced = false;  // the running state, merged into the content: no clean stop
  }
  wake_.notify_one();
}

std::uint64_t StoreWriter::post_command(std::size_t index, std::uint32_t freshness, const PersistState* save) {
  std::uint64_t ticket = 0;
  {
    std::lock_guard lock(mutex_);
    Slot& slot = slots_.at(index);
    ticket = ++next_ticket_;
    slot.command_pending = true;
    slot.command_freshness = freshness;
    slot.command_ticket = ticket;
    slot.command_save = save != nullptr;
    if (save != nullptr) {
      slot.pending = *save;
      slot.replaced = false;
    }
  }
  wake_.notify_one();
  return ticket;
}

void StoreWriter::wait_for_command(std::size_t index) {
  std::unique_lock lock(mutex_);
  const Slot& slot = slots_.at(index);
  idle_.wait(lock, [&] { return !slot.command_pending && commands_[index].done.load() >= slot.command_ticket; });
}

void StoreWriter::replace(std::size_t index, const calib::SensorCalibration& calibration) {
  {
    std::lock_guard lock(mutex_);
    Slot& slot = slots_.at(index);
    slot.content = calibration;
    slot.pending.turn_count = calibration.turn_count;
    slot.pending.angle_deg = calibration.angle_deg;
    slot.pending.zero_offset_deg = calibration.zero_offset_deg;
    slot.pending.online = calibration.online;
    slot.dirty = true;
    slot.replaced = true;
  }
  wake_.notify_one();
}

std::optional<std::string> StoreWriter::write_file(const std::filesystem::path& path,
                                                   const calib::SensorCalibration& content) noexcept {
  // Whatever a save throws (out of memory, text the JSON library refuses) is a failed save,
  // counted and retried, never std::terminate on the worker.
  try {
    const auto result = calib::save_calibration(path, content);
    if (!result) return path.string() + ": saving the calibration store failed: " + result.error().message;
    return std::nullopt;
  } catch (const std::exception& e) {
    return path.string() + ": saving the calibration store failed: " + e.what();
  } catch (...) {
    return path.string() + ": saving the calibration store failed";
  }
}

void StoreWriter::queue_message(std::string text, bool error) {
  if (messages_.size() >= kMaxQueuedMessages) {
    ++messages_dropped_;
    return;
  }
  messages_.push_back({std::move(text), error});
  has_messages_.store(true, std::memory_order_release);
}

void StoreWriter::record(std::size_t index, const std::optional<std::string>& error) {
  if (std::this_thread::get_id() != worker_id_) writes_off_worker_.fetch_add(1, std::memory_order_relaxed);
  Slot& slot = slots_[index];
  const auto now = Clock::now();
  if (!error) {
    counts_[2 * index].fetch_add(1, std::memory_order_relaxed);
    if (slot.failures_in_row > 0) {
      queue_message(slot.path.string() + ": saving works again after " + std::to_string(slot.failures_in_row) +
                        " failed attempt(s)",
                    false);
    }
    slot.failures_in_row = 0;
    slot.failures_unlogged = 0;
    slot.backoff = {};
    return;
  }
  counts_[2 * index + 1].fetch_add(1, std::memory_order_relaxed);
  slot.dirty = true;  // kept, and retried
  slot.backoff = slot.backoff == Clock::duration{} ? Clock::duration(kFirstRetry)
                                                   : std::min<Clock::duration>(2 * slot.backoff, kLongestRetry);
  slot.retry_at = now + slot.backoff;
  ++slot.failures_in_row;
  if (slot.failures_in_row == 1 || now - slot.last_failure_log >= kFailureLogInterval) {
    std::string text = *error;
    if (slot.failures_unlogged > 0) text += " (" + std::to_string(slot.failures_unlogged) + " more failures not logged)";
    text += "; retrying in " + std::to_string(std::chrono::duration_cast<std::chrono::seconds>(slot.backoff).count()) +
            " s";
    queue_message(std::move(text), true);
    slot.last_failure_log = now;
    slot.failures_unlogged = 0;
  } else {
    ++slot.failures_unlogged;
  }
}

std::vector<StoreWriter::Message> StoreWriter::take_messages() {
  std::lock_guard lock(mutex_);
  std::vector<Message> out;
  out.swap(messages_);
  has_messages_.store(false, std::memory_order_release);
  if (messages_dropped_ > 0) {
    out.push_back({std::to_string(messages_dropped_) + " store writer messages dropped", true});
    messages_dropped_ = 0;
  }
  return out;
}

bool StoreWriter::save_now(std::size_t index, const calib::SensorCalibration& calibration) {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [this] { return !busy_; });  // the worker's rename must not land after ours
  busy_ = true;
  Slot& slot = slots_.at(index);
  slot.content = calibration;
  slot.dirty = false;
  slot.replaced = false;
  const std::filesystem::path path = slot.path;
  lock.unlock();
  const auto error = write_file(path, calibration);
  lock.lock();
  busy_ = false;
  record(index, error);
  if (error) slot.replaced = true;  // the retry writes exactly this content (or a newer post on it)
  idle_.notify_all();
  wake_.notify_one();
  return !error;
}

void StoreWriter::flush() {
  std::unique_lock lock(mutex_);
  const std::uint64_t request = ++flush_requested_;
  wake_.notify_one();
  idle_.wait(lock, [this, request] { return flush_done_ >= request; });
}

std::uint64_t StoreWriter::writes() const {
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < slots_.size(); ++i) total += writes(i);
  return total;
}

std::uint64_t StoreWriter::failures() const {
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < slots_.size(); ++i) total += failures(i);
  return total;
}

bool StoreWriter::write_slot(std::size_t index, std::unique_lock<std::mutex>& lock, bool final_pass) {
  Slot& slot = slots_[index];
  slot.dirty = false;
  if (!slot.replaced) {
    slot.content.turn_count = slot.pending.turn_count;
    slot.content.angle_deg = slot.pending.angle_deg;
    slot.content.has_turn_state = true;
    slot.content.clean_stop = false;
    slot.content.zero_offset_deg = slot.pending.zero_offset_deg;
    slot.content.online = slot.pending.online;
  }
  slot.written_generation = slot.pending.generation;
  const calib::SensorCalibration content = slot.content;
  const std::filesystem::path path = slot.path;
  busy_ = true;
  lock.unlock();
  const auto error = write_file(path, content);  // no lock: post() never waits for a disk
  lock.lock();
  busy_ = false;
  slot.tried_in_flush = final_pass;
  record(index, error);
  idle_.notify_all();
  return !error;
}

void StoreWriter::write_command(std::size_t index, std::unique_lock<std::mutex>& lock) {
  Slot& slot = slots_[index];
  slot.command_pending = false;
  const std::filesystem::path path = slot.freshness_path;
  const std::uint32_t freshness = slot.command_freshness;
  const std::uint64_t ticket = slot.command_ticket;
  const bool save = slot.command_save;
  busy_ = true;
  lock.unlock();
  const auto error = save_freshness(path, freshness);
  lock.lock();
  busy_ = false;
  if (error) queue_message(*error + "; the command was refused (FAILED_STORE)", true);
  bool ok = !error;
  if (ok && save) ok = write_slot(index, lock, false);
  commands_[index].ok.store(ok, std::memory_order_release);
  commands_[index].done.store(ticket, std::memory_order_release);
  idle_.notify_all();
  if (done_fd_ >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto written = ::write(done_fd_, &one, sizeof one);  // an eventfd: never blocks
  }
}

void StoreWriter::run() {
  std::unique_lock lock(mutex_);
  worker_id_ = std::this_thread::get_id();
  for (;;) {
    if (busy_) {  // save_now() is writing on the caller's thread
      wake_.wait(lock);
      continue;
    }
    // Commands first: an acknowledgement waits for them.
    const auto command = std::find_if(slots_.begin(), slots_.end(), [](const Slot& s) { return s.command_pending; });
    if (command != slots_.end()) {
      write_command(static_cast<std::size_t>(command - slots_.begin()), lock);
      continue;
    }
    const auto now = Clock::now();
    const bool final_pass = stopping_ || flush_requested_ > flush_done_;
    std::optional<std::size_t> due;
    auto next_retry = Clock::time_point::max();
    for (std::size_t i = 0; i < slots_.size() && !due; ++i) {
      const Slot& slot = slots_[i];
      if (!slot.dirty) continue;
      if (final_pass ? !slot.tried_in_flush : slot.retry_at <= now) {
        due = i;
      } else {
        next_retry = std::min(next_retry, slot.retry_at);
      }
    }
    if (due) {
      write_slot(*due, lock, final_pass);
      continue;
    }
    if (final_pass) {
      for (Slot& slot : slots_) slot.tried_in_flush = false;
      flush_done_ = flush_requested_;
      idle_.notify_all();
      if (stopping_) return;
      continue;
    }
    if (next_retry == Clock::time_point::max()) {
      wake_.wait(lock);
    } else {
      wake_.wait_until(lock, next_retry);
    }
  }
}

}  // namespace anglegw::gateway
