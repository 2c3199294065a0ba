// The store's lock file: flock(LOCK_EX | LOCK_NB) and the holder's pid in it.
#include <anglegw/calib/store_lock.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace anglegw::calib {

namespace {

// The pid the holder wrote, or "unknown" (it may be between open and write).
std::string holder_pid(int fd) {
  char buffer[32] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
  std::string pid;
  for (ssize_t i = 0; i < n && buffer[i] >= '0' && buffer[i] <= '9'; ++i) pid += buffer[i];
  return pid.empty() ? "unknown" : pid;
}

}  // namespace

std::filesystem::path lock_path(const std::filesystem::path& store) {
  std::filesystem::path p = store;
  p += ".lock";
  return p;
}

Result<StoreLock, CalibError> StoreLock::acquire(const std::filesystem::path& store) {
  const std::filesystem::path path = lock_path(store);
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) {
    return unexpected(CalibError{CalibStatus::kIoError,
                                 "cannot open the store's lock file " + path.string() + ": " + std::strerror(errno)});
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string pid = error == EWOULDBLOCK ? holder_pid(fd) : "";
    ::close(fd);
    if (error == EWOULDBLOCK) {
      return unexpected(CalibError{CalibStatus::kIoError, store.string() + " is in use by process " + pid +
                                                              " (lock " + path.string() +
                                                              "): one store, one gateway; stop it first"});
    }
    return unexpected(CalibError{CalibStatus::kIoError, "cannot lock " + path.string() + ": " + std::strerror(error)});
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int error = errno;
    ::close(fd);
    return unexpected(CalibError{CalibStatus::kIoError,
                                 "cannot write the pid into " + path.string() + ": " + std::strerror(error)});
  }
  return StoreLock(fd, store);
}

StoreLock& StoreLock::operator=(StoreLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    store_ = std::move(other.store_);
    other.fd_ = -1;
  }
  return *this;
}

// Closing releases the lock. The file stays: unlinking it would let a third process lock a new
// file while a second still waits on the old one.
StoreLock::~StoreLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace anglegw::calib
