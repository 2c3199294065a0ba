#pragma once
// Each subcommand lives in its own file and registers itself here, so adding a command
// touches no shared file. main.cpp builds the CLI11 app from the registry and is the one place
// that turns an error's kind into the exit code (anglegw::exit_code, common/error.hpp).

#include <CLI/CLI.hpp>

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
