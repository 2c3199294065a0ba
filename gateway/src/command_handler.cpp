#include "anglegw/gateway/command_handler.hpp"

#include <algorithm>

namespace anglegw::gateway {

using protocol::MessageSlot;
using protocol::Role;

CommandRequest CommandHandler::receive(const protocol::ResolvedRoles& roles, const protocol::Frame& frame,
                                       bool commands_enabled, std::int64_t now_ns) noexcept {
  CommandRequest request;
  const auto payload = frame.payload();
  const protocol::BoundMessage* message = roles.message(MessageSlot::kCalibCmd);
  const protocol::E2eResult e2e =
      message != nullptr && message->fits(frame) ? checker_.check(payload, now_ns) : checker_.reject_length();
  request.command_value = roles.read(Role::kCommand, payload).value_or(-1.0);
  request.sequence = roles.read(Role::kCommandSequence, payload).value_or(0.0);
  const auto refuse = [&request](CommandResult why) {
    request.refused = true;
    request.refusal = why;
  };
  if (!e2e.accepted()) {
    refuse(CommandResult::kRefusedE2e);
  } else if (!commands_enabled) {
    refuse(CommandResult::kRefusedDisabled);
  } else if (request.command_value < 0 || request.command_value > 255) {
    refuse(CommandResult::kRefusedUnknownCommand);
  } else {
    request.command = static_cast<Command>(static_cast<int>(request.command_value));
  }
  return request;
}

bool CommandHandler::ack(const protocol::ResolvedRoles& roles, const CommandRequest& request, CommandResult result,
                         protocol::Frame& frame) noexcept {
  if (!roles.prepare(MessageSlot::kCalibAck, frame)) return false;
  const auto payload = frame.payload();
  roles.write(Role::kAckCommand, std::clamp(request.command_value, 0.0, 255.0), payload);
  roles.write(Role::kAckSequence, request.sequence, payload);
  roles.write(Role::kAckResult, static_cast<double>(static_cast<int>(result)), payload);
  return true;
}

void CommandHandler::set_e2e(const protocol::E2eConfig& e2e) noexcept {
  protocol::E2eChecker checker(e2e);
  checker.adopt_history(checker_);
  checker_ = checker;
}

}  // namespace anglegw::gateway
