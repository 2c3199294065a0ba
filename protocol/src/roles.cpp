#include "anglegw/protocol/roles.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <set>
#include <string>

namespace anglegw::protocol {

namespace {

struct RoleInfo {
  Role role;
  std::string_view name;
  MessageSlot slot;
  bool flag;
  std::string_view signal;  // in anglegw.dbc
};

using S = MessageSlot;
constexpr std::array<RoleInfo, kRoleCount> kRoles{{
    {Role::kRawX, "raw_x", S::kSensorRaw, false, "X_RAW"},
    {Role::kRawY, "raw_y", S::kSensorRaw, false, "Y_RAW"},
    {Role::kTemperature, "temperature", S::kSensorRaw, false, "TEMPERATURE"},
    {Role::kSensorStatus, "sensor_status", S::kSensorRaw, false, "SENSOR_STATUS"},
    {Role::kReferenceAngle, "reference_angle", S::kReference, false, "REF_ANGLE"},
    {Role::kReferenceInPosition, "reference_in_position", S::kReference, true, "REF_IN_POSITION"},
    {Role::kAngle, "angle", S::kAngleOut, false, "ANGLE"},
    {Role::kAngleRate, "angle_rate", S::kAngleOut, false, "ANGLE_RATE"},
    {Role::kAngleValid, "angle_valid", S::kAngleOut, true, "ANGLE_VALID"},
    {Role::kCalibrated, "calibrated", S::kAngleOut, true, "CALIBRATED"},
    {Role::kOnlineActive, "online_active", S::kAngleOut, true, "ONLINE_ACTIVE"},
    {Role::kSignalFault, "signal_fault", S::kAngleOut, true, "SIGNAL_FAULT"},
    {Role::kInputStale, "input_stale", S::kAngleOut, true, "INPUT_STALE"},
    {Role::kInputError, "input_error", S::kAngleOut, true, "INPUT_ERROR"},
    {Role::kTurnUnknown, "turn_unknown", S::kAngleOut, true, "TURN_UNKNOWN"},
    {Role::kStatusPage, "status_page", S::kGwStatus, false, "STATUS_PAGE"},
    {Role::kStatusCalibSource, "status_calib_source", S::kGwStatus, false, "CALIB_SOURCE"},
    {Role::kBusState, "bus_state", S::kGwStatus, false, "BUS_STATE"},
    {Role::kOnlineQuality, "online_quality", S::kGwStatus, false, "ONLINE_QUALITY"},
    {Role::kStatusTemperature, "status_temperature", S::kGwStatus, false, "TEMPERATURE"},
    {Role::kRxFrames, "rx_frames", S::kGwStatus, false, "RX_FRAMES"},
    {Role::kTxFrames, "tx_frames", S::kGwStatus, false, "TX_FRAMES"},
    {Role::kDroppedFrames, "dropped_frames", S::kGwStatus, false, "DROPPED_FRAMES"},
    {Role::kLostFrames, "lost_frames", S::kGwStatus, false, "LOST_FRAMES"},
    {Role::kRejCrc, "rej_crc", S::kGwStatus, false, "REJ_CRC"},
    {Role::kRejLength, "rej_length", S::kGwStatus, false, "REJ_LENGTH"},
    {Role::kRejRepeated, "rej_repeated", S::kGwStatus, false, "REJ_REPEATED"},
    {Role::kResyncs, "resyncs", S::kGwStatus, false, "RESYNCS"},
    {Role::kSignalFaults, "signal_faults", S::kGwStatus, false, "SIGNAL_FAULTS"},
    {Role::kInputTimeouts, "input_timeouts", S::kGwStatus, false, "INPUT_TIMEOUTS"},
    {Role::kUptime, "uptime", S::kGwStatus, false, "UPTIME"},
    {Role::kSaturated, "saturated", S::kGwStatus, false, "SATURATED"},
    {Role::kStoreWrites, "store_writes", S::kGwStatus, false, "STORE_WRITES"},
    {Role::kStoreFailures, "store_failures", S::kGwStatus, false, "STORE_FAILURES"},
    {Role::kWithheld, "withheld", S::kGwStatus, false, "WITHHELD"},
    {Role::kCalibPage, "calib_page", S::kCalibParams, false, "CALIB_PAGE"},
    {Role::kParamsCalibSource, "params_calib_source", S::kCalibParams, false, "CALIB_SOURCE"},
    {Role::kOffsetX, "offset_x", S::kCalibParams, false, "OFFSET_X"},
    {Role::kOffsetY, "offset_y", S::kCalibParams, false, "OFFSET_Y"},
    {Role::kAmplitudeX, "amplitude_x", S::kCalibParams, false, "AMPLITUDE_X"},
    {Role::kAmplitudeY, "amplitude_y", S::kCalibParams, false, "AMPLITUDE_Y"},
    {Role::kPhaseShift, "phase_shift", S::kCalibParams, false, "PHASE_SHIFT"},
    {Role::kZeroOffset, "zero_offset", S::kCalibParams, false, "ZERO_OFFSET"},
    {Role::kSetTemperature, "set_temperature", S::kCalibParams, false, "SET_TEMPERATURE"},
    {Role::kCommand, "command", S::kCalibCmd, false, "COMMAND"},
    {Role::kCommandSequence, "command_sequence", S::kCalibCmd, false, "SEQUENCE"},
    {Role::kCommandFreshness, "command_freshness", S::kCalibCmd, false, "FRESHNESS"},
    {Role::kCommandMac, "command_mac", S::kCalibCmd, false, "MAC"},
    {Role::kAckCommand, "ack_command", S::kCalibAck, false, "COMMAND"},
    {Role::kAckSequence, "ack_sequence", S::kCalibAck, false, "SEQUENCE"},
    {Role::kAckResult, "ack_result", S::kCalibAck, false, "RESULT"},
    {Role::kAckFreshness, "ack_freshness", S::kCalibAck, false, "FRESHNESS"},
}};

constexpr bool roles_in_order() {
  for (std::size_t i = 0; i < kRoles.size(); ++i) {
    if (static_cast<std::size_t>(kRoles[i].role) != i) {
      return false;
    }
  }
  return true;
}
static_assert(roles_in_order(), "kRoles must list every Role in enum order");
static_assert(static_cast<std::size_t>(Role::kAckFreshness) + 1 == kRoleCount);

struct SlotInfo {
  std::string_view name;
  std::string_view message;  // in anglegw.dbc, sensor 1
};
constexpr std::array<SlotInfo, kMessageSlotCount> kSlots{{
    {"sensor_raw", "SENSOR_RAW"},
    {"reference", "REF_ANGLE"},
    {"angle_out", "ANGLE_OUT"},
    {"gw_status", "GW_STATUS"},
    {"calib_params", "CALIB_PARAMS"},
    {"calib_cmd", "CALIB_CMD"},
    {"calib_ack", "CALIB_ACK"},
}};
static_assert(static_cast<std::size_t>(MessageSlot::kCalibAck) + 1 == kMessageSlotCount);

constexpr std::array<std::string_view, 4> kKindNames{"direct", "magnitude", "sign_magnitude", "coarse_fine"};

const RoleInfo& info(Role role) noexcept {
  return kRoles[static_cast<std::size_t>(role)];
}

// Concatenates without temporaries (error messages). ("literal" + std::string builds the result
// by inserting at the front, which gcc 12 at -O3 reports as a -Wrestrict false positive.)
std::string join(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (std::string_view part : parts) {
    out += part;
  }
  return out;
}

std::string quoted(std::string_view s) {
  return join({"'", s, "'"});
}

dbc::EncodeOptions strict_options() {
  dbc::EncodeOptions o;
  o.range = dbc::RangePolicy::kError;
  o.check_physical_range = true;
  return o;
}

dbc::EncodeOptions clamp_options() {
  dbc::EncodeOptions o;
  o.range = dbc::RangePolicy::kClamp;
  o.check_physical_range = true;
  return o;
}

// Physical value of one signal, honouring its multiplexer (one level, as anglegw.dbc uses;
// a deeper chain is checked link by link).
std::optional<double> physical(const BoundMessage& m, std::int32_t index,
                               std::span<const std::uint8_t> payload) {
  const auto& signals = m.message->signals;
  const dbc::DecodedSignal d = m.codec->decode_signal(payload, static_cast<std::size_t>(index));
  if (!d.present) {
    return std::nullopt;
  }
  for (std::int32_t child = index, parent = signals[static_cast<std::size_t>(index)].multiplexer; parent >= 0;
       child = parent, parent = signals[static_cast<std::size_t>(parent)].multiplexer) {
    const dbc::DecodedSignal mux = m.codec->decode_signal(payload, static_cast<std::size_t>(parent));
    if (!mux.present) {
      return std::nullopt;
    }
    const std::uint64_t raw = mux.raw.kind == dbc::Value::Kind::kInt ? static_cast<std::uint64_t>(mux.raw.i)
                              : mux.raw.kind == dbc::Value::Kind::kUint
                                  ? mux.raw.u
                                  : static_cast<std::uint64_t>(mux.raw.d);
    const auto& ranges = signals[static_cast<std::size_t>(child)].multiplexer_values;
    const bool selected = std::any_of(ranges.begin(), ranges.end(), [raw](const dbc::MuxRange& r) {
      return raw >= r.low && raw <= r.high;
    });
    if (!selected) {
      return std::nullopt;
    }
  }
  return d.physical.as_double();
}

// Physical value of a signal outside any multiplexer branch (no branch to check).
std::optional<double> unmultiplexed_physical(const BoundMessage& m, std::int32_t index,
                                             std::span<const std::uint8_t> payload) {
  const dbc::DecodedSignal d = m.codec->decode_signal(payload, static_cast<std::size_t>(index));
  if (!d.present) {
    return std::nullopt;
  }
  return d.physical.as_double();
}

// Writes a physical value; out of range -> clamped and kSaturated.
WriteStatus put(const BoundMessage& m, std::int32_t index, double value, std::span<std::uint8_t> payload) {
  const auto i = static_cast<std::size_t>(index);
  const auto v = dbc::EncodeValue::physical(value);
  dbc::EncodeResult r = m.codec->encode_signal(i, v, payload, strict_options());
  if (r.ok()) {
    return WriteStatus::kOk;
  }
  if (r.status == dbc::EncodeStatus::kOutOfRange) {
    r = m.codec->encode_signal(i, v, payload, clamp_options());
    return r.ok() ? WriteStatus::kSaturated : WriteStatus::kBadPayload;
  }
  if (r.status == dbc::EncodeStatus::kNotANumber) {
    return WriteStatus::kNotANumber;
  }
  return WriteStatus::kBadPayload;
}

// The codec's raw bits for a physical value, as put() writes them: strict, else clamped (kSaturated).
inline WriteStatus codec_raw_of(const BoundMessage& m, std::size_t index, double value, std::uint64_t& raw_bits) {
  if (m.codec->physical_to_raw(index, value, raw_bits)) return WriteStatus::kOk;  // the common case, inline
  const auto v = dbc::EncodeValue::physical(value);
  dbc::EncodeResult r = m.codec->to_raw(index, v, raw_bits, strict_options());
  if (r.ok()) {
    return WriteStatus::kOk;
  }
  if (r.status == dbc::EncodeStatus::kOutOfRange) {
    r = m.codec->to_raw(index, v, raw_bits, clamp_options());
    return r.ok() ? WriteStatus::kSaturated : WriteStatus::kBadPayload;
  }
  if (r.status == dbc::EncodeStatus::kNotANumber) {
    return WriteStatus::kNotANumber;
  }
  return WriteStatus::kBadPayload;
}

// The value in the signal's own terms: the binding's inversion, gain and offset undone. Without
// gain and offset (the usual binding) it is the value as it is: no division.
inline double signal_value_of(const BoundRole& b, double value) {
  const double signed_value = b.invert ? -value : value;
  return b.gain == 1.0 && b.offset == 0.0 ? signed_value : (signed_value - b.offset) / b.gain;
}

// The raw bits a one-signal (direct or magnitude) binding writes for `value` (kOk or kSaturated), or
// why there are none. The caller has checked that the role is bound and one signal.
inline WriteStatus single_signal_raw_bits(const BoundRole& b, const BoundMessage& m, double value,
                                           std::uint64_t& raw_bits) {
  const double v = signal_value_of(b, value);
  return codec_raw_of(m, static_cast<std::size_t>(b.signal), b.kind == BindingKind::kMagnitude ? std::fabs(v) : v,
                      raw_bits);
}

WriteStatus worst(WriteStatus a, WriteStatus b) {
  return static_cast<std::uint8_t>(a) >= static_cast<std::uint8_t>(b) ? a : b;
}

std::vector<std::string_view> tokens(std::string_view text) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i])) != 0) {
      ++i;
    }
    const std::size_t start = i;
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i])) == 0) {
      ++i;
    }
    if (i > start) {
      out.push_back(text.substr(start, i - start));
    }
  }
  return out;
}

std::optional<std::uint64_t> parse_uint(std::string_view text) {
  if (text.empty()) {
    return std::nullopt;
  }
  const std::string s(text);
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 0);  // decimal, 0x hex
  if (errno != 0 || end != s.c_str() + s.size() || s.front() == '-') {
    return std::nullopt;
  }
  return v;
}

std::optional<double> parse_double(std::string_view text) {
  if (text.empty()) {
    return std::nullopt;
  }
  const std::string s(text);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || end != s.c_str() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

std::optional<std::uint8_t> parse_byte(std::string_view text) {
  const auto v = parse_uint(text);
  if (!v || *v > 255) {
    return std::nullopt;
  }
  return static_cast<std::uint8_t>(*v);
}

// Splits "MESSAGE.SIGNAL" (or "SIGNAL").
std::pair<std::string_view, std::string_view> split_ref(std::string_view ref) {
  const auto dot = ref.find('.');
  if (dot == std::string_view::npos) {
    return {{}, ref};
  }
  return {ref.substr(0, dot), ref.substr(dot + 1)};
}

// Points `slot` at `message` (see apply_role_spec).
Result<void, Error> use_message(RoleMap& map, MessageSlot slot, std::string_view message,
                                      const std::string& context) {
  MessageRoleConfig& m = map[slot];
  if (m.message == message) {
    m.configured = true;
    return {};
  }
  if (m.configured) {
    return unexpected(Error::bad_data(context + ": message slot " + std::string(to_string(slot)) +
                      " is already bound to message " + quoted(m.message) + ", not " + quoted(message)));
  }
  m.message = std::string(message);
  m.counter.clear();
  m.checksum.clear();
  if (!m.e2e_configured) {
    m.algorithm = E2eAlgorithm::kNone;
    m.data_id.reset();
    m.data_id_list.reset();
  }
  clear_slot_roles(map, slot);
  m.configured = true;
  return {};
}

// A "[MESSAGE.]SIGNAL" reference for `slot`: switches the slot when a message is named.
Result<std::string, Error> signal_ref(RoleMap& map, MessageSlot slot, std::string_view ref,
                                            const std::string& context) {
  const auto [message, signal] = split_ref(ref);
  if (signal.empty() || signal.find('.') != std::string_view::npos) {
    return unexpected(Error::bad_data(context + ": " + quoted(ref) + " is not SIGNAL or MESSAGE.SIGNAL"));
  }
  if (!message.empty()) {
    if (auto used = use_message(map, slot, message, context); !used) {
      return unexpected(used.error());
    }
  }
  return std::string(signal);
}

}  // namespace

std::string_view to_string(MessageSlot slot) noexcept {
  const auto i = static_cast<std::size_t>(slot);
  return i < kSlots.size() ? kSlots[i].name : std::string_view("?");
}

std::string_view to_string(Role role) noexcept {
  const auto i = static_cast<std::size_t>(role);
  return i < kRoles.size() ? kRoles[i].name : std::string_view("?");
}

std::string_view to_string(BindingKind kind) noexcept {
  const auto i = static_cast<std::size_t>(kind);
  return i < kKindNames.size() ? kKindNames[i] : std::string_view("?");
}

std::string_view to_string(WriteStatus status) noexcept {
  switch (status) {
    case WriteStatus::kOk:
      return "ok";
    case WriteStatus::kSaturated:
      return "saturated";
    case WriteStatus::kUnbound:
      return "unbound";
    case WriteStatus::kNotANumber:
      return "not_a_number";
    case WriteStatus::kBadPayload:
      return "bad_payload";
  }
  return "?";
}

std::optional<MessageSlot> parse_message_slot(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kSlots.size(); ++i) {
    if (kSlots[i].name == name) {
      return static_cast<MessageSlot>(i);
    }
  }
  return std::nullopt;
}

std::optional<Role> parse_role(std::string_view name) noexcept {
  for (const auto& r : kRoles) {
    if (r.name == name) {
      return r.role;
    }
  }
  return std::nullopt;
}

std::optional<BindingKind> parse_binding_kind(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kKindNames.size(); ++i) {
    if (kKindNames[i] == name) {
      return static_cast<BindingKind>(i);
    }
  }
  return std::nullopt;
}

MessageSlot slot_of(Role role) noexcept {
  return info(role).slot;
}
bool is_flag(Role role) noexcept {
  return info(role).flag;
}
std::string_view default_signal(Role role) noexcept {
  return info(role).signal;
}

std::string default_message(MessageSlot slot, int sensor) {
  std::string name(kSlots[static_cast<std::size_t>(slot)].message);
  if (sensor != 1) {
    name += '_';
    name += std::to_string(sensor);
  }
  return name;
}

RoleMap empty_role_map() {
  return RoleMap{};
}

RoleMap default_role_map(int sensor) {
  RoleMap map;
  for (std::size_t i = 0; i < kMessageSlotCount; ++i) {
    MessageRoleConfig& m = map.messages[i];
    m.message = default_message(static_cast<MessageSlot>(i), sensor);
    m.counter = "COUNTER";
    m.checksum = "CRC";
    m.algorithm = E2eAlgorithm::kCrc8H2f;
  }
  for (const auto& r : kRoles) {
    map[r.role].signal = std::string(r.signal);
  }
  return map;
}

void clear_slot_roles(RoleMap& map, MessageSlot slot) {
  for (const auto& r : kRoles) {
    if (r.slot == slot) {
      map[r.role] = SignalRoleConfig{};
    }
  }
}

std::optional<ByteField> byte_field_of(const dbc::Signal& signal) noexcept {
  if (signal.is_float() || signal.length < 1 || signal.length > 8) {
    return std::nullopt;
  }
  const std::uint32_t byte = signal.start_bit / 8;
  const std::uint32_t bit = signal.start_bit % 8;
  std::uint32_t lsb = 0;
  if (signal.byte_order == dbc::ByteOrder::kLittleEndian) {
    if (bit + signal.length > 8) {
      return std::nullopt;
    }
    lsb = bit;
  } else {
    if (bit + 1 < signal.length) {
      return std::nullopt;  // Motorola: start bit is the MSB
    }
    lsb = bit + 1 - signal.length;
  }
  if (byte >= kMaxFdLength) {
    return std::nullopt;
  }
  return ByteField{static_cast<std::uint8_t>(byte), static_cast<std::uint8_t>(lsb),
                   static_cast<std::uint8_t>(signal.length)};
}

Result<ResolvedRoles, Error> ResolvedRoles::resolve(const RoleMap& map,
                                                          std::span<const DbcSource> sources) {
  const auto fail = [](std::string why) { return unexpected(Error::bad_data(std::move(why))); };
  if (sources.empty()) {
    return fail("no DBC to resolve the message roles against");
  }
  for (const auto& s : sources) {
    if (s.database == nullptr || s.codec == nullptr) {
      return fail("DBC source " + quoted(s.name) + " is not loaded");
    }
  }

  ResolvedRoles out;
  for (std::size_t slot_index = 0; slot_index < kMessageSlotCount; ++slot_index) {
    const auto slot = static_cast<MessageSlot>(slot_index);
    const MessageRoleConfig& cfg = map.messages[slot_index];
    if (cfg.message.empty()) {
      continue;
    }
    const std::string where = join({"message slot ", to_string(slot)});

    const DbcSource* source = &sources.front();
    if (!cfg.dbc.empty()) {
      source = nullptr;
      for (const auto& s : sources) {
        if (s.name == cfg.dbc) {
          source = &s;
        }
      }
      if (source == nullptr) {
        return fail(where + ": no loaded dbc named " + quoted(cfg.dbc));
      }
    }
    const dbc::Message* message = source->database->find_message(cfg.message);
    if (message == nullptr) {
      return fail(where + ": message " + quoted(cfg.message) + " not found in dbc " + quoted(source->name));
    }
    const dbc::MessageCodec* codec = source->codec->find(message->id, message->extended);
    if (codec == nullptr || &codec->message() != message) {
      return fail(where + ": message " + quoted(cfg.message) + " has no codec in dbc " +
                  quoted(source->name) + " (duplicate id?)");
    }
    const std::string in_message = " in message " + quoted(cfg.message) + " of dbc " + quoted(source->name);

    BoundMessage& b = out.messages_[slot_index];
    b.slot = slot;
    b.message = message;
    b.codec = codec;
    b.dbc_name = source->name;
    b.id = message->id;
    b.extended = message->extended;
    b.fd = message->is_fd;
    if (message->length > kMaxFdLength) {
      return fail(where + ": message " + quoted(cfg.message) + " is longer than 64 bytes");
    }
    if (!message->is_fd && message->length > 8) {
      return fail(where + ": message " + quoted(cfg.message) + " is " + std::to_string(message->length) +
                  " bytes long but classic CAN (not CAN FD): no frame can carry it");
    }
    b.length = static_cast<std::uint8_t>(message->length);

    E2eConfig& e2e = b.e2e;
    e2e = E2eConfig{};
    e2e.length = b.length;
    e2e.max_delta = cfg.max_delta;
    e2e.timeout_ns = cfg.timeout_ns;
    e2e.append_data_id = cfg.append_data_id;
    e2e.custom = cfg.custom;
    e2e.counter = ByteField{};
    e2e.checksum = ByteField{};
    if (!cfg.counter.empty()) {
      b.counter_signal = message->find_signal(cfg.counter);
      if (b.counter_signal < 0) {
        return fail(join({where, ": counter signal ", quoted(cfg.counter), " not found", in_message}));
      }
      const auto field = byte_field_of(message->signals[static_cast<std::size_t>(b.counter_signal)]);
      if (!field) {
        return fail(where + ": counter signal " + quoted(cfg.counter) +
                    " must be an integer within one byte");
      }
      e2e.counter = *field;
    }
    if (!cfg.checksum.empty()) {
      b.checksum_signal = message->find_signal(cfg.checksum);
      if (b.checksum_signal < 0) {
        return fail(join({where, ": checksum signal ", quoted(cfg.checksum), " not found", in_message}));
      }
      const auto field = byte_field_of(message->signals[static_cast<std::size_t>(b.checksum_signal)]);
      if (!field) {
        return fail(where + ": checksum signal " + quoted(cfg.checksum) +
                    " must be an integer within one byte");
      }
      e2e.checksum = *field;
      e2e.algorithm = cfg.algorithm;
      if (cfg.algorithm == E2eAlgorithm::kNone) {
        return fail(where + ": checksum signal " + quoted(cfg.checksum) +
                    " is set but the E2E algorithm is none (configure e2e." + std::string(to_string(slot)) +
                    ", or leave the checksum unset)");
      }
    } else {
      e2e.algorithm = E2eAlgorithm::kNone;
    }
    std::uint8_t data_id = 0;
    if (cfg.data_id) {
      data_id = *cfg.data_id;
    } else if (const dbc::AttributeValue* attr = source->database->attribute(*message, "DataID")) {
      const auto v = dbc::attribute_as_int(*attr);
      if (!v || *v < 0 || *v > 255) {
        return fail(where + ": attribute DataID of message " + quoted(cfg.message) +
                    " is not an integer 0-255");
      }
      data_id = static_cast<std::uint8_t>(*v);
    }
    e2e.data_id = data_id;
    if (cfg.data_id_list) {
      e2e.data_id_list = *cfg.data_id_list;
    } else {
      e2e.data_id_list.fill(data_id);
    }
    if (auto valid = validate(e2e); !valid) {
      return fail(where + " (message " + quoted(cfg.message) + "): " + valid.error().message);
    }

    // Start-value template: every signal at GenSigStartValue (or 0).
    std::vector<dbc::EncodeValue> unset(codec->signal_count());
    dbc::EncodeOptions start;
    start.missing = dbc::MissingPolicy::kStartValue;
    start.range = dbc::RangePolicy::kClamp;
    if (!codec->encode(unset, std::span(b.start_payload).first(b.length), start).ok()) {
      b.start_payload.fill(0);
    }
    out.used_[slot_index] = true;
  }

  for (const auto& r : kRoles) {
    const SignalRoleConfig& cfg = map[r.role];
    BoundRole& b = out.roles_[static_cast<std::size_t>(r.role)];
    b = BoundRole{};
    b.slot = r.slot;
    b.flag = r.flag;
    if (cfg.signal.empty()) {
      continue;
    }
    const std::string where = join({"role ", r.name});
    const auto slot_index = static_cast<std::size_t>(r.slot);
    if (!out.used_[slot_index]) {
      return fail(where + ": bound to signal " + quoted(cfg.signal) + " but message slot " +
                  std::string(to_string(r.slot)) + " has no message");
    }
    const BoundMessage& m = out.messages_[slot_index];
    const std::string in_message =
        " not found in message " + quoted(m.message->name) + " of dbc " + quoted(m.dbc_name);
    b.signal = m.message->find_signal(cfg.signal);
    if (b.signal < 0) {
      return fail(join({where, ": signal ", quoted(cfg.signal), in_message}));
    }
    // A role's signal must be in every frame of its message and map values both ways: one that
    // does not fit (a message of length 0) or has a factor of 0 or infinity never runs.
    const auto unusable = [&m](std::int32_t index) -> std::string {
      const dbc::Signal& signal = m.message->signals[static_cast<std::size_t>(index)];
      if (signal.last_byte() >= m.length)
        return "signal " + quoted(signal.name) + " does not fit in message " + quoted(m.message->name) + " (" +
               std::to_string(m.length) + " bytes)";
      if (!dbc::scales(signal)) return "signal " + quoted(signal.name) + " has a factor of 0 or an infinite factor or offset";
      return {};
    };
    if (const std::string why = unusable(b.signal); !why.empty()) return fail(where + ": " + why);
    b.kind = cfg.kind;
    if (cfg.kind == BindingKind::kSignMagnitude || cfg.kind == BindingKind::kCoarseFine) {
      if (cfg.aux_signal.empty()) {
        return fail(where + ": binding " + std::string(to_string(cfg.kind)) + " needs aux_signal (" +
                    (cfg.kind == BindingKind::kSignMagnitude ? "the sign bit" : "the fine signal") + ")");
      }
      b.aux = m.message->find_signal(cfg.aux_signal);
      if (b.aux < 0) {
        return fail(join({where, ": aux signal ", quoted(cfg.aux_signal), in_message}));
      }
      if (const std::string why = unusable(b.aux); !why.empty()) return fail(where + ": " + why);
    }
    if (!(cfg.gain != 0.0 && std::isfinite(cfg.gain)) || !std::isfinite(cfg.offset)) {
      return fail(where + ": gain must be finite and non-zero, offset finite");
    }
    if (r.flag && (cfg.kind != BindingKind::kDirect || cfg.gain != 1.0 || cfg.offset != 0.0)) {
      return fail(where + ": a flag takes only a direct binding (invert allowed)");
    }
    b.gain = cfg.gain;
    b.offset = cfg.offset;
    b.invert = cfg.invert;
    b.sign_negative = cfg.sign_negative;
    const auto in_branch = [&m](std::int32_t index) {
      return index >= 0 && m.message->signals[static_cast<std::size_t>(index)].multiplexer >= 0;
    };
    out.multiplexed_[static_cast<std::size_t>(r.role)] = in_branch(b.signal) || in_branch(b.aux);
    out.resolve_access(r.role);
  }
  return out;
}

void ResolvedRoles::resolve_access(Role r) noexcept {
  detail::RoleAccess& access = access_[static_cast<std::size_t>(r)];
  access = detail::RoleAccess{};
  const BoundRole& b = role(r);
  const BoundMessage* m = message(b.slot);
  if (!b.bound() || m == nullptr || (b.kind != BindingKind::kDirect && b.kind != BindingKind::kMagnitude)) {
    return;
  }
  detail::RoleAccess a;
  a.codec = m->codec;
  a.signal = static_cast<std::uint32_t>(b.signal);
  a.read_inline = !multiplexed_[static_cast<std::size_t>(r)];
  a.flag = b.flag;
  a.invert = b.invert;
  a.message_length = m->length;
  a.gain = b.gain;
  a.offset = b.offset;
  if (b.flag) {
    // The codec's raw bits of 0 and 1, with the status a write of them has.
    for (std::size_t value = 0; value < 2; ++value) {
      const WriteStatus status = codec_raw_of(*m, a.signal, static_cast<double>(value), a.flag_raw[value]);
      if (status != WriteStatus::kOk && status != WriteStatus::kSaturated) {
        return;
      }
      a.flag_status[value] = status;
      if (m->codec->single_word()) a.word_bits[value] = m->codec->insert_into_word(a.signal, 0, a.flag_raw[value]);
    }
    if (m->codec->single_word()) a.word_field = ~m->codec->insert_into_word(a.signal, ~std::uint64_t{0}, 0);
  }
  access = a;
}

const BoundMessage* ResolvedRoles::message(MessageSlot slot) const noexcept {
  const auto i = static_cast<std::size_t>(slot);
  return i < kMessageSlotCount && used_[i] ? &messages_[i] : nullptr;
}

const BoundMessage* ResolvedRoles::find(std::uint32_t id, bool extended) const noexcept {
  for (std::size_t i = 0; i < kMessageSlotCount; ++i) {
    if (used_[i] && messages_[i].id == id && messages_[i].extended == extended) {
      return &messages_[i];
    }
  }
  return nullptr;
}

std::optional<double> ResolvedRoles::read_general(Role r, std::span<const std::uint8_t> payload) const noexcept {
  const BoundRole& b = role(r);
  const BoundMessage* m = message(b.slot);
  if (!b.bound() || m == nullptr) {
    return std::nullopt;
  }
  const auto primary = multiplexed_[static_cast<std::size_t>(r)] ? physical(*m, b.signal, payload)
                                                                 : unmultiplexed_physical(*m, b.signal, payload);
  if (!primary) {
    return std::nullopt;
  }
  if (b.flag) {
    return static_cast<double>(detail::flag_bit(*primary, b.invert));
  }

  double combined = *primary;
  if (b.kind == BindingKind::kSignMagnitude) {
    const auto sign = physical(*m, b.aux, payload);
    if (!sign) {
      return std::nullopt;
    }
    if ((*sign != 0.0) == b.sign_negative) {
      combined = -combined;
    }
  } else if (b.kind == BindingKind::kCoarseFine) {
    const auto fine = physical(*m, b.aux, payload);
    if (!fine) {
      return std::nullopt;
    }
    combined += *fine;
  }
  const double value = b.gain * combined + b.offset;
  return b.invert ? -value : value;
}

std::size_t ResolvedRoles::prepare(MessageSlot slot, std::span<std::uint8_t> payload) const noexcept {
  const BoundMessage* m = message(slot);
  if (m == nullptr || payload.size() < m->length) {
    return 0;
  }
  std::copy_n(m->start_payload.begin(), m->length, payload.begin());
  return m->length;
}

bool ResolvedRoles::prepare(MessageSlot slot, Frame& frame) const noexcept {
  const BoundMessage* m = message(slot);
  if (m == nullptr) {
    return false;
  }
  frame.id = m->id;
  frame.extended = m->extended;
  frame.flags = m->fd ? static_cast<std::uint8_t>(kFlagFd) : std::uint8_t{0};
  frame.length = m->length;
  frame.data.fill(0);
  prepare(slot, std::span(frame.data));
  return true;
}

WriteStatus ResolvedRoles::raw_bits_of(Role r, double value, std::uint64_t& raw_bits) const noexcept {
  const BoundRole& b = role(r);
  const BoundMessage* m = message(b.slot);
  if (!b.bound() || m == nullptr || b.flag || access_[static_cast<std::size_t>(r)].codec == nullptr) {
    return WriteStatus::kUnbound;
  }
  return single_signal_raw_bits(b, *m, value, raw_bits);
}

ResolvedRoles::FrameWriter::FrameWriter(const ResolvedRoles& roles, MessageSlot slot,
                                        std::span<std::uint8_t> payload) noexcept
    : roles_(roles), payload_(payload) {
  const BoundMessage* m = roles.message(slot);
  codec_ = m != nullptr ? m->codec : nullptr;
  held_ = codec_ != nullptr && codec_->single_word() && payload.size() == 8;
  if (held_) word_ = dbc::detail::load_le64(payload_.data());
}

WriteStatus ResolvedRoles::FrameWriter::write_value(Role r, double value) noexcept {
  const detail::RoleAccess& a = roles_.access_[static_cast<std::size_t>(r)];
  if (held_ && a.codec == codec_ && !a.flag && std::isfinite(value)) {
    std::uint64_t raw_bits = 0;
    const WriteStatus status = roles_.raw_bits_of(r, value, raw_bits);
    if (status == WriteStatus::kOk || status == WriteStatus::kSaturated) {
      word_ = codec_->insert_into_word(a.signal, word_, raw_bits);
    }
    return status;
  }
  finish();
  const WriteStatus status = roles_.write(r, value, payload_);
  if (held_) word_ = dbc::detail::load_le64(payload_.data());
  return status;
}

WriteStatus ResolvedRoles::write_general(Role r, double value, std::span<std::uint8_t> payload) const noexcept {
  const BoundRole& b = role(r);
  const BoundMessage* m = message(b.slot);
  if (!b.bound() || m == nullptr) {
    return WriteStatus::kUnbound;
  }
  if (!std::isfinite(value)) {
    return WriteStatus::kNotANumber;
  }
  if (payload.size() < m->length) {
    return WriteStatus::kBadPayload;
  }
  if (b.flag) {
    return put(*m, b.signal, static_cast<double>(detail::flag_bit(value, b.invert)), payload);
  }
  const double combined = signal_value_of(b, value);
  switch (b.kind) {
    case BindingKind::kDirect:
      return put(*m, b.signal, combined, payload);
    case BindingKind::kMagnitude:
      return put(*m, b.signal, std::fabs(combined), payload);
    case BindingKind::kSignMagnitude: {
      const WriteStatus s = put(*m, b.signal, std::fabs(combined), payload);
      // The sign of what was written: a magnitude that rounds to 0 is written positive.
      const auto written = physical(*m, b.signal, payload);
      const bool negative = combined < 0.0 && written && *written != 0.0;
      return worst(s, put(*m, b.aux, negative == b.sign_negative ? 1.0 : 0.0, payload));
    }
    case BindingKind::kCoarseFine: {
      const WriteStatus s = put(*m, b.signal, combined, payload);
      const auto coarse = physical(*m, b.signal, payload);
      if (!coarse) {
        return WriteStatus::kBadPayload;
      }
      // The fine signal takes the remainder; its quantisation edge (e.g. +-0.75 into a +-0.7
      // range) is clamped without counting as saturation.
      const auto i = static_cast<std::size_t>(b.aux);
      const dbc::EncodeResult fine = m->codec->encode_signal(
          i, dbc::EncodeValue::physical(combined - *coarse), payload, clamp_options());
      if (!fine.ok()) {
        return WriteStatus::kBadPayload;
      }
      return s;
    }
  }
  return WriteStatus::kBadPayload;
}

}  // namespace anglegw::protocol

namespace anglegw::protocol {

Result<void, Error> apply_role_spec(RoleMap& map, std::string_view key, std::string_view spec) {
  const std::string context = join({"roles.", key});
  const auto words = tokens(spec);

  if (const auto role = parse_role(key)) {
    const MessageSlot slot = slot_of(*role);
    if (words.empty() || (words.size() == 1 && words.front() == "none")) {
      map[*role] = SignalRoleConfig{};
      return {};
    }
    auto signal = signal_ref(map, slot, words.front(), context);
    if (!signal) {
      return unexpected(signal.error());
    }
    SignalRoleConfig binding;
    binding.signal = std::move(signal).value();
    for (std::size_t i = 1; i < words.size(); ++i) {
      const std::string_view word = words[i];
      const auto eq = word.find('=');
      const std::string_view name = word.substr(0, eq);
      const std::string_view value = eq == std::string_view::npos ? std::string_view{} : word.substr(eq + 1);
      const auto need_value = [&]() -> Result<void, Error> {
        if (eq == std::string_view::npos || value.empty()) {
          return unexpected(Error::bad_data(context + ": option " + quoted(name) + " needs a value (" + std::string(name) +
                            "=...)"));
        }
        return {};
      };
      if (name == "magnitude" && eq == std::string_view::npos) {
        binding.kind = BindingKind::kMagnitude;
      } else if (name == "invert" && eq == std::string_view::npos) {
        binding.invert = true;
      } else if (name == "sign" || name == "sign_positive" || name == "fine") {
        if (auto ok = need_value(); !ok) {
          return ok;
        }
        auto aux = signal_ref(map, slot, value, context);
        if (!aux) {
          return unexpected(aux.error());
        }
        binding.aux_signal = std::move(aux).value();
        binding.kind = name == "fine" ? BindingKind::kCoarseFine : BindingKind::kSignMagnitude;
        binding.sign_negative = name != "sign_positive";
      } else if (name == "gain" || name == "offset") {
        if (auto ok = need_value(); !ok) {
          return ok;
        }
        const auto v = parse_double(value);
        if (!v) {
          return unexpected(Error::bad_data(context + ": " + std::string(name) + " " + quoted(value) + " is not a number"));
        }
        (name == "gain" ? binding.gain : binding.offset) = *v;
      } else {
        return unexpected(Error::bad_data(context + ": unknown option " + quoted(word) +
                          " (magnitude, invert, sign=, sign_positive=, fine=, gain=, offset=)"));
      }
    }
    // The slot may have been switched (and its roles cleared) while parsing: assign last.
    map[*role] = std::move(binding);
    return {};
  }

  // "<slot>_what" or "<slot>.what"
  static constexpr std::array<std::string_view, 5> kWhat{"message", "dbc", "counter", "checksum", "crc"};
  for (std::string_view what : kWhat) {
    if (key.size() <= what.size() + 1) {
      continue;
    }
    const std::size_t cut = key.size() - what.size() - 1;
    if (key.substr(cut + 1) != what || (key[cut] != '_' && key[cut] != '.')) {
      continue;
    }
    const auto slot = parse_message_slot(key.substr(0, cut));
    if (!slot) {
      continue;
    }
    MessageRoleConfig& m = map[*slot];
    const std::string_view value = words.empty() ? std::string_view{} : words.front();
    if (words.size() > 1) {
      return unexpected(Error::bad_data(context + ": expected one name, got " + quoted(spec)));
    }
    if (what == "message") {
      if (value.empty() || value == "none") {
        m = MessageRoleConfig{};
        m.configured = true;
        clear_slot_roles(map, *slot);
        return {};
      }
      return use_message(map, *slot, value, context);
    }
    if (what == "dbc") {
      m.dbc = std::string(value);
      return {};
    }
    std::string& field = what == "counter" ? m.counter : m.checksum;
    if (value.empty() || value == "none") {
      field.clear();
      return {};
    }
    auto signal = signal_ref(map, *slot, value, context);
    if (!signal) {
      return unexpected(signal.error());
    }
    (what == "counter" ? map[*slot].counter : map[*slot].checksum) = std::move(signal).value();
    return {};
  }
  return unexpected(Error::bad_data(context +
                    ": unknown role (roles are raw_x, angle, angle_valid, ...; message settings are "
                    "<slot>_message, <slot>_dbc, <slot>_counter, <slot>_checksum with slots "
                    "sensor_raw, reference, angle_out, gw_status, calib_params, calib_cmd, calib_ack)"));
}

Result<void, Error> apply_e2e_spec(RoleMap& map, std::string_view key, std::string_view spec) {
  const std::string context = join({"e2e.", key});
  auto slot = parse_message_slot(key);
  if (!slot) {
    for (std::size_t i = 0; i < kMessageSlotCount; ++i) {
      if (!map.messages[i].message.empty() && map.messages[i].message == key) {
        slot = static_cast<MessageSlot>(i);
      }
    }
  }
  if (!slot) {
    return unexpected(Error::bad_data(context + ": not a message slot (sensor_raw, angle_out, ...) or a bound message name"));
  }
  const auto words = tokens(spec);
  if (words.empty()) {
    return unexpected(Error::bad_data(context + ": empty E2E spec (use \"none\")"));
  }
  const auto algorithm = parse_e2e_algorithm(words.front());
  if (!algorithm || *algorithm == E2eAlgorithm::kCustom) {
    return unexpected(Error::bad_data(context + ": unknown E2E algorithm " + quoted(words.front()) +
                      " (none, crc8h2f, autosar_p2, crc8_sae_j1850, xor, hyundai_sas11)"));
  }
  MessageRoleConfig m = map[*slot];
  m.algorithm = *algorithm;
  for (std::size_t i = 1; i < words.size(); ++i) {
    const std::string_view word = words[i];
    const auto eq = word.find('=');
    const std::string_view name = word.substr(0, eq);
    const std::string_view value = eq == std::string_view::npos ? std::string_view{} : word.substr(eq + 1);
    if (name == "no_data_id" && eq == std::string_view::npos) {
      m.append_data_id = false;
    } else if (name == "data_id") {
      const auto v = parse_byte(value);
      if (!v) {
        return unexpected(Error::bad_data(context + ": data_id " + quoted(value) + " is not 0-255"));
      }
      m.data_id = *v;
    } else if (name == "data_id_list") {
      std::array<std::uint8_t, 16> list{};
      std::size_t n = 0;
      std::string_view rest = value;
      while (!rest.empty()) {
        const auto comma = rest.find(',');
        const std::string_view item = rest.substr(0, comma);
        const auto v = parse_byte(item);
        if (!v || n == list.size()) {
          return unexpected(Error::bad_data(context + ": data_id_list needs 1 or 16 values 0-255"));
        }
        list[n++] = *v;
        rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
      }
      if (n == 1) {
        list.fill(list[0]);
      } else if (n != 16) {
        return unexpected(Error::bad_data(context + ": data_id_list needs 1 or 16 values, got " + std::to_string(n)));
      }
      m.data_id_list = list;
    } else if (name == "max_delta") {
      const auto v = parse_uint(value);
      if (!v || *v < 1 || *v > 255) {
        return unexpected(Error::bad_data(context + ": max_delta " + quoted(value) + " is not 1-255"));
      }
      m.max_delta = static_cast<std::uint8_t>(*v);
    } else if (name == "timeout_ms") {
      const auto v = parse_double(value);
      if (!v || *v < 0) {
        return unexpected(Error::bad_data(context + ": timeout_ms " + quoted(value) + " is not a duration"));
      }
      m.timeout_ns = static_cast<std::int64_t>(std::llround(*v * 1e6));
    } else {
      return unexpected(Error::bad_data(context + ": unknown option " + quoted(word) +
                        " (data_id=, data_id_list=, max_delta=, timeout_ms=, no_data_id)"));
    }
  }
  m.e2e_configured = true;
  map[*slot] = std::move(m);
  return {};
}

std::vector<std::string> referenced_dbcs(const RoleMap& map) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& m : map.messages) {
    if (!m.message.empty() && !m.dbc.empty() && seen.insert(m.dbc).second) {
      out.push_back(m.dbc);
    }
  }
  return out;
}

}  // namespace anglegw::protocol
