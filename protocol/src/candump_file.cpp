// candump log files: a line reader with stop-at-first-error or skip-and-count, and a writer.

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

#include "anglegw/protocol/candump.hpp"

namespace anglegw::protocol {
namespace {

constexpr std::size_t kKeptErrors = 10;

std::string io_message(const std::string& name, int error) { return name + ": " + std::strerror(error); }

}  // namespace

Error to_error(const CandumpFileError& error) {
  return {error.io ? ErrorKind::kIo : ErrorKind::kBadData, error.message};
}

struct CandumpReader::Impl {
  std::string name;
  ReadMode mode = ReadMode::kStopAtFirstError;
  std::FILE* file = nullptr;  // owned, or null when reading from `text`
  std::string text;
  std::size_t text_pos = 0;
  char* line_buffer = nullptr;  // getline() buffer, reused
  std::size_t line_capacity = 0;
  std::size_t line_number = 0;
  std::size_t records = 0;
  std::size_t skipped = 0;
  std::size_t malformed = 0;
  std::vector<std::string> errors;

  ~Impl() {
    if (file != nullptr) std::fclose(file);
    std::free(line_buffer);
  }

  // Next line without its newline; false at the end. Sets `error` on an I/O failure.
  bool read_line(std::string_view& line, int& error) {
    error = 0;
    if (file == nullptr) {
      if (text_pos >= text.size()) return false;
      const std::size_t end = text.find('\n', text_pos);
      const std::size_t stop = end == std::string::npos ? text.size() : end;
      line = std::string_view(text).substr(text_pos, stop - text_pos);
      text_pos = end == std::string::npos ? text.size() : end + 1;
      return true;
    }
    errno = 0;
    const ssize_t n = ::getline(&line_buffer, &line_capacity, file);
    if (n < 0) {
      if (std::ferror(file) != 0) error = errno != 0 ? errno : EIO;
      return false;
    }
    line = std::string_view(line_buffer, static_cast<std::size_t>(n));
    return true;
  }
};

CandumpReader::CandumpReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CandumpReader::CandumpReader(CandumpReader&&) noexcept = default;
CandumpReader& CandumpReader::operator=(CandumpReader&&) noexcept = default;
CandumpReader::~CandumpReader() = default;

Result<CandumpReader, CandumpFileError> CandumpReader::open(const std::string& path, ReadMode mode) {
  std::FILE* file = std::fopen(path.c_str(), "re");
  if (file == nullptr) return unexpected(CandumpFileError{io_message(path, errno), 0, true});
  auto impl = std::make_unique<Impl>();
  impl->name = path;
  impl->mode = mode;
  impl->file = file;
  return CandumpReader(std::move(impl));
}

CandumpReader CandumpReader::from_string(std::string text, std::string name, ReadMode mode) {
  auto impl = std::make_unique<Impl>();
  impl->name = std::move(name);
  impl->mode = mode;
  impl->text = std::move(text);
  return CandumpReader(std::move(impl));
}

Result<bool, CandumpFileError> CandumpReader::next(LogRecord& out) {
  Impl& s = *impl_;
  std::string_view line;
  int error = 0;
  while (s.read_line(line, error)) {
    ++s.line_number;
    auto parsed = parse_candump_line(line);
    if (parsed) {
      out = *parsed;
      ++s.records;
      return true;
    }
    if (parsed.error().code == CandumpErrorCode::kNotARecord) {
      ++s.skipped;
      continue;
    }
    std::string message = s.name + ":" + std::to_string(s.line_number) + ": " +
                          std::string(parsed.error().reason());
    if (s.mode == ReadMode::kStopAtFirstError)
      return unexpected(CandumpFileError{std::move(message), s.line_number, false});
    ++s.malformed;
    if (s.errors.size() < kKeptErrors) s.errors.push_back(std::move(message));
  }
  if (error != 0) return unexpected(CandumpFileError{io_message(s.name, error), 0, true});
  return false;
}

std::size_t CandumpReader::line_number() const { return impl_->line_number; }
std::size_t CandumpReader::records() const { return impl_->records; }
std::size_t CandumpReader::skipped_lines() const { return impl_->skipped; }
std::size_t CandumpReader::malformed_lines() const { return impl_->malformed; }
const std::vector<std::string>& CandumpReader::first_errors() const { return impl_->errors; }

struct CandumpWriter::Impl {
  std::string name;
  FractionDigits digits = FractionDigits::k6;
  std::FILE* file = nullptr;
  bool owned = false;
  std::size_t records = 0;

  ~Impl() {
    if (file != nullptr) {
      if (owned) std::fclose(file);
      else std::fflush(file);
    }
  }
};

CandumpWriter::CandumpWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CandumpWriter::CandumpWriter(CandumpWriter&&) noexcept = default;
CandumpWriter& CandumpWriter::operator=(CandumpWriter&&) noexcept = default;
CandumpWriter::~CandumpWriter() = default;

Result<CandumpWriter, CandumpFileError> CandumpWriter::open(const std::string& path, FractionDigits digits) {
  std::FILE* file = std::fopen(path.c_str(), "we");
  if (file == nullptr) return unexpected(CandumpFileError{io_message(path, errno), 0, true});
  auto impl = std::make_unique<Impl>();
  impl->name = path;
  impl->digits = digits;
  impl->file = file;
  impl->owned = true;
  return CandumpWriter(std::move(impl));
}

CandumpWriter CandumpWriter::to_stream(std::FILE* stream, std::string name, FractionDigits digits) {
  auto impl = std::make_unique<Impl>();
  impl->name = std::move(name);
  impl->digits = digits;
  impl->file = stream;
  return CandumpWriter(std::move(impl));
}

Result<void, CandumpFileError> CandumpWriter::write(const Frame& frame, std::string_view interface) {
  Impl& s = *impl_;
  if (s.file == nullptr) return unexpected(CandumpFileError{s.name + ": writer is closed", 0, true});
  char buffer[kMaxCandumpLineLength + 1];
  const std::size_t n = format_candump_line(frame, interface, std::span<char>(buffer, kMaxCandumpLineLength), s.digits);
  buffer[n] = '\n';
  if (std::fwrite(buffer, 1, n + 1, s.file) != n + 1)
    return unexpected(CandumpFileError{io_message(s.name, errno != 0 ? errno : EIO), 0, true});
  ++s.records;
  return {};
}

Result<void, CandumpFileError> CandumpWriter::write(const LogRecord& record) {
  return write(record.frame, record.interface_name());
}

Result<void, CandumpFileError> CandumpWriter::flush() {
  Impl& s = *impl_;
  if (s.file != nullptr && std::fflush(s.file) != 0)
    return unexpected(CandumpFileError{io_message(s.name, errno), 0, true});
  return {};
}

Result<void, CandumpFileError> CandumpWriter::close() {
  Impl& s = *impl_;
  if (s.file == nullptr) return {};
  std::FILE* file = std::exchange(s.file, nullptr);
  const int rc = s.owned ? std::fclose(file) : std::fflush(file);
  if (rc != 0) return unexpected(CandumpFileError{io_message(s.name, errno), 0, true});
  return {};
}

std::size_t CandumpWriter::records() const { return impl_->records; }

}  // namespace anglegw::protocol
