// anglegw monitor: prints frames received on a CAN interface, candump -L style or as JSON lines, or
// writes them to a log (candump, ASC or BLF).

#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/transport.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

struct MonitorOptions {
  std::string iface;
  std::uint64_t count = 0;
  bool json = false;
  std::string output;
  LogFlags log_flags;
};

void print_json(const protocol::Frame& frame, std::string_view iface) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::array<char, 2 * protocol::kMaxFdLength + 1> hex{};
  const std::size_t length = frame.is_rtr() ? 0 : frame.length;
  for (std::size_t i = 0; i < length; ++i) {
    hex[2 * i] = kHex[frame.data[i] >> 4];
    hex[2 * i + 1] = kHex[frame.data[i] & 0xF];
  }
  hex[2 * length] = '\0';
  std::printf(
      "{\"timestamp\":%lld.%06lld,\"iface\":\"%.*s\",\"id\":%u,\"extended\":%s,\"fd\":%s,\"brs\":%s,"
      "\"esi\":%s,\"rtr\":%s,\"error\":%s,\"length\":%u,\"data\":\"%s\"}\n",
      static_cast<long long>(frame.timestamp_ns / 1'000'000'000),
      static_cast<long long>(frame.timestamp_ns % 1'000'000'000 / 1000), static_cast<int>(iface.size()), iface.data(),
      frame.id, frame.extended ? "true" : "false", frame.is_fd() ? "true" : "false",
      (frame.flags & protocol::kFlagBrs) != 0 ? "true" : "false",
      (frame.flags & protocol::kFlagEsi) != 0 ? "true" : "false", frame.is_rtr() ? "true" : "false",
      frame.is_error() ? "true" : "false", static_cast<unsigned>(frame.length), hex.data());
}

Outcome run_monitor(const MonitorOptions& options) {
  if (options.json && !options.output.empty()) throw CliError(Error::usage("monitor: --json prints frames, --output writes a log: give one"));
  std::optional<protocol::LogWriter> log;
  if (!options.output.empty()) {
    auto opened = protocol::LogWriter::open(options.output, log_write_options(options.log_flags));
    if (!opened) throw cli_error(opened.error(), "monitor");
    log.emplace(std::move(opened).value());
  }
  protocol::TransportOptions transport_options;
  transport_options.interface = options.iface;
  auto opened = protocol::Transport::open(transport_options);
  if (!opened) throw CliError(protocol::to_error(opened.error()).with_context("monitor"));
  protocol::Transport transport = std::move(opened).value();
  transport.set_event_handler([](const protocol::TransportEvent& event) {
    std::array<char, 160> line{};
    const std::size_t n = protocol::describe(event, line);
    std::fprintf(stderr, "anglegw monitor: %.*s\n", static_cast<int>(n), line.data());
  });

  // SIGINT/SIGTERM end the loop cleanly (counters printed) instead of killing the process.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigprocmask(SIG_BLOCK, &signals, nullptr);
  const int signal_fd = signalfd(-1, &signals, SFD_CLOEXEC | SFD_NONBLOCK);
  if (signal_fd < 0) throw CliError(Error::io(std::string("monitor: signalfd: ") + std::strerror(errno)));

  std::array<protocol::Frame, 64> frames{};
  std::array<char, protocol::kMaxCandumpLineLength + 1> line{};
  std::uint64_t printed = 0;
  bool running = true;
  while (running && (options.count == 0 || printed < options.count)) {
    std::array<pollfd, 2> fds{pollfd{transport.fd(), POLLIN, 0}, pollfd{signal_fd, POLLIN, 0}};
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      ::close(signal_fd);
      throw CliError(Error::io(std::string("monitor: poll: ") + std::strerror(errno)));
    }
    if ((fds[1].revents & POLLIN) != 0) break;
    if ((fds[0].revents & POLLIN) == 0) continue;
    for (;;) {
      auto received = transport.receive_batch(frames);
      if (!received) {
        ::close(signal_fd);
        throw CliError(protocol::to_error(received.error()).with_context("monitor"));
      }
      if (*received == 0) break;
      for (std::size_t i = 0; i < *received && (options.count == 0 || printed < options.count); ++i) {
        if (log) {
          if (auto written = log->write(frames[i], options.iface); !written) {
            ::close(signal_fd);
            throw cli_error(written.error(), "monitor");
          }
        } else if (options.json) {
          print_json(frames[i], options.iface);
        } else {
          const std::size_t n = protocol::format_candump_line(frames[i], options.iface, line);
          line[n] = '\n';
          std::fwrite(line.data(), 1, n + 1, stdout);
        }
        ++printed;
      }
      if (options.count != 0 && printed >= options.count) break;
    }
    if (std::fflush(stdout) != 0) {
      const int error = errno;
      ::close(signal_fd);
      throw CliError(stdout_write_error(error, "monitor"));
    }
    if (log) {
      if (auto flushed = log->flush(); !flushed) {
        ::close(signal_fd);
        throw cli_error(flushed.error(), "monitor");
      }
    }
  }
  ::close(signal_fd);
  if (log) {
    if (auto closed = log->close(); !closed) throw cli_error(closed.error(), "monitor");
  }
  const auto& c = transport.counters();
  std::fprintf(stderr, "anglegw monitor: %s: %llu frames received, %llu dropped by the kernel, %llu error frames\n",
               options.iface.c_str(), static_cast<unsigned long long>(c.received),
               static_cast<unsigned long long>(c.kernel_dropped), static_cast<unsigned long long>(c.error_frames));
  if (std::fflush(stdout) != 0) throw CliError(stdout_write_error(errno, "monitor"));
  return {};
}

void register_monitor(CLI::App& app, Outcome& outcome) {
  auto options = std::make_shared<MonitorOptions>();
  CLI::App* command = app.add_subcommand(
      "monitor",
      "Print frames received on a CAN interface (candump -L format, or --json lines), or write them to a log "
      "(--output: candump, ASC or BLF)");
  command->add_option("--iface", options->iface, "CAN interface, e.g. vcan0")->required();
  command->add_option("--count", options->count, "Stop after N frames (default: until SIGINT/SIGTERM)")
      ->check(in_range(0, 1e15));
  command->add_flag("--json", options->json, "One JSON object per frame");
  command->add_option("--output", options->output,
                      "write the frames to this log instead of printing them ('-' = stdout; .asc and .blf names write "
                      "those formats)");
  add_log_output_options(*command, options->log_flags, true);
  command->callback([options, &outcome] { outcome = run_monitor(*options); });
}

const CommandRegistration kRegistration{90, register_monitor};

}  // namespace
}  // namespace anglegw::cli
