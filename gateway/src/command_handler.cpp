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
  } else if (request.command_value < 0 || request.command_value > static_cast<double>(Command::kSave)) {
    // Unknown values change nothing: refused as such before any MAC (which says nothing of them).
    refuse(CommandResult::kRefusedUnknownCommand);
  } else {
    request.command = static_cast<Command>(static_cast<int>(request.command_value));
    if (request.command != Command::kNop) {
      if (const CommandResult auth = authenticate(roles, payload, request); auth != CommandResult::kDone) refuse(auth);
    }
  }
  return request;
}

CommandResult CommandHandler::authenticate(const protocol::ResolvedRoles& roles, std::span<const std::uint8_t> payload,
                                           CommandRequest& request) noexcept {
  if (authenticator_ == nullptr) return CommandResult::kRefusedNoKey;
  const auto low_bits = roles.read(Role::kCommandFreshness, payload);
  const auto received_mac = roles.read(Role::kCommandMac, payload);
  if (!low_bits || !received_mac) return CommandResult::kRefusedAuth;
  const auto freshness = protocol::reconstruct_freshness(freshness_, static_cast<std::uint8_t>(*low_bits));
  if (!freshness) return CommandResult::kRefusedAuth;  // the counter is spent: a new key, a new file
  const auto expected = authenticator_->mac(data_id_, static_cast<std::uint8_t>(request.command_value),
                                            static_cast<std::uint8_t>(request.sequence), *freshness);
  if (!expected || static_cast<double>(*expected) != *received_mac) return CommandResult::kRefusedAuth;
  freshness_ = *freshness;
  request.freshness = *freshness;
  return CommandResult::kDone;
}

bool CommandHandler::ack(const protocol::ResolvedRoles& roles, const CommandRequest& request, CommandResult result,
                         protocol::Frame& frame) const noexcept {
  if (!roles.prepare(MessageSlot::kCalibAck, frame)) return false;
  const auto payload = frame.payload();
  roles.write(Role::kAckCommand, std::clamp(request.command_value, 0.0, 255.0), payload);
  roles.write(Role::kAckSequence, request.sequence, payload);
  roles.write(Role::kAckResult, static_cast<double>(static_cast<int>(result)), payload);
  roles.write(Role::kAckFreshness, static_cast<double>(freshness_), payload);
  return true;
}

bool CommandHandler::take_auth_refusal_ack(std::int64_t now_ns) noexcept {
  if (auth_refusal_acked_ && now_ns - last_auth_refusal_ack_ns_ < kAuthRefusalAckSpacingNs) return false;
  auth_refusal_acked_ = true;
  last_auth_refusal_ack_ns_ = now_ns;
  return true;
}

void CommandHandler::set_e2e(const protocol::E2eConfig& e2e) noexcept {
  protocol::E2eChecker checker(e2e);
  checker.adopt_history(checker_);
  checker_ = checker;
  data_id_ = e2e.data_id;
}

}  // namespace anglegw::gateway
