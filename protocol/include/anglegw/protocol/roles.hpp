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
//                    read()/write() then run without allocation, through the dbc codec: its
//                    inline single-signal read and insert for one-signal roles (the frame
//                    path), its general decode and encode for the rest.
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

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/common/error.hpp"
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
  kSaturated,          // SATURATED           page 7
  kStoreWrites,        // STORE_WRITES        page 6
  kStoreFailures,      // STORE_FAILURES      page 6
  kWithheld,           // WITHHELD            page 7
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
  kCommandFreshness, // FRESHNESS (low bits of the freshness value)
  kCommandMac,       // MAC (truncated AES-CMAC)
  // kCalibAck
  kAckCommand,   // COMMAND
  kAckSequence,  // SEQUENCE
  kAckResult,    // RESULT
  kAckFreshness, // FRESHNESS (the last accepted freshness value)
};
inline constexpr std::size_t kRoleCount = 52;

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
[[nodiscard]] Result<void, Error> apply_role_spec(RoleMap& map, std::string_view key,
                                                        std::string_view spec);
// key = a slot name (or the slot's message name); spec = "ALGORITHM [data_id=N]
// [data_id_list=N,N,...] [max_delta=N] [timeout_ms=X] [no_data_id]", numbers decimal or 0x-hex;
// data_id alone fills the 16-entry list for autosar_p2.
[[nodiscard]] Result<void, Error> apply_e2e_spec(RoleMap& map, std::string_view key,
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
  // A frame of this message has its FD flag and its length: another (a CAN FD frame with a
  // classic message's id, a short or long payload) is a length reject, never decoded.
  [[nodiscard]] bool fits(const Frame& frame) const noexcept { return frame.is_fd() == fd && frame.length == length; }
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

namespace detail {
// Which of a flag's two raw values a write of `value` stores: 1 when set, after the binding's
// inversion.
inline std::size_t flag_bit(double value, bool invert) noexcept { return ((value != 0.0) != invert) ? 1 : 0; }

// What read() and write() need inline for a role whose value is one signal (direct and
// magnitude bindings, flags): its message codec and signal, and the binding. The bits are the
// codec's business (dbc::MessageCodec::read_double / insert_raw / insert_into_word).
struct RoleAccess {
  const dbc::MessageCodec* codec = nullptr;  // nullptr: the role takes the general path
  std::uint32_t signal = 0;
  bool read_inline = false;   // outside every multiplexer branch: reads need no branch check
  bool flag = false;
  bool invert = false;
  std::uint8_t message_length = 0;
  double gain = 1.0;
  double offset = 0.0;
  // Flags: the codec's raw bits for 0 and 1 (strict, else clamped) and the write's status; for a
  // single-word message also where the codec puts them in the payload word (its insert_into_word
  // of 0 and 1, and of the field's bits), so FrameWriter sets a flag with one mask and one or.
  std::array<std::uint64_t, 2> flag_raw{};
  std::array<WriteStatus, 2> flag_status{};
  std::uint64_t word_field = 0;
  std::array<std::uint64_t, 2> word_bits{};
};
}  // namespace detail

class ResolvedRoles {
 public:
  // Compiles `map` against `sources` (the first is the default DBC). Every used slot must name an
  // existing message, every bound role an existing signal of its slot's message; counter and
  // checksum must fit the E2E algorithm (validate()). Errors read like
  //   "role raw_x: signal 'X_RAW' not found in message 'SENSOR_RAW' of dbc 'anglegw.dbc'".
  [[nodiscard]] static Result<ResolvedRoles, Error> resolve(const RoleMap& map,
                                                                  std::span<const DbcSource> sources);

  // nullptr when the slot is not used.
  [[nodiscard]] const BoundMessage* message(MessageSlot slot) const noexcept;
  [[nodiscard]] const BoundRole& role(Role role) const noexcept {
    return roles_[static_cast<std::size_t>(role)];
  }
  [[nodiscard]] bool bound(Role r) const noexcept {
    return role(r).bound() && message(role(r).slot) != nullptr;
  }
  // Whether the role is one signal read and written through the codec's inline single-signal
  // path (detail::RoleAccess) rather than the general one; for tests and benchmarks.
  [[nodiscard]] bool single_signal(Role r) const noexcept { return access_[static_cast<std::size_t>(r)].codec != nullptr; }
  // The slot an incoming frame belongs to, or nullptr.
  [[nodiscard]] const BoundMessage* find(std::uint32_t id, bool extended) const noexcept;

  // The role's value in `payload`; nullopt if unbound, the payload is too short, or the signal is
  // outside the active multiplexer branch. One-signal roles are read inline.
  [[nodiscard]] std::optional<double> read(Role role, std::span<const std::uint8_t> payload) const noexcept {
    double value = 0.0;
    if (read(role, payload, value)) return value;
    return std::nullopt;
  }
  // The same without std::optional, for the frame path: true and `value` set, or false (`value`
  // untouched) where read() gives nullopt. (gcc builds an optional<double> that two paths produce
  // in memory and reloads it whole: a store-forwarding stall per read.)
  [[nodiscard]] bool read(Role role, std::span<const std::uint8_t> payload, double& value) const noexcept {
    const detail::RoleAccess& a = access_[static_cast<std::size_t>(role)];
    if (a.read_inline) {
      double primary = 0.0;
      if (!a.codec->read_double(a.signal, payload, primary)) return false;
      if (a.flag) {
        value = static_cast<double>(detail::flag_bit(primary, a.invert));
      } else {
        const double scaled = a.gain * primary + a.offset;
        value = a.invert ? -scaled : scaled;
      }
      return true;
    }
    const std::optional<double> general = read_general(role, payload);
    if (general) value = *general;
    return general.has_value();
  }

  // Fills `frame` (id, format, length, start-value payload) for the slot; false if unused.
  bool prepare(MessageSlot slot, Frame& frame) const noexcept;
  // Copies the start-value payload; returns the message length (0 if unused or `payload` too short).
  std::size_t prepare(MessageSlot slot, std::span<std::uint8_t> payload) const noexcept;
  // Writes the role's value into an encoded payload (other bits unchanged). Multiplexed
  // messages: write the multiplexer role first. One-signal flags are written inline.
  WriteStatus write(Role role, double value, std::span<std::uint8_t> payload) const noexcept {
    const detail::RoleAccess& a = access_[static_cast<std::size_t>(role)];
    if (a.codec != nullptr && a.flag && std::isfinite(value) && payload.size() >= a.message_length) {
      const std::size_t bit = detail::flag_bit(value, a.invert);
      a.codec->insert_raw(a.signal, a.flag_raw[bit], payload);
      return a.flag_status[bit];
    }
    return write_general(role, value, payload);
  }
  WriteStatus write(Role role, bool value, std::span<std::uint8_t> payload) const noexcept {
    return write(role, value ? 1.0 : 0.0, payload);
  }

  // Writes several roles into one payload with the results of write() role by role. A classic
  // 8-byte message the codec can build in one word (dbc::MessageCodec::single_word) is loaded
  // once, its one-signal roles are inserted by the codec in a register, and finish() stores it:
  // write() loads and stores the payload each time, a chain of store-to-load round trips. Other
  // roles and payloads go through write().
  class FrameWriter {
   public:
    FrameWriter(const ResolvedRoles& roles, MessageSlot slot, std::span<std::uint8_t> payload) noexcept;
    WriteStatus write(Role role, double value) noexcept {
      const detail::RoleAccess& a = roles_.access_[static_cast<std::size_t>(role)];
      if (held_ && a.codec == codec_ && a.flag && std::isfinite(value)) {  // flags inline, as in write()
        const std::size_t bit = detail::flag_bit(value, a.invert);
        word_ = (word_ & ~a.word_field) | a.word_bits[bit];
        return a.flag_status[bit];
      }
      return write_value(role, value);
    }
    WriteStatus write(Role role, bool value) noexcept { return write(role, value ? 1.0 : 0.0); }
    // Stores the held payload; call before reading or sealing it.
    void finish() noexcept {
      if (held_) dbc::detail::store_le64(payload_.data(), word_);
    }

   private:
    WriteStatus write_value(Role role, double value) noexcept;

    const ResolvedRoles& roles_;
    const dbc::MessageCodec* codec_ = nullptr;
    std::span<std::uint8_t> payload_;
    std::uint64_t word_ = 0;  // the payload, little-endian, while held_
    bool held_ = false;
  };

 private:
  // The raw bits a one-signal, non-flag role's write() inserts for `value` (kOk or kSaturated),
  // or why there are none.
  WriteStatus raw_bits_of(Role role, double value, std::uint64_t& raw_bits) const noexcept;
  [[nodiscard]] std::optional<double> read_general(Role role, std::span<const std::uint8_t> payload) const noexcept;
  WriteStatus write_general(Role role, double value, std::span<std::uint8_t> payload) const noexcept;
  void resolve_access(Role role) noexcept;

  std::array<BoundMessage, kMessageSlotCount> messages_{};
  std::array<bool, kMessageSlotCount> used_{};
  std::array<BoundRole, kRoleCount> roles_{};
  std::array<detail::RoleAccess, kRoleCount> access_{};
  // The role's signal or aux signal lies in a multiplexer branch: reads check the branch.
  std::array<bool, kRoleCount> multiplexed_{};
};

// The E2E field of a one-byte signal (Intel or Motorola), or nullopt when it spans bytes or is
// not an integer of 1-8 bits.
[[nodiscard]] std::optional<ByteField> byte_field_of(const dbc::Signal& signal) noexcept;

}  // namespace anglegw::protocol
