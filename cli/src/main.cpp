// anglegw: the one CLI. Subcommands register themselves (command_registry.hpp).

#include <algorithm>
#include <cstdio>
#include <exception>

#include "anglegw/common/version.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

}  // namespace anglegw::cli

int main(int argc, char** argv) {
  using namespace anglegw::cli;
  CLI::App app{"anglegw " ANGLEGW_VERSION
               " - CAN-bus gateway for Hall-effect angle sensors: raw x/y frames in over SocketCAN,\n"
               "calibrated angle frames out, defined by a DBC file.",
               "anglegw"};
  app.set_version_flag("--version", "anglegw " ANGLEGW_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad data (a malformed file or frame), 2 usage error, 3 I/O or system "
      "error.\nAngles in files, frames and on the command line are in degrees.\n"
      "Run 'anglegw COMMAND --help' for a command's options.");

  int exit_code = kExitSuccess;
  auto& registry = command_registry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const CommandEntry& a, const CommandEntry& b) { return a.order < b.order; });
  for (const CommandEntry& entry : registry) entry.register_function(app, exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? kExitSuccess : kExitUsage;
  } catch (const CliError& error) {
    std::fprintf(stderr, "anglegw: %s\n", error.what());
    return error.code();
  } catch (const std::exception& error) {
    std::fprintf(stderr, "anglegw: %s\n", error.what());
    return kExitIoError;
  }
  return exit_code;
}
