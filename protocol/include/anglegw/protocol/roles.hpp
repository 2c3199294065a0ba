#pragma once
// Message roles: which DBC message and signal carries each value the gateway reads or writes,
// so the gateway never hard-codes ids and can be pointed at an OEM DBC by configuration.
//
//   RoleMap          plain data: per message slot (SENSOR_RAW, ANGLE_OUT, ...) a DBC message name
//                    with its counter/checksum signals and E2E algorithm, and per role (raw_x,
//                    angle, angle_valid, ...) a signal binding. default_role_map(1 or 2) binds the
//                    shipped dbc/anglegw.dbc; the gateway overrides entries from its TOML config
//                    (this header knows no config format; parse_* helpers map the names).
//   ResolvedRoles    the map compiled against loaded DBCs (names -> signal indices, E2E configs
//                    with the DataID attribute, start-value payload templates). Fails with a
//                    message naming the role, message, signal and DBC when a name is missing.
//                    read()/write() then go through the dbc codec without allocation.
//
// A binding turns DBC physical values into the role's value:
//   combined = primary                          (kDirect)
//            = primary, written as |value|      (kMagnitude: unsigned speeds such as SAS_Speed)
//            = ±primary, sign from aux bit      (kSignMagnitude: VW LWI_Lenkradwinkel + LWI_VZ_Lenkradwinkel)
//            = primary + aux                    (kCoarseFine: Toyota STEER_ANGLE + STEER_FRACTION)
//   value    = gain * combined + offset, negated when `invert`
// Flag roles (angle_valid, ...) are booleans: value != 0, logically inverted when `invert`.
//
//   ResolvedRoles roles = ResolvedRoles::resolve(default_role_map(1), sources).value();
//   auto x = roles.read(Role::kRawX, frame.payload());            // std::optional<double>
//   Frame out; roles.prepare(MessageSlot::kAngleOut, out);         // id, length, start values
//   roles.write(Role::kAngle, angle_deg, out.payload());           // WriteStatus (kSaturated ...)
//   sealer.seal(out.payload());                                    // E2eSealer(roles.message(...)->e2e)

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/result.hpp"
#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/database.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

// The messages the gateway deals with (per sensor). Config names in parentheses.
enum class MessageSlot : std::uint8_t {
  kSensorRaw,    // in  (sensor_raw)    SENSOR_RAW
  kReference,    // in  (reference)     REF_ANGLE
  kAngleOut,     // out (angle_out)     ANGLE_OUT
  kGwStatus,     // out (gw_status)     GW_STATUS
  kCalibParams,  // out (calib_params)  CALIB_PARAMS
  kCalibCmd,     // in  (calib_cmd)     CALIB_CMD
  kCalibAck,     // out (calib_ack)     CALIB_ACK
};
inline constexpr std::size_t kMessageSlotCount = 7;

// Every value the gateway reads or writes. Config names are the snake_case of the enumerator
// (kRawX -> "raw_x"); the anglegw.dbc signal is in the comment.
enum class Role : std::uint8_t {
  // kSensorRaw
  kRawX,          // X_RAW
  kRawY,          // Y_RAW
  kTemperature,   // TEMPERATURE
  kSensorStatus,  // SENSOR_STATUS
  // kReference
  kReferenceAngle,       // REF_ANGLE
  kReferenceInPosition,  // REF_IN_POSITION (flag)
  // kAngleOut
  kAngle,         // ANGLE
  kAngleRate,     // ANGLE_RATE
  kAngleValid,    // ANGLE_VALID (flag)
  kCalibrated,    // CALIBRATED (flag)
  kOnlineActive,  // ONLINE_ACTIVE (flag)
  kSignalFault,   // SIGNAL_FAULT (flag)
  kInputStale,    // INPUT_STALE (flag)
  kInputError,    // INPUT_ERROR (flag)
  kTurnUnknown,   // TURN_UNKNOWN (flag)
  // kGwStatus (multiplexed: write kStatusPage first, then that page's roles)
  kStatusPage,         // STATUS_PAGE
  kStatusCalibSource,  // CALIB_SOURCE        page 0
  kBusState,           // BUS_STATE           page 0
  kOnlineQuality,      // ONLINE_QUALITY      page 0
  kStatusTemperature,  // TEMPERATURE         page 0
  kRxFrames,           // RX_FRAMES           page 1
  kTxFrames,           // TX_FRAMES           page 1
  kDroppedFrames,      // DROPPED_FRAMES      page 2
  kLostFrames,         // LOST_FRAMES         page 2
  kRejCrc,             // REJ_CRC             page 3
  kRejLength,          // REJ_LENGTH          page 3
  kRejRepeated,        // REJ_REPEATED        page 3
  kResyncs,            // RESYNCS             page 4
  kSignalFaults,       // SIGNAL_FAULTS       page 4
  kInputTimeouts,      // INPUT_TIMEOUTS      page 4
  kUptime,             // UPTIME              page 5
  // kCalibParams (multiplexed: write kCalibPage first)
  kCalibPage,          // CALIB_PAGE
  kParamsCalibSource,  // CALIB_SOURCE
  kOffsetX,            // OFFSET_X            page 0
  kOffsetY,            // OFFSET_Y            page 1
  kAmplitudeX,         // AMPLITUDE_X         page 2
  kAmplitudeY,         // AMPLITUDE_Y         page 3
  kPhaseShift,         // PHASE_SHIFT         page 4
  kZeroOffset,         // ZERO_OFFSET         page 5
  kSetTemperature,     // SET_TEMPERATURE     page 6
  // kCalibCmd
  kCommand,          // COMMAND
  kCommandSequence,  // SEQUENCE
  // kCalibAck
  kAckCommand,   // COMMAND
  kAckSequence,  // SEQUENCE
  kAckResult,    // RESULT
};
inline constexpr std::size_t kRoleCount = 45;

enum class BindingKind : std::uint8_t {
  kDirect,         // "direct"
  kMagnitude,      // "magnitude"
  kSignMagnitude,  // "sign_magnitude"
  kCoarseFine,     // "coarse_fine"
};

[[nodiscard]] std::string_view to_string(MessageSlot slot) noexcept;
[[nodiscard]] std::string_view to_string(Role role) noexcept;
[[nodiscard]] std::string_view to_string(BindingKind kind) noexcept;
[[nodiscard]] std::optional<MessageSlot> parse_message_slot(std::string_view name) noexcept;
[[nodiscard]] std::optional<Role> parse_role(std::string_view name) noexcept;
[[nodiscard]] std::optional<BindingKind> parse_binding_kind(std::string_view name) noexcept;

[[nodiscard]] MessageSlot slot_of(Role role) noexcept;
[[nodiscard]] bool is_flag(Role role) noexcept;
// The anglegw.dbc signal of a role ("X_RAW", ...).
[[nodiscard]] std::string_view default_signal(Role role) noexcept;
// The anglegw.dbc message of a slot for sensor 1 or 2 ("SENSOR_RAW", "SENSOR_RAW_2", ...).
[[nodiscard]] std::string default_message(MessageSlot slot, int sensor = 1);

struct MessageRoleConfig {
  std::string dbc;       // which DbcSource (by name); empty: the first one
  std::string message;   // DBC message name; empty: the slot is not used
  std::string counter;   // counter signal (4 bits, within one byte); empty: none
  std::string checksum;  // checksum signal (within one byte); empty: no checksum (algorithm ignored)
  E2eAlgorithm algorithm = E2eAlgorithm::kCrc8H2f;
  std::optional<std::uint8_t> data_id;  // default: the message's DBC attribute "DataID", else 0
  std::optional<std::array<std::uint8_t, 16>> data_id_list;  // autosar_p2; default: 16 x data_id
  bool append_data_id = true;
  std::uint8_t max_delta = 3;
  std::int64_t timeout_ns = 0;        // E2eConfig::timeout_ns (inputs)
  ChecksumFunction custom = nullptr;  // E2eAlgorithm::kCustom
  // Set by apply_role_spec / apply_e2e_spec: the message (E2E) came from configuration.
  bool configured = false;
  bool e2e_configured = false;
};

struct SignalRoleConfig {
  std::string signal;  // signal of the slot's message; empty: role not bound
  BindingKind kind = BindingKind::kDirect;
  std::string aux_signal;  // kSignMagnitude: the sign bit; kCoarseFine: the fine signal
  double gain = 1.0;       // not 0
  double offset = 0.0;
  bool invert = false;        // numeric roles: negate; flags: logical not
  bool sign_negative = true;  // kSignMagnitude: aux bit 1 means negative
};

struct RoleMap {
  std::array<MessageRoleConfig, kMessageSlotCount> messages{};
  std::array<SignalRoleConfig, kRoleCount> roles{};

  [[nodiscard]] MessageRoleConfig& operator[](MessageSlot slot) {
    return messages[static_cast<std::size_t>(slot)];
  }
  [[nodiscard]] const MessageRoleConfig& operator[](MessageSlot slot) const {
    return messages[static_cast<std::size_t>(slot)];
  }
  [[nodiscard]] SignalRoleConfig& operator[](Role role) { return roles[static_cast<std::size_t>(role)]; }
  [[nodiscard]] const SignalRoleConfig& operator[](Role role) const {
    return roles[static_cast<std::size_t>(role)];
  }
};

// Bindings for the shipped anglegw.dbc: sensor 1 (plain names) or 2 (suffix _2), every slot
// with COUNTER, CRC and crc8h2f (DataID from the DBC).
[[nodiscard]] RoleMap default_role_map(int sensor = 1);
// Unbinds every role of `slot` (call before binding a slot to a different message, so the
// defaults of anglegw.dbc do not linger).
void clear_slot_roles(RoleMap& map, MessageSlot slot);
// An empty map: no slot, no role.
[[nodiscard]] RoleMap empty_role_map();

// Text specs, for configuration files (the gateway's `[sensor.roles]` and `[sensor.e2e]` string
// tables). apply_role_spec(map, key, spec):
//   key = a role name, spec = "[MESSAGE.]SIGNAL [option ...]" or "" / "none" (unbind). Options:
//     magnitude          write |value| (unsigned speed signals)
//     sign=SIGNAL        sign-magnitude; SIGNAL = 1 means negative (sign_positive=SIGNAL: 1 = positive)
//     fine=SIGNAL        coarse + fine
//     gain=X offset=X    value = gain * dbc + offset
//     invert             negate (flags: logical not)
//   key = "<slot>_message" | "<slot>_dbc" | "<slot>_counter" | "<slot>_checksum" (alias
//     "<slot>_crc"; "<slot>.<what>" also accepted), spec = a message name, a DBC name (as the
//     gateway names its DbcSources, e.g. the path), or "[MESSAGE.]SIGNAL" / "" for none.
// Naming a MESSAGE different from the slot's default switches the slot to it: the slot's default
// role bindings, counter and checksum are dropped (and its E2E algorithm, unless configured), so
// only what the configuration binds remains. Two different messages for one slot is an error.
[[nodiscard]] Result<void, std::string> apply_role_spec(RoleMap& map, std::string_view key,
                                                        std::string_view spec);
// key = a slot name (or the slot's message name); spec = "ALGORITHM [data_id=N]
// [data_id_list=N,N,...] [max_delta=N] [timeout_ms=X] [no_data_id]", numbers decimal or 0x-hex;
// data_id alone fills the 16-entry list for autosar_p2.
[[nodiscard]] Result<void, std::string> apply_e2e_spec(RoleMap& map, std::string_view key,
                                                       std::string_view spec);
// The distinct non-empty MessageRoleConfig::dbc names of used slots (the DBCs to load beside the default).
[[nodiscard]] std::vector<std::string> referenced_dbcs(const RoleMap& map);

// A loaded DBC the roles may refer to. Both pointers must outlive the ResolvedRoles.
struct DbcSource {
  std::string name;  // referenced by MessageRoleConfig::dbc (e.g. a path or a short key)
  const dbc::Database* database = nullptr;
  const dbc::Codec* codec = nullptr;
};

struct BoundMessage {
  MessageSlot slot = MessageSlot::kSensorRaw;
  const dbc::Message* message = nullptr;
  const dbc::MessageCodec* codec = nullptr;
  std::string dbc_name;  // DbcSource::name it was found in
  std::uint32_t id = 0;
  bool extended = false;
  bool fd = false;
  std::uint8_t length = 0;
  std::int32_t counter_signal = -1;  // index in message->signals, -1 if none
  std::int32_t checksum_signal = -1;
  E2eConfig e2e{};                                         // ready for E2eChecker / E2eSealer
  std::array<std::uint8_t, kMaxFdLength> start_payload{};  // GenSigStartValue (else 0) of every signal
  [[nodiscard]] FrameKey key() const noexcept { return {id, extended}; }
};

struct BoundRole {
  MessageSlot slot = MessageSlot::kSensorRaw;
  BindingKind kind = BindingKind::kDirect;
  std::int32_t signal = -1;  // index in the message's signals; -1: unbound
  std::int32_t aux = -1;
  double gain = 1.0;
  double offset = 0.0;
  bool invert = false;
  bool sign_negative = true;
  bool flag = false;
  [[nodiscard]] bool bound() const noexcept { return signal >= 0; }
};

enum class WriteStatus : std::uint8_t {
  kOk,
  kSaturated,   // beyond the signal's range: written clamped (the gateway flags it invalid)
  kUnbound,     // the role has no signal (nothing written)
  kNotANumber,  // NaN or infinite value (nothing written)
  kBadPayload,  // payload shorter than the message
};
[[nodiscard]] std::string_view to_string(WriteStatus status) noexcept;

class ResolvedRoles {
 public:
  // Compiles `map` against `sources` (the first is the default DBC). Every used slot must name an
  // existing message, every bound role an existing signal of its slot's message; counter and
  // checksum must fit the E2E algorithm (validate()). Errors read like
  //   "role raw_x: signal 'X_RAW' not found in message 'SENSOR_RAW' of dbc 'anglegw.dbc'".
  [[nodiscard]] static Result<ResolvedRoles, std::string> resolve(const RoleMap& map,
                                                                  std::span<const DbcSource> sources);

  // nullptr when the slot is not used.
  [[nodiscard]] const BoundMessage* message(MessageSlot slot) const noexcept;
  [[nodiscard]] const BoundRole& role(Role role) const noexcept {
    return roles_[static_cast<std::size_t>(role)];
  }
  [[nodiscard]] bool bound(Role r) const noexcept {
    return role(r).bound() && message(role(r).slot) != nullptr;
  }
  // The slot an incoming frame belongs to, or nullptr.
  [[nodiscard]] const BoundMessage* find(std::uint32_t id, bool extended) const noexcept;

  // The role's value in `payload`; nullopt if unbound, the payload is too short, or the signal is
  // outside the active multiplexer branch.
  [[nodiscard]] std::optional<double> read(Role role, std::span<const std::uint8_t> payload) const noexcept;

  // Fills `frame` (id, format, length, start-value payload) for the slot; false if unused.
  bool prepare(MessageSlot slot, Frame& frame) const noexcept;
  // Copies the start-value payload; returns the message length (0 if unused or `payload` too short).
  std::size_t prepare(MessageSlot slot, std::span<std::uint8_t> payload) const noexcept;
  // Writes the role's value into an encoded payload (other bits unchanged). Multiplexed
  // messages: write the multiplexer role first.
  WriteStatus write(Role role, double value, std::span<std::uint8_t> payload) const noexcept;
  WriteStatus write(Role role, bool value, std::span<std::uint8_t> payload) const noexcept {
    return write(role, value ? 1.0 : 0.0, payload);
  }

 private:
  std::array<BoundMessage, kMessageSlotCount> messages_{};
  std::array<bool, kMessageSlotCount> used_{};
  std::array<BoundRole, kRoleCount> roles_{};
};

// The E2E field of a one-byte signal (Intel or Motorola), or nullopt when it spans bytes or is
// not an integer of 1-8 bits.
[[nodiscard]] std::optional<ByteField> byte_field_of(const dbc::Signal& signal) noexcept;

}  // namespace anglegw::protocol
