// anglegw: the one CLI. Subcommands register themselves (command_registry.hpp); this file maps
// what they report, and every error they throw, to the exit code of its kind: the only place
// that knows the numbers (README, "Exit codes").

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>

#include "anglegw/common/version.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

namespace {

int fail(ErrorKind kind, const char* message) {
  std::fprintf(stderr, "anglegw: %s\n", message);
  return exit_code(kind);
}

// What was printed on stdout must have arrived: a write that failed (a full disk, /dev/full) is an
// I/O error; a reader that went away (EPIPE, `| head -1`) is a normal end.
int stdout_outcome() {
  const bool failed = std::fflush(stdout) != 0 || std::ferror(stdout) != 0;
  if (!failed) return kExitSuccess;
  const int error = errno;
  pollfd out{STDOUT_FILENO, 0, 0};
  const bool reader_gone = error == EPIPE || (::poll(&out, 1, 0) == 1 && (out.revents & POLLERR) != 0);
  if (reader_gone) return kExitSuccess;
  std::fprintf(stderr, "anglegw: stdout: write failed: %s\n", std::strerror(error));
  return exit_code(ErrorKind::kIo);
}

}  // namespace
}  // namespace anglegw::cli

int main(int argc, char** argv) {
  using namespace anglegw::cli;
  using anglegw::ErrorKind;
  // A closed stdout is an EPIPE the commands handle (a normal stop), never a kill by SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"anglegw " ANGLEGW_VERSION
               " - CAN-bus gateway for Hall-effect angle sensors: raw x/y frames in over SocketCAN,\n"
               "calibrated angle frames out, defined by a DBC file.",
               "anglegw"};
  app.set_version_flag("--version", "anglegw " ANGLEGW_VERSION);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad data (a malformed file or frame), 2 usage error, 3 I/O or system "
      "error (README: per command).\nAngles in files, frames and on the command line are in degrees.\n"
      "Run 'anglegw COMMAND --help' for a command's options.");

  Outcome outcome;
  auto& registry = command_registry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const CommandEntry& a, const CommandEntry& b) { return a.order < b.order; });
  for (const CommandEntry& entry : registry) entry.register_function(app, outcome);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& done) {  // --help, --version
    return app.exit(done);
  } catch (const CLI::ParseError& error) {
    std::fprintf(stderr, "anglegw: %s\nRun 'anglegw --help' or 'anglegw COMMAND --help' for the options.\n",
                 error.what());
    return anglegw::exit_code(ErrorKind::kUsage);
  } catch (const CliError& error) {
    if (error.error().kind == ErrorKind::kOutputClosed) return anglegw::kExitSuccess;  // nothing more printed
    return fail(error.error().kind, error.what());
  } catch (const std::exception& error) {
    return fail(ErrorKind::kIo, error.what());
  }
  if (const int code = stdout_outcome(); code != anglegw::kExitSuccess) return code;
  return outcome ? anglegw::exit_code(*outcome) : anglegw::kExitSuccess;
}
