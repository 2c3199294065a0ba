#pragma once
// Buffered bytes in and out for the log formats: a file, standard input/output or memory, read
// through one bounded buffer (lines of at most a limit, peeks of at most what the caller asks)
// and written through one (writers format straight into it).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"

namespace anglegw::protocol::detail {

class ByteInput {
 public:
  // "-" is standard input. Directories and character/block devices are refused.
  [[nodiscard]] static Result<ByteInput, Error> open(const std::string& path);
  [[nodiscard]] static ByteInput from_bytes(std::string bytes, std::string name);

  ByteInput(ByteInput&& other) noexcept;
  ByteInput& operator=(ByteInput&& other) noexcept;
  ByteInput(const ByteInput&) = delete;
  ByteInput& operator=(const ByteInput&) = delete;
  ~ByteInput();

  // The next `n` bytes (fewer only at the end of the input), not consumed.
  [[nodiscard]] Result<std::span<const std::uint8_t>, Error> peek(std::size_t n);
  void consume(std::size_t n);
  // The next line without its "\n" or "\r\n"; false at the end. A line longer than `max_length`
  // is an error (the bytes beyond the limit are never read). Valid until the next call.
  [[nodiscard]] Result<bool, Error> next_line(std::string_view& line, std::size_t max_length);
  // Drops bytes up to and including the next "\n" (past a line next_line() refused as too long).
  [[nodiscard]] Result<void, Error> skip_line();

  [[nodiscard]] std::uint64_t position() const { return consumed_ + begin_; }
  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  ByteInput() = default;
  // Reads more into the buffer, making room for at least `wanted` bytes from begin_.
  [[nodiscard]] Result<bool, Error> fill(std::size_t wanted);

  std::string name_;
  int fd_ = -1;
  bool owns_fd_ = false;
  bool eof_ = false;
  std::string buffer_;           // [begin_, end_) holds unconsumed bytes
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  std::uint64_t consumed_ = 0;   // bytes dropped from the front of buffer_ so far
};

class ByteOutput {
 public:
  // Creates or truncates `path`; "-" is standard output (not closed).
  [[nodiscard]] static Result<ByteOutput, Error> open(const std::string& path);
  [[nodiscard]] static ByteOutput to_memory(std::string& out);

  ByteOutput(ByteOutput&& other) noexcept;
  ByteOutput& operator=(ByteOutput&& other) noexcept;
  ByteOutput(const ByteOutput&) = delete;
  ByteOutput& operator=(const ByteOutput&) = delete;
  ~ByteOutput();

  // Room for at least `n` bytes (n <= kBufferSize): write there, then commit() what was used.
  [[nodiscard]] Result<char*, Error> reserve(std::size_t n);
  void commit(std::size_t n) { used_ += n; }
  [[nodiscard]] Result<void, Error> write(std::string_view bytes);
  [[nodiscard]] Result<void, Error> flush();
  // Overwrites bytes already written (BLF's header). Only where seekable().
  [[nodiscard]] Result<void, Error> write_at(std::uint64_t offset, std::string_view bytes);
  [[nodiscard]] bool seekable() const { return memory_ != nullptr || seekable_; }
  [[nodiscard]] std::uint64_t position() const { return flushed_ + used_; }
  [[nodiscard]] Result<void, Error> close();
  [[nodiscard]] const std::string& name() const { return name_; }

  static constexpr std::size_t kBufferSize = 64 * 1024;

 private:
  ByteOutput() = default;
  [[nodiscard]] Error io_error(int error) const;

  std::string name_;
  int fd_ = -1;
  bool owns_fd_ = false;
  bool seekable_ = false;
  std::string* memory_ = nullptr;
  std::vector<char> buffer_;
  std::size_t used_ = 0;
  std::uint64_t flushed_ = 0;
};

}  // namespace anglegw::protocol::detail
