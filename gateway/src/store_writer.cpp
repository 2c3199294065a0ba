#include "anglegw/gateway/store_writer.hpp"

#include <pthread.h>

#include <csignal>

namespace anglegw::gateway {

StoreWriter::StoreWriter(std::vector<std::filesystem::path> paths, std::vector<calib::SensorCalibration> initial,
                         LogFunction log)
    : log_(std::move(log)) {
  slots_.resize(paths.size());
  for (std::size_t i = 0; i < paths.size(); ++i) {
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
                                                   const calib::SensorCalibration& content) {
  const auto result = calib::save_calibration(path, content);
  if (!result) return path.string() + ": saving the calibration store failed: " + result.error().message;
  return std::nullopt;
}

void StoreWriter::count(const std::optional<std::string>& error) {
  if (error) {
    ++failures_;
    if (log_) log_(*error, true);
  } else {
    ++writes_;
  }
}

bool StoreWriter::save_now(std::size_t index, const calib::SensorCalibration& calibration) {
  std::unique_lock lock(mutex_);
  idle_.wait(lock, [this] { return !busy_; });
  Slot& slot = slots_.at(index);
  slot.content = calibration;
  slot.dirty = false;
  slot.replaced = false;
  const std::filesystem::path path = slot.path;
  busy_ = true;  // the worker waits; the mutex is free for writes()/failures() meanwhile
  lock.unlock();
  const auto error = write_file(path, calibration);
  lock.lock();
  busy_ = false;
  count(error);
  idle_.notify_all();
  wake_.notify_one();
  return !error;
}

void StoreWriter::flush() {
  std::unique_lock lock(mutex_);
  wake_.notify_one();
  idle_.wait(lock, [this] {
    if (busy_) return false;
    for (const Slot& slot : slots_)
      if (slot.dirty) return false;
    return true;
  });
}

std::size_t StoreWriter::writes() const {
  std::lock_guard lock(mutex_);
  return writes_;
}

std::size_t StoreWriter::failures() const {
  std::lock_guard lock(mutex_);
  return failures_;
}

void StoreWriter::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] {
      if (busy_) return false;  // save_now() is writing on the caller's thread
      if (stopping_) return true;
      for (const Slot& slot : slots_)
        if (slot.dirty) return true;
      return false;
    });
    bool wrote = false;
    for (Slot& slot : slots_) {
      if (!slot.dirty) continue;
      slot.dirty = false;
      if (!slot.replaced) {
        slot.content.turn_count = slot.pending.turn_count;
        slot.content.angle_deg = slot.pending.angle_deg;
        slot.content.has_turn_state = true;
        slot.content.clean_stop = false;
        slot.content.zero_offset_deg = slot.pending.zero_offset_deg;
        slot.content.online = slot.pending.online;
      }
      slot.replaced = false;
      slot.written_generation = slot.pending.generation;
      calib::SensorCalibration content = slot.content;
      busy_ = true;
      lock.unlock();
      const auto error = write_file(slot.path, content);  // no lock: post() never waits for a disk
      lock.lock();
      count(error);
      busy_ = false;
      wrote = true;
    }
    if (wrote || stopping_) idle_.notify_all();
    if (stopping_) {
      bool pending = false;
      for (const Slot& slot : slots_) pending = pending || slot.dirty;
      if (!pending) return;
    }
  }
}

}  // namespace anglegw::gateway
