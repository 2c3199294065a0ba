#pragma once
// The DBC model: a Database of Messages of Signals, with nodes, value tables, attributes (with
// their BA_DEF_DEF_ defaults), comments, signal groups, environment variables and the full
// multiplexer tree (simple, cascaded and independent multiplexors, SG_MUL_VAL_ ranges).
//
// The model is plain data, built by the parser (parser.hpp) and read by the codec (codec.hpp).
// Signal and message order is the order of the DBC file. Values are kept as written: factor,
// offset, minimum and maximum as doubles; raw numbers of choices and mux values as integers.

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace anglegw::dbc {

// A diagnostic with its location: "file:line:col: message". Used for parse errors and warnings.
struct ParseError {
  std::string file;       // as given to load_file, or "<string>" for parse_string
  std::uint32_t line = 0;    // 1-based; 0 when the error concerns the whole file
  std::uint32_t column = 0;  // 1-based, in bytes
  std::string message;
  bool io = false;  // the file could not be opened or read (else: what it says is wrong)
  // "file:line:col: message", printable: control bytes and bytes that are not UTF-8 (a binary
  // file's, quoted in a message) as \xNN, so a terminal shows what they were.
  [[nodiscard]] std::string to_string() const;
};
using Diagnostic = ParseError;

// `text` with control bytes and invalid UTF-8 as \xNN (valid UTF-8 kept).
[[nodiscard]] std::string printable(std::string_view text);

enum class ByteOrder : std::uint8_t {
  kLittleEndian,  // Intel, "@1": start bit is the least significant bit
  kBigEndian,     // Motorola, "@0": start bit is the most significant bit (sawtooth numbering)
};

enum class ValueType : std::uint8_t {
  kInteger,  // two's complement if Signal::is_signed, else unsigned
  kFloat32,  // SIG_VALTYPE_ 1: IEEE 754 single (length 32)
  kFloat64,  // SIG_VALTYPE_ 2: IEEE 754 double (length 64)
};

// An attribute value: INT and HEX as int64, FLOAT as double, STRING as string, ENUM as the
// enumerator's name (an index given in BA_ is resolved to the name).
using AttributeValue = std::variant<std::int64_t, double, std::string>;

enum class AttributeType : std::uint8_t { kInt, kHex, kFloat, kString, kEnum };
enum class AttributeObject : std::uint8_t {
  kNetwork, kNode, kMessage, kSignal, kEnvVar,
  kNodeSignalRel,   // BA_DEF_REL_ BU_SG_REL_
  kNodeMessageRel,  // BA_DEF_REL_ BU_BO_REL_
  kNodeEnvVarRel,   // BA_DEF_REL_ BU_EV_REL_
};

struct AttributeDefinition {
  std::string name;
  AttributeObject object = AttributeObject::kNetwork;
  AttributeType type = AttributeType::kInt;
  double minimum = 0;  // INT, HEX, FLOAT
  double maximum = 0;
  std::vector<std::string> enum_values;         // ENUM
  std::optional<AttributeValue> default_value;  // BA_DEF_DEF_ / BA_DEF_DEF_REL_
};

struct Attribute {
  std::string name;
  AttributeValue value;
};
using Attributes = std::vector<Attribute>;

// Explicit value from `attributes`, else nullptr.
[[nodiscard]] const AttributeValue* find_attribute(const Attributes& attributes, std::string_view name);
// An integer view of an attribute value (INT/HEX/FLOAT truncated; ENUM/STRING: nullopt).
[[nodiscard]] std::optional<std::int64_t> attribute_as_int(const AttributeValue& value);
[[nodiscard]] std::optional<double> attribute_as_double(const AttributeValue& value);

// BA_REL_: an attribute on a (node, message|signal|env var) relation.
struct RelationAttribute {
  std::string name;
  AttributeObject object = AttributeObject::kNodeMessageRel;
  std::string node;
  std::uint32_t message_id = 0;  // as in the DBC (bit 31 = extended)
  std::string signal;            // kNodeSignalRel
  std::string env_var;           // kNodeEnvVarRel
  AttributeValue value;
};

struct Choice {
  std::int64_t value = 0;  // raw value (for 64-bit unsigned signals: the bit pattern)
  std::string name;
};

// Inclusive range of multiplexer raw values selecting a signal.
struct MuxRange {
  std::uint64_t low = 0;
  std::uint64_t high = 0;
};

struct Signal {
  std::string name;
  std::uint32_t start_bit = 0;  // as in the DBC
  std::uint32_t length = 1;     // bits, 1..64
  ByteOrder byte_order = ByteOrder::kLittleEndian;
  bool is_signed = false;
  ValueType value_type = ValueType::kInteger;
  double factor = 1;
  double offset = 0;
  double minimum = 0;  // physical range from [min|max]; [0|0] means "not declared"
  double maximum = 0;
  std::string unit;
  std::vector<std::string> receivers;
  std::string comment;
  std::vector<Choice> choices;  // VAL_ (or via a value table), sorted by value
  Attributes attributes;        // explicit BA_ values (defaults: Database::attribute_definitions)
  std::optional<double> initial_raw;  // GenSigStartValue (explicit or default), raw units

  // Multiplexing. `multiplexer` is the index (in Message::signals) of the multiplexor switch
  // that selects this signal, or -1 if it is always present (subject to its own parent).
  // `multiplexer_values` lists the switch's raw values that select it (mN or SG_MUL_VAL_).
  bool is_multiplexer = false;  // "M" or "mNM"
  std::int32_t multiplexer = -1;
  std::vector<MuxRange> multiplexer_values;

  [[nodiscard]] bool has_range() const { return !(minimum == 0 && maximum == 0); }
  // Factor and offset are both integral: physical values are exact integers.
  [[nodiscard]] bool integral_scaling() const;
  [[nodiscard]] bool is_float() const { return value_type != ValueType::kInteger; }
  [[nodiscard]] const std::string* choice_name(std::int64_t raw) const;  // nullptr if none
  [[nodiscard]] std::optional<std::int64_t> choice_value(std::string_view name) const;
  // Bits the signal occupies, as (first byte, last byte) of the payload; last < 64 for valid layouts.
  [[nodiscard]] std::uint32_t first_byte() const;
  [[nodiscard]] std::uint32_t last_byte() const;
};

// The signal's factor and offset map raw values to physical ones and back: finite, factor not 0.
[[nodiscard]] inline bool scales(const Signal& signal) noexcept {
  return signal.factor != 0 && std::isfinite(signal.factor) && std::isfinite(signal.offset);
}

struct SignalGroup {
  std::string name;
  std::uint32_t repetitions = 1;
  std::vector<std::string> signals;
};

enum class FrameFormat : std::uint8_t { kClassic, kFd, kJ1939 };

struct J1939Info {
  std::uint8_t priority = 0;
  std::uint32_t pgn = 0;  // parameter group number (PDU1: destination byte cleared)
  std::uint8_t source_address = 0;
  std::optional<std::uint8_t> destination;  // PDU1 only
};

struct Message {
  std::uint32_t id = 0;   // 11- or 29-bit identifier without the flag bit
  bool extended = false;  // bit 31 of the DBC id (or --lenient-ids)
  std::string name;
  std::uint32_t length = 0;  // payload bytes (0-64)
  std::vector<std::string> senders;  // BO_ transmitter (unless "Vector__XXX") then BO_TX_BU_
  std::vector<Signal> signals;
  std::string comment;
  Attributes attributes;
  std::vector<SignalGroup> signal_groups;

  FrameFormat format = FrameFormat::kClassic;  // from VFrameFormat (value or BA_DEF_DEF_)
  bool is_fd = false;
  bool brs = false;                            // CANFD_BRS
  std::optional<std::uint32_t> cycle_time_ms;  // GenMsgCycleTime (explicit or default)
  std::optional<J1939Info> j1939;              // when the frame format or ProtocolType is J1939

  [[nodiscard]] bool is_multiplexed() const;
  [[nodiscard]] std::int32_t find_signal(std::string_view name) const;  // index or -1
  // DLC code for `length` (0-8, 9..15 for 12,16,20,24,32,48,64); -1 for a non-DLC length.
  [[nodiscard]] int dlc() const;
};

// The DLC table: payload length of each DLC code 0..15 (CAN FD).
[[nodiscard]] std::uint32_t dlc_to_length(std::uint32_t dlc);
// DLC code of a payload length, or -1 when `length` is not one of 0-8, 12, 16, 20, 24, 32, 48, 64.
[[nodiscard]] int length_to_dlc(std::uint32_t length);

struct Node {
  std::string name;
  std::string comment;
  Attributes attributes;
};

struct ValueTable {
  std::string name;
  std::vector<Choice> choices;
};

struct EnvironmentVariable {
  std::string name;
  std::uint32_t type = 0;  // 0 integer, 1 float, 2 string
  double minimum = 0;
  double maximum = 0;
  std::string unit;
  double initial_value = 0;
  std::uint32_t id = 0;
  std::string access_type;  // e.g. DUMMY_NODE_VECTOR0
  std::vector<std::string> access_nodes;
  std::optional<std::uint32_t> data_size;  // ENVVAR_DATA_
  std::string comment;
  std::vector<Choice> choices;
  Attributes attributes;
};

struct Database {
  std::string version;
  std::vector<std::string> new_symbols;  // NS_
  std::optional<std::uint32_t> baudrate; // BS_
  std::string comment;                   // CM_ "..." (network)
  std::vector<Node> nodes;
  std::vector<ValueTable> value_tables;
  std::vector<Message> messages;
  std::vector<EnvironmentVariable> env_vars;
  std::vector<AttributeDefinition> attribute_definitions;  // BA_DEF_ and BA_DEF_REL_
  Attributes attributes;                                   // network BA_
  std::vector<RelationAttribute> relation_attributes;      // BA_REL_
  std::vector<Diagnostic> warnings;  // from loading (overlaps, skipped keywords, ...)

  [[nodiscard]] const Message* find_message(std::uint32_t id, bool extended) const;  // linear; use Codec for O(1)
  [[nodiscard]] const Message* find_message(std::string_view name) const;
  [[nodiscard]] const Node* find_node(std::string_view name) const;
  [[nodiscard]] const AttributeDefinition* find_definition(std::string_view name, AttributeObject object) const;
  // Explicit value or the BA_DEF_DEF_ default; nullptr if neither.
  [[nodiscard]] const AttributeValue* attribute(const Message& message, std::string_view name) const;
  [[nodiscard]] const AttributeValue* attribute(const Signal& signal, std::string_view name) const;
  [[nodiscard]] const AttributeValue* attribute(const Node& node, std::string_view name) const;
  [[nodiscard]] const AttributeValue* network_attribute(std::string_view name) const;
  [[nodiscard]] std::size_t signal_count() const;
};

}  // namespace anglegw::dbc
