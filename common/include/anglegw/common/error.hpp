#pragma once
// The project's one error type: what went wrong (a message for people, `file:line:col: ...`
// where a file is at fault) and of which kind. The kind decides the exit code, in one place
// (exit_code below), so every command exits the way the README's table says.
//
//   Result<Config, Error> load(...) { ... return unexpected(Error::bad_data(path + ":3:7: ...")); }
//   if (!loaded) return exit_code(loaded.error().kind);

#include <ostream>
#include <string>
#include <utility>

namespace anglegw {

enum class ErrorKind : unsigned char {
  kBadData,  // a malformed file, frame or value: exit 1
  kUsage,    // a bad command line or a request that cannot apply: exit 2
  kIo,       // the system said no: a file or interface missing, a write failed: exit 3
  // The reader of the output went away (EPIPE: `anglegw ... | head -1`): a normal stop, exit 0
  // and nothing more printed, as can-utils do; the command still ends cleanly (stores saved).
  kOutputClosed,
};

struct Error {
  ErrorKind kind = ErrorKind::kBadData;
  std::string message;

  [[nodiscard]] static Error bad_data(std::string message) { return {ErrorKind::kBadData, std::move(message)}; }
  [[nodiscard]] static Error usage(std::string message) { return {ErrorKind::kUsage, std::move(message)}; }
  [[nodiscard]] static Error io(std::string message) { return {ErrorKind::kIo, std::move(message)}; }
  [[nodiscard]] static Error output_closed(std::string message) {
    return {ErrorKind::kOutputClosed, std::move(message)};
  }
  // The same error with `context: ` in front (which file, which sensor).
  [[nodiscard]] Error with_context(const std::string& context) const& { return {kind, context + ": " + message}; }
};

// "message" (the kind is for the exit code, not for people).
inline std::ostream& operator<<(std::ostream& out, const Error& error) { return out << error.message; }

// The process exit codes of the README: 0 success (and a closed output), 1 bad data, 2 usage,
// 3 I/O or system error.
inline constexpr int kExitSuccess = 0;
[[nodiscard]] constexpr int exit_code(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::kBadData: return 1;
    case ErrorKind::kUsage: return 2;
    case ErrorKind::kIo: return 3;
    case ErrorKind::kOutputClosed: return kExitSuccess;
  }
  return 1;
}

}  // namespace anglegw
