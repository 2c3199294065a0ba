#pragma once
// One store, one writer: an exclusive flock(2) on "<store>.lock" (never on the store itself, which
// saves replace by rename), holding the holder's pid, for as long as the StoreLock lives. A second
// gateway, or `calibrate --calib` on a store a gateway runs on, is refused naming that pid.

#include <anglegw/calib/model.hpp>
#include <anglegw/common/result.hpp>

#include <filesystem>

namespace anglegw::calib {

[[nodiscard]] std::filesystem::path lock_path(const std::filesystem::path& store);

class StoreLock {
 public:
  // kIoError naming the holder's pid when another process holds the lock ("in use by process N").
  [[nodiscard]] static Result<StoreLock, CalibError> acquire(const std::filesystem::path& store);
  StoreLock(StoreLock&& other) noexcept : fd_(other.fd_), store_(std::move(other.store_)) { other.fd_ = -1; }
  StoreLock& operator=(StoreLock&& other) noexcept;
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;
  ~StoreLock();

  [[nodiscard]] const std::filesystem::path& store() const noexcept { return store_; }

 private:
  StoreLock(int fd, std::filesystem::path store) : fd_(fd), store_(std::move(store)) {}
  int fd_ = -1;
  std::filesystem::path store_;
};

}  // namespace anglegw::calib
