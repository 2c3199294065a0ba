// Buffered log bytes: files, standard input/output and memory behind one small interface.

#include "byte_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

#include "anglegw/common/regular_file.hpp"

namespace anglegw::protocol::detail {
namespace {

constexpr std::size_t kInputBufferSize = 256 * 1024;

Error io_error_of(const std::string& name, int error) { return Error::io(name + ": " + std::strerror(error)); }

}  // namespace

// ---- ByteInput --------------------------------------------------------------------------------

Result<ByteInput, Error> ByteInput::open(const std::string& path) {
  ByteInput in;
  if (path == "-") {
    in.name_ = "<stdin>";
    in.fd_ = STDIN_FILENO;
  } else {
    in.name_ = path;
    // Checked before opening (a FIFO would block the open) and again on what was opened.
    if (const auto what = not_a_regular_file(path))
      return unexpected(Error::io(path + ": " + *what + " (a log is a file or '-')"));
    in.fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (in.fd_ < 0) return unexpected(io_error_of(path, errno));
    in.owns_fd_ = true;
    struct stat st {};
    if (::fstat(in.fd_, &st) != 0) return unexpected(io_error_of(path, errno));
    if (!S_ISREG(st.st_mode)) return unexpected(Error::io(path + ": is not a regular file (a log is a file or '-')"));
    ::fcntl(in.fd_, F_SETFL, ::fcntl(in.fd_, F_GETFL) & ~O_NONBLOCK);
  }
  in.buffer_.resize(kInputBufferSize);
  return in;
}

ByteInput ByteInput::from_bytes(std::string bytes, std::string name) {
  ByteInput in;
  in.name_ = std::move(name);
  in.buffer_ = std::move(bytes);
  in.end_ = in.buffer_.size();
  in.eof_ = true;
  return in;
}

ByteInput::ByteInput(ByteInput&& other) noexcept
    : name_(std::move(other.name_)),
      fd_(std::exchange(other.fd_, -1)),
      owns_fd_(std::exchange(other.owns_fd_, false)),
      eof_(other.eof_),
      buffer_(std::move(other.buffer_)),
      begin_(other.begin_),
      end_(other.end_),
      consumed_(other.consumed_) {}

ByteInput& ByteInput::operator=(ByteInput&& other) noexcept {
  if (this != &other) {
    if (owns_fd_) ::close(fd_);
    name_ = std::move(other.name_);
    fd_ = std::exchange(other.fd_, -1);
    owns_fd_ = std::exchange(other.owns_fd_, false);
    eof_ = other.eof_;
    buffer_ = std::move(other.buffer_);
    begin_ = other.begin_;
    end_ = other.end_;
    consumed_ = other.consumed_;
  }
  return *this;
}

ByteInput::~ByteInput() {
  if (owns_fd_) ::close(fd_);
}

Result<bool, Error> ByteInput::fill(std::size_t wanted) {
  if (eof_) return false;
  if (begin_ > 0) {  // keep the unconsumed bytes at the front
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    consumed_ += begin_;
    end_ -= begin_;
    begin_ = 0;
  }
  if (wanted > buffer_.size()) buffer_.resize(std::max(wanted, 2 * buffer_.size()));
  for (;;) {
    const ssize_t n = ::read(fd_, buffer_.data() + end_, buffer_.size() - end_);
    if (n > 0) {
      end_ += static_cast<std::size_t>(n);
      return true;
    }
    if (n == 0) {
      eof_ = true;
      return false;
    }
    if (errno != EINTR) return unexpected(io_error_of(name_, errno));
  }
}

Result<std::span<const std::uint8_t>, Error> ByteInput::peek(std::size_t n) {
  while (end_ - begin_ < n && !eof_) {
    auto more = fill(n);
    if (!more) return unexpected(more.error());
  }
  const std::size_t available = std::min(n, end_ - begin_);
  return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(buffer_.data() + begin_), available);
}

void ByteInput::consume(std::size_t n) { begin_ += std::min(n, end_ - begin_); }

Result<bool, Error> ByteInput::next_line(std::string_view& line, std::size_t max_length) {
  std::size_t scanned = 0;
  for (;;) {
    const char* start = buffer_.data() + begin_;
    const auto* newline = static_cast<const char*>(std::memchr(start + scanned, '\n', end_ - begin_ - scanned));
    std::size_t length = 0;
    if (newline != nullptr) {
      length = static_cast<std::size_t>(newline - start);
    } else {
      scanned = end_ - begin_;
      if (scanned > max_length || !eof_) {
        if (scanned > max_length)
          return unexpected(Error::bad_data("line longer than " + std::to_string(max_length) +
                                            " bytes (not a text log, or no line breaks)"));
        auto more = fill(begin_ == 0 && end_ == buffer_.size() ? max_length + 2 : 0);
        if (!more) return unexpected(more.error());
        continue;
      }
      if (scanned == 0) return false;
      length = scanned;
    }
    if (length > max_length)
      return unexpected(Error::bad_data("line longer than " + std::to_string(max_length) +
                                        " bytes (not a text log, or no line breaks)"));
    line = std::string_view(start, length);
    begin_ += newline != nullptr ? length + 1 : length;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
  }
}

Result<void, Error> ByteInput::skip_line() {
  for (;;) {
    const auto* newline = static_cast<const char*>(std::memchr(buffer_.data() + begin_, '\n', end_ - begin_));
    if (newline != nullptr) {
      begin_ = static_cast<std::size_t>(newline - buffer_.data()) + 1;
      return {};
    }
    begin_ = end_;
    auto more = fill(0);
    if (!more) return unexpected(more.error());
    if (!*more) return {};
  }
}

// ---- ByteOutput -------------------------------------------------------------------------------

Result<ByteOutput, Error> ByteOutput::open(const std::string& path) {
  ByteOutput out;
  if (path == "-") {
    std::fflush(stdout);  // what stdio printed before goes first
    out.name_ = "<stdout>";
    out.fd_ = STDOUT_FILENO;
  } else {
    out.name_ = path;
    out.fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (out.fd_ < 0) return unexpected(io_error_of(path, errno));
    out.owns_fd_ = true;
  }
  struct stat st {};
  out.seekable_ = ::fstat(out.fd_, &st) == 0 && S_ISREG(st.st_mode) && ::lseek(out.fd_, 0, SEEK_CUR) == 0;
  out.buffer_.resize(kBufferSize);
  return out;
}

ByteOutput ByteOutput::to_memory(std::string& out) {
  ByteOutput o;
  o.name_ = "<memory>";
  o.memory_ = &out;
  o.flushed_ = 0;
  o.buffer_.resize(kBufferSize);
  return o;
}

ByteOutput::ByteOutput(ByteOutput&& other) noexcept
    : name_(std::move(other.name_)),
      fd_(std::exchange(other.fd_, -1)),
      owns_fd_(std::exchange(other.owns_fd_, false)),
      seekable_(other.seekable_),
      memory_(std::exchange(other.memory_, nullptr)),
      buffer_(std::move(other.buffer_)),
      used_(std::exchange(other.used_, 0)),
      flushed_(other.flushed_) {}

ByteOutput& ByteOutput::operator=(ByteOutput&& other) noexcept {
  if (this != &other) {
    (void)close();
    name_ = std::move(other.name_);
    fd_ = std::exchange(other.fd_, -1);
    owns_fd_ = std::exchange(other.owns_fd_, false);
    seekable_ = other.seekable_;
    memory_ = std::exchange(other.memory_, nullptr);
    buffer_ = std::move(other.buffer_);
    used_ = std::exchange(other.used_, 0);
    flushed_ = other.flushed_;
  }
  return *this;
}

ByteOutput::~ByteOutput() { (void)close(); }

Error ByteOutput::io_error(int error) const { return io_error_of(name_, error); }

Result<char*, Error> ByteOutput::reserve(std::size_t n) {
  if (buffer_.size() - used_ < n) {
    if (auto flushed = flush(); !flushed) return unexpected(flushed.error());
  }
  return buffer_.data() + used_;
}

Result<void, Error> ByteOutput::write(std::string_view bytes) {
  while (!bytes.empty()) {
    auto room = reserve(1);
    if (!room) return unexpected(room.error());
    const std::size_t n = std::min(bytes.size(), buffer_.size() - used_);
    std::memcpy(*room, bytes.data(), n);
    commit(n);
    bytes.remove_prefix(n);
  }
  return {};
}

Result<void, Error> ByteOutput::flush() {
  if (used_ == 0) return {};
  if (memory_ != nullptr) {
    memory_->append(buffer_.data(), used_);
  } else {
    if (fd_ < 0) return unexpected(Error::io(name_ + ": writer is closed"));
    std::size_t done = 0;
    while (done < used_) {
      const ssize_t n = ::write(fd_, buffer_.data() + done, used_ - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int error = errno;
        used_ = 0;  // what could not be written is dropped with the error, never written twice
        if (error == EPIPE) return unexpected(Error::output_closed(name_ + ": the reader went away"));
        return unexpected(io_error(error));
      }
      done += static_cast<std::size_t>(n);
    }
  }
  flushed_ += used_;
  used_ = 0;
  return {};
}

Result<void, Error> ByteOutput::write_at(std::uint64_t offset, std::string_view bytes) {
  if (auto flushed = flush(); !flushed) return flushed;
  if (offset + bytes.size() > flushed_) return unexpected(Error::io(name_ + ": write beyond the end"));
  if (memory_ != nullptr) {
    std::memcpy(memory_->data() + (memory_->size() - flushed_) + offset, bytes.data(), bytes.size());
    return {};
  }
  if (!seekable_) return unexpected(Error::io(name_ + ": not seekable"));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::pwrite(fd_, bytes.data() + done, bytes.size() - done, static_cast<off_t>(offset + done));
    if (n < 0) {
      if (errno == EINTR) continue;
      return unexpected(io_error(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  return {};
}

Result<void, Error> ByteOutput::close() {
  if (fd_ < 0 && memory_ == nullptr) return {};
  auto flushed = flush();
  memory_ = nullptr;
  const int fd = std::exchange(fd_, -1);
  if (fd >= 0 && std::exchange(owns_fd_, false) && ::close(fd) != 0 && flushed) return unexpected(io_error(errno));
  return flushed;
}

}  // namespace anglegw::protocol::detail
