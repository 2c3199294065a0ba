#pragma once
// CALIB_CMD in, CALIB_ACK out: the command frame's E2E check (a bad CRC, a repeated or an old
// counter is refused: a stranger on the bus must not zero the angle), `commands_enabled`, and the
// COMMAND value. What a command does is the pipeline's (it owns the state commands change).

#include <cstdint>

#include "anglegw/gateway/pipeline_values.hpp"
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
};

class CommandHandler {
 public:
  CommandHandler() = default;
  explicit CommandHandler(const protocol::E2eConfig& e2e) noexcept : checker_(e2e) {}

  // Checks and decodes a CALIB_CMD frame received at `now_ns`; one whose FD flag or length is not
  // CALIB_CMD's is refused as an E2E length error, never decoded.
  [[nodiscard]] CommandRequest receive(const protocol::ResolvedRoles& roles, const protocol::Frame& frame,
                                       bool commands_enabled, std::int64_t now_ns) noexcept;
  // CALIB_ACK for `request` with `result` into `frame`, not sealed; false when the slot is unbound.
  static bool ack(const protocol::ResolvedRoles& roles, const CommandRequest& request, CommandResult result,
                  protocol::Frame& frame) noexcept;

  [[nodiscard]] const protocol::E2eChecker& checker() const noexcept { return checker_; }
  // A reload: the new protection, the history of this one (see E2eChecker::adopt_history).
  void set_e2e(const protocol::E2eConfig& e2e) noexcept;

 private:
  protocol::E2eChecker checker_;
};

}  // namespace anglegw::gateway
