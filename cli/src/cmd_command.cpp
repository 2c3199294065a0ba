// anglegw command: one authenticated command to a running gateway, as a bench tester sends it. A
// NOP first (resent until answered) teaches the freshness, then the command goes with the next
// freshness and its MAC; the CALIB_ACK's result is printed. Exit 0 DONE, 1 refused, 3 no answer.

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "anglegw/config/binding.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/command_key.hpp"
#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/protocol/command_frame.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/transport.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {
namespace {

using gateway::Command;
using gateway::CommandResult;

constexpr std::array<const char*, 11> kResultNames = {
    "DONE",         "REFUSED_DISABLED", "REFUSED_RATE_TOO_HIGH", "REFUSED_NO_VALID_ANGLE",
    "REFUSED_UNKNOWN_COMMAND", "REFUSED_NO_EOL_SET", "FAILED_STORE", "REFUSED_BUSY",
    "REFUSED_E2E",  "REFUSED_AUTH",     "REFUSED_NO_KEY"};
constexpr std::int64_t kNopResendMs = 250;

const std::map<std::string, Command>& command_names() {
  static const std::map<std::string, Command> names{{"nop", Command::kNop},
                                                    {"set-zero", Command::kSetZero},
                                                    {"clear-zero", Command::kClearZero},
                                                    {"reset-online", Command::kResetOnline},
                                                    {"save", Command::kSave}};
  return names;
}

struct CommandFlags {
  std::string config_path, iface, iface_in, iface_out, key, name;
  int sensor = 1;
  double timeout_s = 1.0;
  bool json = false;
};

struct Ack {
  int result = -1;
  std::uint32_t freshness = 0;
};

class Tester {
 public:
  Tester(const protocol::ResolvedRoles& roles, protocol::Transport& in, protocol::Transport& out)
      : roles_(roles), in_(in), out_(out), sealer_(roles.message(protocol::MessageSlot::kCalibCmd)->e2e) {
    // Not 0 every time: consecutive one-shot testers would repeat each other's first counter.
    sealer_.set_next_counter(static_cast<std::uint8_t>(::getpid() & 0x0F));
  }

  // Sends `frame` (resent every `resend_ms` when > 0) until an ack echoing command and sequence
  // arrives or `deadline` passes.
  std::optional<Ack> exchange(protocol::Frame frame, std::chrono::steady_clock::time_point deadline,
                              std::int64_t resend_ms) {
    const auto* ack_message = roles_.message(protocol::MessageSlot::kCalibAck);
    const auto command = roles_.read(protocol::Role::kCommand, frame.payload());
    const auto sequence = roles_.read(protocol::Role::kCommandSequence, frame.payload());
    auto next_send = std::chrono::steady_clock::now();
    std::array<protocol::Frame, 32> batch{};
    for (;;) {
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) return std::nullopt;
      if (now >= next_send) {
        protocol::Frame sealed = frame;
        sealer_.seal(sealed.payload());
        if (auto sent = out_.send(sealed); !sent) throw CliError(protocol::to_error(sent.error()).with_context("command"));
        next_send = resend_ms > 0 ? now + std::chrono::milliseconds(resend_ms) : std::chrono::steady_clock::time_point::max();
      }
      const auto wait = std::min(deadline, next_send) - std::chrono::steady_clock::now();
      const int wait_ms = static_cast<int>(std::max<std::int64_t>(
          1, std::chrono::duration_cast<std::chrono::milliseconds>(wait).count()));
      auto received = in_.receive_wait(batch, wait_ms);
      if (!received) throw CliError(protocol::to_error(received.error()).with_context("command"));
      for (std::size_t i = 0; i < *received; ++i) {
        const protocol::Frame& f = batch[i];
        if (ack_message == nullptr || protocol::FrameKey{f.id, f.extended} != ack_message->key() || !ack_message->fits(f)) {
          continue;
        }
        protocol::E2eChecker checker(ack_message->e2e);  // the CRC; counters are the gateway's
        if (!checker.check(f.payload(), 0).accepted()) continue;
        if (roles_.read(protocol::Role::kAckCommand, f.payload()) != command ||
            roles_.read(protocol::Role::kAckSequence, f.payload()) != sequence) {
          continue;  // another tester's answer
        }
        return Ack{static_cast<int>(roles_.read(protocol::Role::kAckResult, f.payload()).value_or(-1)),
                   static_cast<std::uint32_t>(roles_.read(protocol::Role::kAckFreshness, f.payload()).value_or(0))};
      }
    }
  }

 private:
  const protocol::ResolvedRoles& roles_;
  protocol::Transport& in_;
  protocol::Transport& out_;
  protocol::E2eSealer sealer_;
};

protocol::Transport open_transport(const std::string& iface, const protocol::BoundMessage* receive) {
  protocol::TransportOptions options;
  options.interface = iface;
  if (receive != nullptr) {
    options.filters.push_back(receive->extended ? protocol::CanFilter::extended_id(receive->id)
                                                : protocol::CanFilter::standard(receive->id));
  } else {
    options.receive_nothing = true;
  }
  auto opened = protocol::Transport::open(options);
  if (!opened) throw CliError(protocol::to_error(opened.error()).with_context("command"));
  return std::move(opened).value();
}

void print(const CommandFlags& flags, const std::optional<Ack>& ack) {
  const char* result = ack && ack->result >= 0 && static_cast<std::size_t>(ack->result) < kResultNames.size()
                           ? kResultNames[static_cast<std::size_t>(ack->result)]
                           : "UNKNOWN";
  if (flags.json) {
    if (ack) {
      std::printf("{\"command\":\"%s\",\"sensor\":%d,\"result\":\"%s\",\"result_code\":%d,\"freshness\":%u}\n",
                  flags.name.c_str(), flags.sensor, result, ack->result, ack->freshness);
    } else {
      std::printf("{\"command\":\"%s\",\"sensor\":%d,\"result\":null}\n", flags.name.c_str(), flags.sensor);
    }
  } else if (ack) {
    std::printf("%s: %s (freshness %u)\n", flags.name.c_str(), result, ack->freshness);
  }
  if (std::fflush(stdout) != 0) throw CliError(stdout_write_error(errno, "command"));
}

Outcome run_command(CommandFlags flags) {
  const Command command = command_names().at(flags.name);
  if (command != Command::kNop && flags.key.empty()) {
    throw CliError(Error::usage("command: " + flags.name + " is authenticated: give --key FILE"));
  }
  std::optional<protocol::CommandAuthenticator> authenticator;
  if (!flags.key.empty()) {
    auto key = gateway::load_command_key(flags.key);
    if (!key) throw CliError(key.error().with_context("command"));
    auto created = protocol::CommandAuthenticator::create(key.value());
    if (!created) throw CliError(created.error().with_context("command"));
    authenticator.emplace(std::move(created).value());
  }
  config::GatewayConfig config;
  if (!flags.config_path.empty()) {
    auto loaded = config::load_config(flags.config_path, config);
    if (!loaded) throw CliError(loaded.error());
    config = loaded.value();
  }
  config::SensorConfig sensor;
  for (const auto& configured : config.sensors)
    if (configured.number == flags.sensor) sensor = configured;
  sensor.number = flags.sensor;
  sensor.enabled = true;
  config.sensors = {sensor};
  auto binding = config::bind(config);
  if (!binding) throw CliError(binding.error().with_context("command"));
  const protocol::ResolvedRoles* roles = binding->roles(flags.sensor);
  if (roles == nullptr || roles->message(protocol::MessageSlot::kCalibCmd) == nullptr ||
      roles->message(protocol::MessageSlot::kCalibAck) == nullptr) {
    throw CliError(Error::bad_data("command: sensor " + std::to_string(flags.sensor) + " has no calib_cmd/calib_ack message"));
  }
  const std::string in_name = flags.iface_in.empty() ? flags.iface : flags.iface_in;
  const std::string out_name = flags.iface_out.empty() ? flags.iface : flags.iface_out;
  if (in_name.empty() || out_name.empty()) throw CliError(Error::usage("command: give --iface (or --iface-in and --iface-out)"));
  protocol::Transport in = open_transport(in_name, roles->message(protocol::MessageSlot::kCalibAck));
  std::optional<protocol::Transport> separate_out;
  if (out_name != in_name) separate_out.emplace(open_transport(out_name, nullptr));
  Tester tester(*roles, in, separate_out ? *separate_out : in);

  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(flags.timeout_s * 1e6));
  // A sequence of our own (the pid's low bits), so another tester's answers are told apart.
  const auto sequence = static_cast<std::uint8_t>(::getpid() & 0xFF);
  protocol::Frame nop;
  if (!protocol::write_command(*roles, nullptr, 0, sequence, 0, nop)) throw CliError(Error::bad_data("command: CALIB_CMD"));
  // A one-shot tester's E2E counter cannot follow the last tester's: its first frame may be
  // refused (REFUSED_E2E: a repeated counter), which brings the gateway's checker in step; the
  // next NOP then passes.
  std::optional<Ack> ack = tester.exchange(nop, deadline, kNopResendMs);
  while (ack && ack->result == static_cast<int>(CommandResult::kRefusedE2e)) ack = tester.exchange(nop, deadline, kNopResendMs);
  if (ack && command != Command::kNop && ack->result == static_cast<int>(CommandResult::kDone)) {
    protocol::Frame frame;
    const auto value = static_cast<std::uint8_t>(command);
    if (ack->freshness >= protocol::kFreshnessMax ||
        !protocol::write_command(*roles, &*authenticator, value, static_cast<std::uint8_t>(sequence + 1),
                                 ack->freshness + 1, frame)) {
      throw CliError(Error::bad_data("command: the freshness counter is spent: a new key and freshness file are needed"));
    }
    ack = tester.exchange(frame, deadline, 0);
  }
  print(flags, ack);
  if (!ack) {
    throw CliError(Error::io("command: " + flags.name + ": no CALIB_ACK from sensor " + std::to_string(flags.sensor) +
                             " within " + std::to_string(flags.timeout_s) + " s on " + in_name));
  }
  if (ack->result != static_cast<int>(CommandResult::kDone)) {
    const char* name = ack->result >= 0 && static_cast<std::size_t>(ack->result) < kResultNames.size()
                           ? kResultNames[static_cast<std::size_t>(ack->result)]
                           : "an unknown result";
    std::fprintf(stderr, "anglegw: command: %s refused: %s\n", flags.name.c_str(), name);
    return ErrorKind::kBadData;
  }
  return {};
}

void register_command(CLI::App& app, Outcome& outcome) {
  auto flags = std::make_shared<CommandFlags>();
  CLI::App* cmd = app.add_subcommand(
      "command", "Send one authenticated command to a running gateway and print its CALIB_ACK "
                 "(learns the freshness with a NOP first)");
  cmd->add_option("name", flags->name, "nop, set-zero, clear-zero, reset-online or save")
      ->required()
      ->check(CLI::IsMember({"nop", "set-zero", "clear-zero", "reset-online", "save"}));
  cmd->add_option("--iface", flags->iface, "CAN interface to send on and listen to, e.g. vcan0");
  cmd->add_option("--iface-in", flags->iface_in, "interface the gateway answers on (its iface_out)");
  cmd->add_option("--iface-out", flags->iface_out, "interface the gateway listens to (its iface_in)");
  cmd->add_option("--sensor", flags->sensor, "sensor 1 or 2 (default 1)")->check(in_range(1, 2));
  cmd->add_option("--key", flags->key, "the command key file ([gateway] command_key_file); needed but for nop");
  cmd->add_option("--config", flags->config_path, "gateway configuration whose CALIB_CMD/CALIB_ACK layout to speak");
  cmd->add_option("--timeout", flags->timeout_s, "seconds to wait for the answers in all (default 1)")
      ->check(in_range(0.01, 60));
  cmd->add_flag("--json", flags->json, "print the result as one JSON object");
  cmd->callback([flags, &outcome] { outcome = run_command(*flags); });
}

const CommandRegistration kRegistration{95, register_command};

}  // namespace
}  // namespace anglegw::cli
