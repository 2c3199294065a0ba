#pragma once
// CALIB_CMD in, CALIB_ACK out: the command frame's E2E check (a bad CRC, a repeated or an old
// counter is refused), `commands_enabled`, the COMMAND value, and the authentication of every
// state-changing command (SecOC style, protocol/command_mac.hpp): the MAC with the configured key
// over the data id, the command and a freshness value above the last one accepted. NOP needs no
// MAC and teaches the freshness (every CALIB_ACK carries it). What a command does is the
// pipeline's (it owns the state commands change); making the new freshness durable is the owner's.

#include <cstdint>

#include "anglegw/gateway/pipeline_values.hpp"
#include "anglegw/protocol/command_mac.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::gateway {

struct CommandRequest {
  double command_value = -1.0;  // COMMAND as received (-1 when the role is missing)
  double sequence = 0.0;        // SEQUENCE, echoed in the ack
  Command command = Command::kNop;
  bool refused = false;         // refusal says why; command is then not to be run
  CommandResult refusal = CommandResult::kDone;
  std::uint32_t freshness = 0;  // an authenticated command's full freshness value
};

class CommandHandler {
 public:
  // REFUSED_AUTH and REFUSED_E2E answers: at most one per this interval (a flood of forgeries gets
  // few answers; every refusal is counted).
  static constexpr std::int64_t kAuthRefusalAckSpacingNs = 100'000'000;

  CommandHandler() = default;
  explicit CommandHandler(const protocol::E2eConfig& e2e) noexcept : checker_(e2e) {}

  // Checks, decodes and authenticates a CALIB_CMD frame received at `now_ns`; one whose FD flag or
  // length is not CALIB_CMD's is refused as an E2E length error, never decoded. An authenticated
  // command's freshness becomes the last accepted one at once (in memory: a frame is never taken
  // twice, whatever then happens to it).
  [[nodiscard]] CommandRequest receive(const protocol::ResolvedRoles& roles, const protocol::Frame& frame,
                                       bool commands_enabled, std::int64_t now_ns) noexcept;
  // CALIB_ACK for `request` with `result` and the current freshness into `frame`, not sealed;
  // false when the slot is unbound.
  bool ack(const protocol::ResolvedRoles& roles, const CommandRequest& request, CommandResult result,
           protocol::Frame& frame) const noexcept;
  // Whether a REFUSED_AUTH or REFUSED_E2E answer may go out at `now_ns` (and takes the slot if so).
  bool take_auth_refusal_ack(std::int64_t now_ns) noexcept;

  [[nodiscard]] const protocol::E2eChecker& checker() const noexcept { return checker_; }
  // A reload: the new protection, the history of this one (see E2eChecker::adopt_history).
  void set_e2e(const protocol::E2eConfig& e2e) noexcept;
  // The key's authenticator (owned by the gateway), or nullptr: no key, commands refused.
  void set_authenticator(const protocol::CommandAuthenticator* authenticator) noexcept { authenticator_ = authenticator; }
  // The last accepted freshness value (from the freshness file at start).
  [[nodiscard]] std::uint32_t freshness() const noexcept { return freshness_; }
  void set_freshness(std::uint32_t value) noexcept { freshness_ = value; }

 private:
  // REFUSED_AUTH or REFUSED_NO_KEY, or kDone with request.freshness set.
  CommandResult authenticate(const protocol::ResolvedRoles& roles, std::span<const std::uint8_t> payload,
                             CommandRequest& request) noexcept;

  protocol::E2eChecker checker_;
  const protocol::CommandAuthenticator* authenticator_ = nullptr;
  std::uint16_t data_id_ = 0;
  std::uint32_t freshness_ = 0;
  std::int64_t last_auth_refusal_ack_ns_ = 0;
  bool auth_refusal_acked_ = false;
};

}  // namespace anglegw::gateway
