#pragma once
// Each subcommand lives in its own file and registers itself here, so adding a command
// touches no shared file. main.cpp builds the CLI11 app from the registry.

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace anglegw::cli {

// Exit codes, documented in `anglegw --help`.
enum ExitCode : int {
  kExitSuccess = 0,
  kExitBadData = 1,   // a malformed file or frame
  kExitUsage = 2,     // bad command line
  kExitIoError = 3,   // I/O or system error
};

// Thrown by a command at the edge; main prints "anglegw: <what>: <why>" and exits with `code`.
class CliError : public std::runtime_error {
 public:
  CliError(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  [[nodiscard]] ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

// A command adds its subcommand to `app`; its callback returns through `exit_code`.
using RegisterFunction = void (*)(CLI::App& app, int& exit_code);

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
