#pragma once
// Compiled signal codec. Codec(db) compiles, once, a per-signal extraction plan (byte window,
// shift, mask, sign extension, scaling) for every message; decode and encode then run without
// per-bit loops and without heap allocation. Lookup by (id, extended) is O(1).
//
//   anglegw::dbc::Codec codec(db);                      // db must outlive codec, unmodified
//   const auto* mc = codec.find(0x25, false);           // nullptr if unknown
//   std::array<anglegw::dbc::DecodedSignal, 64> out;   // >= mc->signal_count()
//   auto r = mc->decode(frame.payload(), out);          // out[i] <-> mc->message().signals[i]
//   if (out[0].present) use(out[0].physical.as_double());
//
// Physical values follow cantools exactly: factor 1 and offset 0 -> the raw value; factor and
// offset both integral -> exact integer arithmetic (int64/uint64, 64-bit values survive);
// otherwise the double `raw * factor + offset` (one multiply then one add, no FMA). Float
// signals: the IEEE value (float32 widened), then scaled unless factor 1 / offset 0.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>
#include <vector>

#include "anglegw/dbc/database.hpp"

namespace anglegw::dbc {

// A number that is an exact int64, an exact uint64 or a double.
struct Value {
  enum class Kind : std::uint8_t { kInt, kUint, kDouble };
  Kind kind = Kind::kInt;
  union {
    std::int64_t i = 0;
    std::uint64_t u;
    double d;
  };

  static constexpr Value from_int(std::int64_t v) { Value x; x.kind = Kind::kInt; x.i = v; return x; }
  static constexpr Value from_uint(std::uint64_t v) { Value x; x.kind = Kind::kUint; x.u = v; return x; }
  static constexpr Value from_double(double v) { Value x; x.kind = Kind::kDouble; x.d = v; return x; }
  [[nodiscard]] constexpr bool is_integer() const { return kind != Kind::kDouble; }
  [[nodiscard]] constexpr double as_double() const {
    return kind == Kind::kInt ? static_cast<double>(i) : kind == Kind::kUint ? static_cast<double>(u) : d;
  }
};

// One decoded signal. `present` is false for a signal outside the active multiplexer branch or
// not fully contained in a short frame; raw and physical are then unspecified.
struct DecodedSignal {
  Value raw;       // kInt (signed), kUint (unsigned) or kDouble (float signals)
  Value physical;  // see the header comment
  bool present = false;
};

// DecodeResult::flags bits.
enum DecodeFlag : std::uint8_t {
  kDecodeShortFrame = 1u << 0,         // payload shorter than the message: some signals missing
  kDecodeUnknownMultiplexer = 1u << 1, // a multiplexor's value selects no signal
  kDecodeLongFrame = 1u << 2,          // payload longer than the message (decoded normally)
};

struct DecodeResult {
  std::uint8_t flags = 0;     // DecodeFlag bits
  std::uint16_t present = 0;  // number of signals decoded
  [[nodiscard]] bool complete() const { return (flags & (kDecodeShortFrame | kDecodeUnknownMultiplexer)) == 0; }
};

// Input of one signal to encode.
struct EncodeValue {
  enum class Kind : std::uint8_t { kUnset, kPhysical, kRaw };
  Kind kind = Kind::kUnset;
  Value value;  // physical value (kPhysical) or raw value (kRaw; for float signals the float value)
  static EncodeValue physical(Value v) { return {Kind::kPhysical, v}; }
  static EncodeValue physical(double v) { return {Kind::kPhysical, Value::from_double(v)}; }
  static EncodeValue raw(Value v) { return {Kind::kRaw, v}; }
};

enum class RangePolicy : std::uint8_t {
  kError,  // out of range -> EncodeStatus::kOutOfRange (default)
  kClamp,  // clamp to the physical range (if declared) and to the raw range of the bits
  kWrap,   // ignore the physical range; keep the low `length` bits of the raw value
};
enum class MissingPolicy : std::uint8_t {
  kError,       // an active signal without a value -> kMissingSignal (default)
  kStartValue,  // use GenSigStartValue, else raw 0
};

struct EncodeOptions {
  RangePolicy range = RangePolicy::kError;
  bool check_physical_range = true;  // check [min|max] when declared (not [0|0])
  MissingPolicy missing = MissingPolicy::kError;
};

enum class EncodeStatus : std::uint8_t {
  kOk,
  kOutOfRange,      // value outside the physical or raw range (policy kError)
  kNotANumber,      // NaN/Inf for an integer signal
  kMissingSignal,   // active signal without a value (policy kError)
  kInactiveSignal,  // a value for a signal outside the selected multiplexer branch
  kBufferTooSmall,  // payload span shorter than the message length
};

struct EncodeResult {
  EncodeStatus status = EncodeStatus::kOk;
  std::int32_t signal = -1;  // index of the offending signal, -1 if none
  [[nodiscard]] bool ok() const { return status == EncodeStatus::kOk; }
};
[[nodiscard]] std::string_view to_string(EncodeStatus status);

// One signal's compiled extraction plan (implementation detail, exposed for inspection).
struct SignalPlan {
  // Hot: the no-branch extraction of every integer signal up to 63 bits (and 64-bit identity).
  std::uint32_t window = 0;     // first byte of the 8-byte load window
  std::uint32_t end = 0;        // payload bytes needed to hold the signal (last byte + 1)
  std::uint64_t mask = 0;       // low `length` bits
  std::uint64_t sign_bit = 0;   // 1 << (length - 1) if signed, else 0: sign extension is
                                //   (bits ^ sign_bit) - sign_bit
  std::uint8_t rshift = 0;      // right shift of the (byte-swapped for Motorola) window
  std::uint8_t sext = 0;        // sign extension shift (64 - length for signed, else 0)
  std::uint8_t fast = 0;        // 0 generic, 1 identity, 2 double raw * factor + offset
  std::uint8_t raw_kind = 0;    // Value::Kind of the raw value
  bool big_endian = false;
  std::uint8_t double_read = 0; // read_double() inline: 0 no, 1 the raw value, 2 raw * factor + offset
                                //   (a fast signal whose double result is as_double() of decode's)
  bool fast_encode = false;     // integer signal of at most 53 bits, not integer-scaled
  bool fast_raw_encode = false; // integer signal of at most 53 bits (raw inputs)
  std::uint8_t conversion = 0;  // internal conversion kind
  std::uint8_t value_type = 0;  // ValueType
  double factor = 1;
  double offset = 0;
  double raw_min = 0;           // raw range of the bits (fast_raw_encode)
  double raw_max = 0;
  double phys_min = 0;          // declared physical range
  double phys_max = 0;
  bool has_range = false;
  // Cold.
  std::uint8_t shift = 0;       // LE: LSB offset in the window; BE: MSB offset from the window's top
  std::uint8_t length = 0;      // bits 1..64
  bool wide = false;            // spans 9 bytes: byte window+8 is needed too
  bool is_signed = false;
  bool is_multiplexer = false;
  std::int64_t int_factor = 1;
  std::int64_t int_offset = 0;
  std::int32_t multiplexer = -1;          // index of the selecting multiplexor, -1 if none
  const MuxRange* mux_ranges = nullptr;   // into the Signal (the Database must outlive the Codec)
  std::uint32_t mux_count = 0;
  std::uint32_t selects_first = 0;        // multiplexors: union of the children's ranges in
  std::uint32_t selects_count = 0;        //   MessageCodec::selector_ranges_
};

class Codec;

namespace detail {
// How a signal's raw value becomes its physical value (SignalPlan::conversion).
enum Conversion : std::uint8_t {
  kIdentity,      // integer raw is the physical value
  kIntLinear,     // exact integer raw * factor + offset
  kDoubleLinear,  // double(raw) * factor + offset
  kFloatIdentity,
  kFloatLinear,
};

// Round half to even (default rounding mode), exact for all doubles.
inline double round_half_even(double x) noexcept {
  if (!(__builtin_fabs(x) < 4503599627370496.0)) return x;  // >= 2^52: already integral (or NaN)
  const double t = (__builtin_fabs(x) + 4503599627370496.0) - 4503599627370496.0;
  return __builtin_copysign(t, x);
}

// The raw bits of physical `x` for a fast_encode signal whose range check has passed: the
// rounded (x - offset) / factor, or x itself for the identity; false beyond the raw range.
inline bool scaled_to_raw(const SignalPlan& p, double x, std::uint64_t& raw_bits) noexcept {
  const double r = round_half_even(p.conversion == kIdentity ? x : (x - p.offset) / p.factor);
  if (!(r >= p.raw_min && r <= p.raw_max)) return false;
  raw_bits = static_cast<std::uint64_t>(static_cast<std::int64_t>(r)) & p.mask;
  return true;
}

// Payload bytes [at, at + 8) as a little-endian number.
inline std::uint64_t load_le64(const std::uint8_t* at) noexcept {
  std::uint64_t word;
  std::memcpy(&word, at, 8);
  if constexpr (std::endian::native == std::endian::big) word = __builtin_bswap64(word);
  return word;
}
inline void store_le64(std::uint8_t* at, std::uint64_t word) noexcept {
  if constexpr (std::endian::native == std::endian::big) word = __builtin_bswap64(word);
  std::memcpy(at, &word, 8);
}
// A fast-path signal's raw bits in its window's little-endian word, masked and placed: a Motorola
// field is the byte swap of its big-endian placement.
inline std::uint64_t field_mask_in_le_word(const SignalPlan& p) noexcept {
  const std::uint64_t field = p.mask << p.rshift;
  return p.big_endian ? __builtin_bswap64(field) : field;
}
inline std::uint64_t field_bits_in_le_word(const SignalPlan& p, std::uint64_t raw_bits) noexcept {
  const std::uint64_t bits = (raw_bits & p.mask) << p.rshift;
  return p.big_endian ? __builtin_bswap64(bits) : bits;
}
}  // namespace detail

// The compiled plan of one message.
class MessageCodec {
 public:
  [[nodiscard]] const Message& message() const { return *message_; }
  [[nodiscard]] std::size_t signal_count() const { return plans_.size(); }
  [[nodiscard]] std::uint32_t length() const { return message_->length; }

  // Decodes every active signal into out[i] (i = index in message().signals). `out` must hold
  // at least signal_count() entries (extra entries are untouched). Never reads past payload.
  DecodeResult decode(std::span<const std::uint8_t> payload, std::span<DecodedSignal> out) const noexcept;
  // One signal, ignoring multiplexing (present = fully inside the payload).
  [[nodiscard]] DecodedSignal decode_signal(std::span<const std::uint8_t> payload, std::size_t index) const noexcept;

  // Encodes in[i] into payload[0, length()): zero-fills the payload, then sets the signals.
  // Multiplexors are encoded first; values for signals outside the selected branch are rejected.
  EncodeResult encode(std::span<const EncodeValue> in, std::span<std::uint8_t> payload,
                      const EncodeOptions& options = {}) const noexcept;
  // Sets one signal's bits in an existing payload (other bits unchanged); no mux checks.
  EncodeResult encode_signal(std::size_t index, const EncodeValue& value, std::span<std::uint8_t> payload,
                             const EncodeOptions& options = {}) const noexcept;
  // Physical -> raw bits (masked to the signal length) with rounding and range policy.
  EncodeResult to_raw(std::size_t index, const EncodeValue& value, std::uint64_t& raw_bits,
                      const EncodeOptions& options = {}) const noexcept;

  // ---- One signal on a frame path: inline for the common signals, no Value, no result struct.
  // to_raw() of a physical double with the default (strict) options, where it is a common case:
  // true and `raw_bits` set, else false and the caller asks to_raw() (out of range, NaN, float...).
  bool physical_to_raw(std::size_t index, double x, std::uint64_t& raw_bits) const noexcept {
    const SignalPlan& p = plans_[index];
    if (!p.fast_encode || (p.has_range && !(x >= p.phys_min && x <= p.phys_max))) return false;
    return detail::scaled_to_raw(p, x, raw_bits);
  }
  // decode_signal(payload, index).physical.as_double() (multiplexing ignored): true and `value`
  // set, or false (`value` untouched) when the payload does not hold the signal.
  bool read_double(std::size_t index, std::span<const std::uint8_t> payload, double& value) const noexcept {
    const SignalPlan& p = plans_[index];
    if (p.double_read == 0 || payload.size() < fast_length_) return read_double_general(index, payload, value);
    const std::uint64_t le = detail::load_le64(payload.data() + p.window);
    const std::uint64_t bits = ((p.big_endian ? __builtin_bswap64(le) : le) >> p.rshift) & p.mask;
    const double raw = static_cast<double>(static_cast<std::int64_t>((bits ^ p.sign_bit) - p.sign_bit));
    if (p.double_read == 1) {
      value = raw;
    } else {
      const double scaled = raw * p.factor;  // one multiply, then one add, as decode
      value = scaled + p.offset;
    }
    return true;
  }
  // Sets raw bits (from to_raw()) into an existing payload, other bits unchanged, as
  // encode_signal() does; false (nothing written) when the payload does not hold the signal.
  bool insert_raw(std::size_t index, std::uint64_t raw_bits, std::span<std::uint8_t> payload) const noexcept {
    const SignalPlan& p = plans_[index];
    if (p.wide || payload.size() < fast_length_ || p.end > payload.size()) {
      return insert_raw_general(index, raw_bits, payload);
    }
    std::uint8_t* window = payload.data() + p.window;
    const std::uint64_t word = detail::load_le64(window);
    detail::store_le64(window, (word & ~detail::field_mask_in_le_word(p)) | detail::field_bits_in_le_word(p, raw_bits));
    return true;
  }
  // A message of at most 8 bytes with every signal in bytes 0-7: an 8-byte payload is one
  // little-endian word, and insert_into_word() sets a signal's bits in it in a register (what
  // insert_raw() stores), so several signals cost one load and one store of the payload.
  [[nodiscard]] bool single_word() const noexcept { return single_word_; }
  [[nodiscard]] std::uint64_t insert_into_word(std::size_t index, std::uint64_t word,
                                               std::uint64_t raw_bits) const noexcept {
    const SignalPlan& p = plans_[index];
    return (word & ~detail::field_mask_in_le_word(p)) | detail::field_bits_in_le_word(p, raw_bits);
  }

  [[nodiscard]] std::span<const SignalPlan> plans() const { return plans_; }

 private:
  friend class Codec;
  // What decode() and encode() do not do inline (multiplexing, short frames, wide or float
  // signals, range policies, errors); out of line so that the common paths stay small.
  [[gnu::noinline]] DecodeResult decode_general(std::span<const std::uint8_t> payload,
                                                std::span<DecodedSignal> out) const noexcept;
  [[gnu::noinline]] EncodeResult encode_general(std::span<const EncodeValue> in, std::span<std::uint8_t> payload,
                                                const EncodeOptions& options) const noexcept;
  // read_double() and insert_raw() where the inline path does not apply (short payloads, wide,
  // float or integer-scaled signals).
  [[gnu::noinline]] bool read_double_general(std::size_t index, std::span<const std::uint8_t> payload,
                                             double& value) const noexcept;
  [[gnu::noinline]] bool insert_raw_general(std::size_t index, std::uint64_t raw_bits,
                                            std::span<std::uint8_t> payload) const noexcept;
  // to_raw() without its inline common case.
  EncodeResult general_to_raw(std::size_t index, const EncodeValue& value, std::uint64_t& raw_bits,
                              const EncodeOptions& options) const noexcept;
  const Message* message_ = nullptr;
  std::vector<SignalPlan> plans_;
  std::vector<std::uint32_t> order_;  // evaluation order: multiplexors before their children
  std::vector<MuxRange> selector_ranges_;
  std::uint32_t fast_length_ = 8;     // payloads at least this long take the no-copy path
  std::uint32_t all_end_ = 0;         // payload length holding every signal
  bool all_fast_ = false;             // every signal on the fast path
  bool single_word_ = false;          // message of at most 8 bytes, every signal in bytes 0-7:
                                      //   one 64-bit word holds the whole frame
  bool word_decode_ = false;          // single_word_, all_fast_ and not multiplexed
  bool word_encode_ = false;          // single_word_, not multiplexed, every signal fast_raw_encode
  bool multiplexed_ = false;
};

class Codec {
 public:
  Codec() = default;
  explicit Codec(const Database& db);  // `db` must outlive the Codec and stay unmodified

  [[nodiscard]] const MessageCodec* find(std::uint32_t id, bool extended) const noexcept;  // O(1)
  [[nodiscard]] const MessageCodec* find(std::string_view name) const noexcept;
  [[nodiscard]] std::span<const MessageCodec> messages() const { return messages_; }

 private:
  std::vector<MessageCodec> messages_;
  std::vector<std::int32_t> standard_;        // 2048 entries: index into messages_ or -1
  std::vector<std::uint32_t> extended_keys_;  // open addressing, key = id + 1 (0 = empty)
  std::vector<std::int32_t> extended_index_;
  std::uint32_t extended_mask_ = 0;
};

}  // namespace anglegw::dbc
