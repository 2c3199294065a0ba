#pragma once
// Each subcommand lives in its own file and registers itself here, so adding a command
// touches no shared file. main.cpp builds the CLI11 app from the registry and is the one place
// that turns an error's kind into the exit code (anglegw::exit_code, common/error.hpp).

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "anglegw/common/error.hpp"

namespace anglegw::cli {

// Thrown by a command at the edge; main prints "anglegw: <message>" and exits with the code of
// the error's kind.
class CliError : public std::runtime_error {
 public:
  explicit CliError(Error error) : std::runtime_error(error.message), error_(std::move(error)) {}
  [[nodiscard]] const Error& error() const noexcept { return error_; }

 private:
  Error error_;
};

// Every numeric flag has a range: a finite number in [lo, hi], else CLI11 refuses it naming the
// flag, a usage error (exit 2). NaN and infinities never pass, so
// no unchecked value reaches a float-to-integer cast.
//   cmd->add_option("--stats", flags.stats_s, "...")->check(in_range(0, 86400));
[[nodiscard]] inline CLI::Validator in_range(double lo, double hi) {
  std::string description = "in [" + CLI::detail::to_string(lo) + ", " + CLI::detail::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, description](std::string& input) -> std::string {
        char* end = nullptr;
        const double value = std::strtod(input.c_str(), &end);
        if (input.empty() || end != input.c_str() + input.size() || !std::isfinite(value))
          return "'" + input + "' is not a finite number";
        if (value >= lo && value <= hi) return {};
        return "'" + input + "' must be " + description;
      },
      description);
}

// A failed write to stdout (errno `error`): the reader went away (EPIPE: a normal stop, exit 0,
// nothing printed) or an I/O error (exit 3).
[[nodiscard]] inline Error stdout_write_error(int error, const std::string& command) {
  if (error == EPIPE) return Error::output_closed(command + ": stdout: the reader went away");
  return Error::io(command + ": stdout: " + std::strerror(error));
}

// What a command's callback reports when it returns: nothing for success, else the kind of the
// trouble it counted and survived (malformed lines skipped while the rest was processed).
using Outcome = std::optional<ErrorKind>;

// A command adds its subcommand to `app`; its callback reports through `outcome`.
using RegisterFunction = void (*)(CLI::App& app, Outcome& outcome);

struct CommandEntry {
  int order;  // position in --help
  RegisterFunction register_function;
};

std::vector<CommandEntry>& command_registry();

struct CommandRegistration {
  CommandRegistration(int order, RegisterFunction function) {
    command_registry().push_back({order, function});
  }
};

}  // namespace anglegw::cli
