// Compiled codec. Each signal is read with one unaligned 8-byte load (two for the rare 64-bit
// signal that spans 9 bytes), a byte swap for Motorola, a shift and a mask. The load window is
// placed so that it stays inside the message: a payload at least `fast_length_` bytes long is
// read in place; a shorter one is first copied into a zeroed stack buffer.
//
// Messages of at most 8 bytes (classic CAN; `single_word_`) have every window at byte 0: decode
// loads the frame once as a little-endian word and its byte swap, encode builds the frame in one
// register. Those common paths sit in decode()/encode() with everything else in
// decode_general()/encode_general(), so that they stay small (no stack buffer, few saved
// registers); fast_to_raw() is the inline common case of to_raw(), with the same floating-point
// operations.

#include "anglegw/dbc/codec.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace anglegw::dbc {
namespace {

__extension__ using Int128 = __int128;
__extension__ using Uint128 = unsigned __int128;

using detail::Conversion;
using detail::kDoubleLinear;
using detail::kFloatIdentity;
using detail::kFloatLinear;
using detail::kIdentity;
using detail::kIntLinear;
using detail::round_half_even;

constexpr std::size_t kBufferSize = 80;

using detail::load_le64;
using detail::store_le64;
inline std::uint64_t load_be64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  if constexpr (std::endian::native == std::endian::little) v = __builtin_bswap64(v);
  return v;
}
// The first `size` (< 8) bytes, zero-extended.
inline std::uint64_t load_le_partial(const std::uint8_t* p, std::size_t size) {
  alignas(8) std::uint8_t bytes[8] = {};
  if (size) std::memcpy(bytes, p, size);
  return load_le64(bytes);
}
inline void store_be64(std::uint8_t* p, std::uint64_t v) {
  if constexpr (std::endian::native == std::endian::little) v = __builtin_bswap64(v);
  std::memcpy(p, &v, 8);
}

// Raw bits of a signal, masked, from a buffer that holds window + 8 (+1 if wide) bytes.
inline std::uint64_t extract(const SignalPlan& p, const std::uint8_t* data) {
  const std::uint8_t* w = data + p.window;
  if (!p.wide) {
    if (!p.big_endian) return (load_le64(w) >> p.shift) & p.mask;
    return (load_be64(w) >> (64u - p.shift - p.length)) & p.mask;
  }
  if (!p.big_endian) {
    const Uint128 v = static_cast<Uint128>(load_le64(w)) | (static_cast<Uint128>(w[8]) << 64);
    return static_cast<std::uint64_t>(v >> p.shift) & p.mask;
  }
  const Uint128 v = (static_cast<Uint128>(load_be64(w)) << 8) | w[8];
  return static_cast<std::uint64_t>(v >> (72u - p.shift - p.length)) & p.mask;
}

inline void insert(const SignalPlan& p, std::uint8_t* data, std::uint64_t raw) {
  std::uint8_t* w = data + p.window;
  raw &= p.mask;
  if (!p.wide) {
    const std::uint64_t m = p.mask << p.rshift;
    if (!p.big_endian) store_le64(w, (load_le64(w) & ~m) | (raw << p.rshift));
    else store_be64(w, (load_be64(w) & ~m) | (raw << p.rshift));
    return;
  }
  if (!p.big_endian) {
    Uint128 v = static_cast<Uint128>(load_le64(w)) | (static_cast<Uint128>(w[8]) << 64);
    const Uint128 m = static_cast<Uint128>(p.mask) << p.shift;
    v = (v & ~m) | (static_cast<Uint128>(raw) << p.shift);
    store_le64(w, static_cast<std::uint64_t>(v));
    w[8] = static_cast<std::uint8_t>(v >> 64);
  } else {
    Uint128 v = (static_cast<Uint128>(load_be64(w)) << 8) | w[8];
    const unsigned s = 72u - p.shift - p.length;
    const Uint128 m = static_cast<Uint128>(p.mask) << s;
    v = (v & ~m) | (static_cast<Uint128>(raw) << s);
    store_be64(w, static_cast<std::uint64_t>(v >> 8));
    w[8] = static_cast<std::uint8_t>(v);
  }
}

inline std::int64_t sign_extend(std::uint64_t raw, unsigned length) {
  const unsigned s = 64u - length;
  return static_cast<std::int64_t>(raw << s) >> s;
}

Value integer_value(Int128 v) {
  if (v >= std::numeric_limits<std::int64_t>::min() && v <= std::numeric_limits<std::int64_t>::max())
    return Value::from_int(static_cast<std::int64_t>(v));
  if (v > 0 && v <= static_cast<Int128>(std::numeric_limits<std::uint64_t>::max()))
    return Value::from_uint(static_cast<std::uint64_t>(v));
  return Value::from_double(static_cast<double>(v));
}

// Branch-free sign extension of a fast-path signal's masked bits: (bits ^ s) - s with s the
// sign bit (0 for unsigned signals), modulo 2^64. Cheaper than a pair of variable shifts.
inline std::int64_t sign_extended(const SignalPlan& p, std::uint64_t bits) {
  return static_cast<std::int64_t>((bits ^ p.sign_bit) - p.sign_bit);
}

// The fast path (signals with `SignalPlan::fast` set): from the little-endian word of the
// signal's window, an optional byte swap, a shift, a mask and the sign extension.
inline std::int64_t fast_raw(const SignalPlan& p, std::uint64_t le_word) {
  const std::uint64_t word = p.big_endian ? __builtin_bswap64(le_word) : le_word;
  return sign_extended(p, (word >> p.rshift) & p.mask);
}

// Builds the result in a local and assigns it whole, so that `physical = raw` copies registers:
// copying `out.raw` into `out.physical` read back two stores just made, a store-to-load
// forwarding stall that cost more than the extraction itself.
inline void store_fast(const SignalPlan& p, std::int64_t raw, DecodedSignal& out) {
  DecodedSignal d;
  d.raw.kind = static_cast<Value::Kind>(p.raw_kind);
  d.raw.i = raw;
  if (p.fast == 1) {
    d.physical = d.raw;
  } else {
    d.physical.kind = Value::Kind::kDouble;
    d.physical.d = static_cast<double>(raw) * p.factor + p.offset;
  }
  d.present = true;
  out = d;
}

inline void decode_fast(const SignalPlan& p, const std::uint8_t* data, DecodedSignal& out) {
  store_fast(p, fast_raw(p, load_le64(data + p.window)), out);
}

// Any signal, from its raw bits. Returned by value so that the caller stores it whole (see
// store_fast).
inline DecodedSignal converted(const SignalPlan& p, std::uint64_t bits) {
  DecodedSignal out;
  out.present = true;
  switch (p.conversion) {
    case kIdentity:
      out.raw = p.is_signed ? Value::from_int(sign_extend(bits, p.length)) : Value::from_uint(bits);
      out.physical = out.raw;
      return out;
    case kDoubleLinear:
      if (p.is_signed) {
        const std::int64_t r = sign_extend(bits, p.length);
        out.raw = Value::from_int(r);
        out.physical = Value::from_double(static_cast<double>(r) * p.factor + p.offset);
      } else {
        out.raw = Value::from_uint(bits);
        out.physical = Value::from_double(static_cast<double>(bits) * p.factor + p.offset);
      }
      return out;
    case kIntLinear: {
      Int128 r;
      if (p.is_signed) {
        const std::int64_t s = sign_extend(bits, p.length);
        out.raw = Value::from_int(s);
        r = s;
      } else {
        out.raw = Value::from_uint(bits);
        r = static_cast<Int128>(bits);
      }
      out.physical = integer_value(r * p.int_factor + p.int_offset);
      return out;
    }
    default: {
      double f;
      if (p.value_type == static_cast<std::uint8_t>(ValueType::kFloat32)) {
        float x;
        const auto b32 = static_cast<std::uint32_t>(bits);
        std::memcpy(&x, &b32, 4);
        f = static_cast<double>(x);
      } else {
        std::memcpy(&f, &bits, 8);
      }
      out.raw = Value::from_double(f);
      out.physical = p.conversion == kFloatIdentity ? out.raw : Value::from_double(f * p.factor + p.offset);
      return out;
    }
  }
}

inline bool in_ranges(const MuxRange* ranges, std::uint32_t count, std::uint64_t v) {
  for (std::uint32_t i = 0; i < count; ++i)
    if (v >= ranges[i].low && v <= ranges[i].high) return true;
  return false;
}

// Exact (num / den) rounded half to even, den != 0.
Int128 divide_half_even(Int128 num, Int128 den) {
  if (den < 0) {
    num = -num;
    den = -den;
  }
  Int128 q = num / den;
  Int128 r = num % den;
  if (r < 0) {  // floor
    q -= 1;
    r += den;
  }
  const Int128 twice = 2 * r;
  if (twice > den || (twice == den && (q & 1) != 0)) q += 1;
  return q;
}

// How read_double() may compute a signal inline: from the sign-extended raw value as an int64, as
// one double multiply and add, with the very value decode gives. The raw value fits an int64
// (signed, or unsigned of at most 63 bits); integer scaling is exact in doubles within 2^53.
std::uint8_t double_read_kind(const SignalPlan& p, const Signal& s) {
  if (p.wide || s.is_float() || (!s.is_signed && s.length >= 64)) return 0;
  if (p.conversion == kIdentity) return 1;
  if (p.conversion == kDoubleLinear) return 2;
  if (p.conversion == kIntLinear && std::ldexp(std::fabs(s.factor), static_cast<int>(s.length)) + std::fabs(s.offset) <= 0x1p53) {
    return 2;
  }
  return 0;
}

std::uint64_t raw_from_int128(Int128 v) { return static_cast<std::uint64_t>(static_cast<Uint128>(v)); }

// The common cases of MessageCodec::to_raw, inline: the same floating-point operations as the
// general path, so the same bits. false: not a common case, or out of range, or not a number;
// the general path decides (and reports the error). Forced inline: gcc -O2 would call it.
[[gnu::always_inline]] inline bool fast_to_raw(const SignalPlan& p, const EncodeValue& in,
                                               const EncodeOptions& options, std::uint64_t& raw_bits) {
  const Value& value = in.value;
  if (in.kind == EncodeValue::Kind::kPhysical && p.fast_encode) {
    const double x = value.as_double();
    if (options.check_physical_range && p.has_range && options.range != RangePolicy::kWrap &&
        !(x >= p.phys_min && x <= p.phys_max))
      return false;
    if (value.kind != Value::Kind::kDouble && p.conversion == kIdentity) {
      // An integer is its own raw value. Within 53 bits the double comparison is exact: the
      // conversion to double is monotonic and the bounds are representable.
      if (!(x >= p.raw_min && x <= p.raw_max)) return false;
      raw_bits = (value.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(value.i) : value.u) & p.mask;
      return true;
    }
    return detail::scaled_to_raw(p, x, raw_bits);
  }
  if (in.kind == EncodeValue::Kind::kRaw && p.fast_raw_encode) {
    if (value.kind == Value::Kind::kDouble) {
      const double r = round_half_even(value.d);
      if (!(r >= p.raw_min && r <= p.raw_max)) return false;
      raw_bits = static_cast<std::uint64_t>(static_cast<std::int64_t>(r)) & p.mask;
      return true;
    }
    const double x = value.as_double();  // exact comparison, as above
    if (!(x >= p.raw_min && x <= p.raw_max)) return false;
    raw_bits = (value.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(value.i) : value.u) & p.mask;
    return true;
  }
  return false;
}

// decode_signal() from a payload shorter than the message's windows, through a zeroed buffer.
// Apart (and not inline) so that the in-place path needs no buffer on its stack.
[[gnu::noinline]] DecodedSignal decode_from_short_payload(const SignalPlan& p, std::span<const std::uint8_t> payload) {
  alignas(8) std::uint8_t buffer[kBufferSize] = {};
  if (!payload.empty()) std::memcpy(buffer, payload.data(), std::min<std::size_t>(payload.size(), kBufferSize - 8));
  if (p.fast) {
    DecodedSignal o;
    decode_fast(p, buffer, o);
    return o;
  }
  return converted(p, extract(p, buffer));
}

// insert() into a payload shorter than the message's windows, through a zeroed buffer. Apart
// (and not inline) so that the in-place path needs no buffer on its stack.
[[gnu::noinline]] void insert_into_short_payload(const SignalPlan& p, std::span<std::uint8_t> payload,
                                                 std::uint64_t raw) {
  alignas(8) std::uint8_t buffer[kBufferSize] = {};
  const std::size_t copy = std::min<std::size_t>(payload.size(), kBufferSize - 8);
  if (copy) std::memcpy(buffer, payload.data(), copy);
  insert(p, buffer, raw);
  if (copy) std::memcpy(payload.data(), buffer, copy);
}

// Writes the first `length` (<= 8) bytes of a single_word_ frame.
inline void store_word(std::span<std::uint8_t> payload, std::uint32_t length, std::uint64_t word) {
  if (length == 8) {
    store_le64(payload.data(), word);
  } else if (length) {
    alignas(8) std::uint8_t bytes[8];
    store_le64(bytes, word);
    std::memcpy(payload.data(), bytes, length);
  }
}

}  // namespace

std::string_view to_string(EncodeStatus status) {
  switch (status) {
    case EncodeStatus::kOk: return "ok";
    case EncodeStatus::kOutOfRange: return "value out of range";
    case EncodeStatus::kNotANumber: return "not a finite number";
    case EncodeStatus::kMissingSignal: return "missing signal value";
    case EncodeStatus::kInactiveSignal: return "signal not in the selected multiplexer branch";
    case EncodeStatus::kBufferTooSmall: return "payload buffer too small";
  }
  return "unknown";
}

DecodeResult MessageCodec::decode(std::span<const std::uint8_t> payload, std::span<DecodedSignal> out) const noexcept {
  const std::size_t size = payload.size();
  const std::size_t n = plans_.size();
  if (!word_decode_ || size < all_end_ || out.size() < n) return decode_general(payload, out);
  // The common case, kept apart from decode_general so that it stays small: the whole frame in
  // one 64-bit word, every signal extracted from it.
  const std::uint64_t le = size >= 8 ? load_le64(payload.data()) : load_le_partial(payload.data(), size);
  const std::uint64_t be = __builtin_bswap64(le);
  for (std::size_t i = 0; i < n; ++i) {
    const SignalPlan& p = plans_[i];
    const std::uint64_t word = p.big_endian ? be : le;
    store_fast(p, sign_extended(p, (word >> p.rshift) & p.mask), out[i]);
  }
  DecodeResult result;
  if (size < message_->length) result.flags = kDecodeShortFrame;
  else if (size > message_->length) result.flags = kDecodeLongFrame;
  result.present = static_cast<std::uint16_t>(n);
  return result;
}

DecodeResult MessageCodec::decode_general(std::span<const std::uint8_t> payload,
                                          std::span<DecodedSignal> out) const noexcept {
  DecodeResult result;
  const std::size_t size = payload.size();
  const std::uint8_t* data = payload.data();
  alignas(8) std::uint8_t buffer[kBufferSize];
  if (size < fast_length_) {
    std::memset(buffer, 0, sizeof buffer);
    if (size) std::memcpy(buffer, data, std::min<std::size_t>(size, kBufferSize - 8));
    data = buffer;
  }
  if (size < message_->length) result.flags |= kDecodeShortFrame;
  else if (size > message_->length) result.flags |= kDecodeLongFrame;
  const std::size_t n = std::min(plans_.size(), out.size());
  std::uint16_t present = 0;
  if (!multiplexed_) {
    if (size >= all_end_ && n == plans_.size() && all_fast_) {
      // Every signal is inside the payload and on the fast path.
      for (std::size_t i = 0; i < n; ++i) decode_fast(plans_[i], data, out[i]);
      result.present = static_cast<std::uint16_t>(n);
      return result;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const SignalPlan& p = plans_[i];
      if (p.end <= size) {
        if (p.fast) {
          decode_fast(p, data, out[i]);
        } else {
          out[i] = converted(p, extract(p, data));
        }
        ++present;
      } else {
        out[i].present = false;
        result.flags |= kDecodeShortFrame;
      }
    }
    result.present = present;
    return result;
  }
  for (const std::uint32_t i : order_) {
    if (i >= n) continue;
    const SignalPlan& p = plans_[i];
    DecodedSignal& o = out[i];
    o.present = false;
    if (p.multiplexer >= 0) {
      const auto parent = static_cast<std::size_t>(p.multiplexer);
      if (parent >= n || !out[parent].present) continue;
      const Value& mux = out[parent].raw;
      const std::uint64_t v = mux.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(mux.i) : mux.u;
      if (!in_ranges(p.mux_ranges, p.mux_count, v)) continue;
    }
    if (p.end > size) {
      result.flags |= kDecodeShortFrame;
      continue;
    }
    if (p.fast) {
      decode_fast(p, data, o);
    } else {
      o = converted(p, extract(p, data));
    }
    ++present;
    if (p.selects_count) {
      const std::uint64_t v = o.raw.kind == Value::Kind::kInt ? static_cast<std::uint64_t>(o.raw.i) : o.raw.u;
      if (!in_ranges(selector_ranges_.data() + p.selects_first, p.selects_count, v))
        result.flags |= kDecodeUnknownMultiplexer;
    }
  }
  result.present = present;
  return result;
}

DecodedSignal MessageCodec::decode_signal(std::span<const std::uint8_t> payload, std::size_t index) const noexcept {
  if (index >= plans_.size()) return {};
  const SignalPlan& p = plans_[index];
  if (p.end > payload.size()) return {};
  if (payload.size() < fast_length_) return decode_from_short_payload(p, payload);
  if (p.fast) {
    DecodedSignal o;
    decode_fast(p, payload.data(), o);
    return o;
  }
  return converted(p, extract(p, payload.data()));
}

bool MessageCodec::read_double_general(std::size_t index, std::span<const std::uint8_t> payload,
                                       double& value) const noexcept {
  if (index >= plans_.size()) return false;
  const DecodedSignal d = decode_signal(payload, index);
  if (!d.present) return false;
  value = d.physical.as_double();
  return true;
}

bool MessageCodec::insert_raw_general(std::size_t index, std::uint64_t raw_bits,
                                      std::span<std::uint8_t> payload) const noexcept {
  if (index >= plans_.size()) return false;
  const SignalPlan& p = plans_[index];
  if (p.end > payload.size()) return false;
  if (payload.size() >= fast_length_) {
    insert(p, payload.data(), raw_bits);
  } else {
    insert_into_short_payload(p, payload, raw_bits);
  }
  return true;
}

EncodeResult MessageCodec::to_raw(std::size_t index, const EncodeValue& in, std::uint64_t& raw_bits,
                                  const EncodeOptions& options) const noexcept {
  if (index >= plans_.size()) return {EncodeStatus::kMissingSignal, static_cast<std::int32_t>(index)};
  if (fast_to_raw(plans_[index], in, options, raw_bits)) return {};
  return general_to_raw(index, in, raw_bits, options);
}

EncodeResult MessageCodec::general_to_raw(std::size_t index, const EncodeValue& in, std::uint64_t& raw_bits,
                                          const EncodeOptions& options) const noexcept {
  const auto fail = [&](EncodeStatus s) { return EncodeResult{s, static_cast<std::int32_t>(index)}; };
  const SignalPlan& p = plans_[index];
  const Signal& sig = message_->signals[index];
  const bool is_float = p.conversion == kFloatIdentity || p.conversion == kFloatLinear;

  // A factor of 0 or infinity (the parser warns) maps no physical value to a raw one: refused,
  // never written as zeros (the fast path leaves such signals to this one).
  if (in.kind == EncodeValue::Kind::kPhysical && !scales(sig)) return fail(EncodeStatus::kOutOfRange);
  EncodeValue v = in;
  if (v.kind == EncodeValue::Kind::kUnset) {
    if (options.missing == MissingPolicy::kError) return fail(EncodeStatus::kMissingSignal);
    v.kind = EncodeValue::Kind::kRaw;
    v.value = Value::from_double(sig.initial_raw.value_or(0.0));
    if (!is_float) v.value = Value::from_double(round_half_even(v.value.d));
  }

  // Physical range (when declared).
  if (v.kind == EncodeValue::Kind::kPhysical && options.check_physical_range && options.range != RangePolicy::kWrap &&
      sig.has_range()) {
    const double x = v.value.as_double();
    if (x < sig.minimum || x > sig.maximum) {
      if (options.range == RangePolicy::kError) return fail(EncodeStatus::kOutOfRange);
      v.value = Value::from_double(x < sig.minimum ? sig.minimum : sig.maximum);
    }
  }

  if (is_float) {
    double r = v.value.as_double();
    if (v.kind == EncodeValue::Kind::kPhysical && p.conversion == kFloatLinear) r = (r - p.offset) / p.factor;
    if (p.value_type == static_cast<std::uint8_t>(ValueType::kFloat32)) {
      const auto f = static_cast<float>(r);
      std::uint32_t b;
      std::memcpy(&b, &f, 4);
      raw_bits = b;
    } else {
      std::memcpy(&raw_bits, &r, 8);
    }
    return {};
  }

  // Integer signals: compute the raw value exactly where possible.
  Int128 raw = 0;
  bool have_raw = false;
  double raw_d = 0;
  if (v.kind == EncodeValue::Kind::kRaw) {
    if (v.value.kind == Value::Kind::kInt) {
      raw = v.value.i;
      have_raw = true;
    } else if (v.value.kind == Value::Kind::kUint) {
      raw = static_cast<Int128>(v.value.u);
      have_raw = true;
    } else {
      raw_d = round_half_even(v.value.d);
    }
  } else if (v.value.kind != Value::Kind::kDouble && (p.conversion == kIdentity || p.conversion == kIntLinear)) {
    const Int128 x = v.value.kind == Value::Kind::kInt ? Int128{v.value.i} : static_cast<Int128>(v.value.u);
    if (p.conversion == kIdentity) {
      raw = x;
    } else {
      if (p.int_factor == 0) return fail(EncodeStatus::kOutOfRange);
      raw = divide_half_even(x - p.int_offset, p.int_factor);
    }
    have_raw = true;
  } else {
    const double x = v.value.as_double();
    if (!std::isfinite(x)) return fail(EncodeStatus::kNotANumber);
    raw_d = p.conversion == kIdentity ? x : (x - p.offset) / p.factor;
    if (!std::isfinite(raw_d)) return fail(EncodeStatus::kOutOfRange);
    raw_d = round_half_even(raw_d);
  }
  if (!have_raw) {
    if (std::isnan(raw_d)) return fail(EncodeStatus::kNotANumber);
    constexpr double kLimit = 1.7e38;  // well inside Int128
    if (raw_d > kLimit) raw_d = kLimit;
    if (raw_d < -kLimit) raw_d = -kLimit;
    raw = static_cast<Int128>(raw_d);
  }
  const Int128 lo = p.is_signed ? -(Int128{1} << (p.length - 1)) : 0;
  const Int128 hi = p.is_signed ? (Int128{1} << (p.length - 1)) - 1 : (Int128{1} << p.length) - 1;
  if (raw < lo || raw > hi) {
    switch (options.range) {
      case RangePolicy::kError: return fail(EncodeStatus::kOutOfRange);
      case RangePolicy::kClamp: raw = raw < lo ? lo : hi; break;
      case RangePolicy::kWrap: break;  // low bits below
    }
  }
  raw_bits = raw_from_int128(raw) & p.mask;
  return {};
}

EncodeResult MessageCodec::encode(std::span<const EncodeValue> in, std::span<std::uint8_t> payload,
                                  const EncodeOptions& options) const noexcept {
  const std::uint32_t length = message_->length;
  const std::size_t n = plans_.size();
  if (!word_encode_ || payload.size() < length || in.size() < n) return encode_general(in, payload, options);
  // The common case, kept apart from encode_general so that it stays small: every
  // value takes the inline path and the frame is built in one register. The first value that
  // does not (out of range, missing, float, ...) hands the whole message to encode_general,
  // which starts again: nothing has been written yet.
  std::uint64_t word = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const SignalPlan& p = plans_[i];
    std::uint64_t raw;
    if (!fast_to_raw(p, in[i], options, raw)) return encode_general(in, payload, options);
    word = insert_into_word(i, word, raw);
  }
  store_word(payload, length, word);
  return {};
}

EncodeResult MessageCodec::encode_general(std::span<const EncodeValue> in, std::span<std::uint8_t> payload,
                                          const EncodeOptions& options) const noexcept {
  const std::uint32_t length = message_->length;
  if (payload.size() < length) return {EncodeStatus::kBufferTooSmall, -1};
  const EncodeValue unset{};
  const std::size_t n = plans_.size();
  // Raw bits of signal i: the inline common case, else the general path.
  const auto raw_of = [&](std::size_t i, const EncodeValue& v, std::uint64_t& raw) -> EncodeResult {
    if (fast_to_raw(plans_[i], v, options, raw)) return {};
    return general_to_raw(i, v, raw, options);
  };
  if (!multiplexed_ && single_word_) {
    std::uint64_t word = 0;  // the whole frame, in a register
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t raw = 0;
      const EncodeResult r = raw_of(i, i < in.size() ? in[i] : unset, raw);
      if (!r.ok()) return r;
      word = insert_into_word(i, word, raw);
    }
    store_word(payload, length, word);
    return {};
  }
  alignas(8) std::uint8_t buffer[kBufferSize] = {};
  if (!multiplexed_) {
    for (std::size_t i = 0; i < n; ++i) {
      const SignalPlan& p = plans_[i];
      if (p.end > length && p.end > kBufferSize - 8) continue;  // can never be encoded
      std::uint64_t raw = 0;
      const EncodeResult r = raw_of(i, i < in.size() ? in[i] : unset, raw);
      if (!r.ok()) return r;
      if (p.end <= kBufferSize - 8) insert(p, buffer, raw);
    }
  } else {
    for (const std::uint32_t i : order_) {
      const SignalPlan& p = plans_[i];
      const EncodeValue& v = i < in.size() ? in[i] : unset;
      bool active = true;
      if (p.multiplexer >= 0) {
        const SignalPlan& parent = plans_[static_cast<std::size_t>(p.multiplexer)];
        // The parent was encoded before (order_), unless it is itself inactive.
        if (parent.end > kBufferSize - 8) {
          active = false;
        } else {
          std::uint64_t bits = extract(parent, buffer);
          if (parent.is_signed) bits = static_cast<std::uint64_t>(sign_extend(bits, parent.length));
          active = in_ranges(p.mux_ranges, p.mux_count, bits);
        }
        // An inactive parent leaves its bits 0; only treat the child as active if the parent was.
        std::int32_t anc = p.multiplexer;
        while (active && anc >= 0) {
          const SignalPlan& a = plans_[static_cast<std::size_t>(anc)];
          if (a.multiplexer < 0) break;
          const SignalPlan& ap = plans_[static_cast<std::size_t>(a.multiplexer)];
          std::uint64_t bits = extract(ap, buffer);
          if (ap.is_signed) bits = static_cast<std::uint64_t>(sign_extend(bits, ap.length));
          active = in_ranges(a.mux_ranges, a.mux_count, bits);
          anc = a.multiplexer;
        }
      }
      if (!active) {
        if (v.kind != EncodeValue::Kind::kUnset) return {EncodeStatus::kInactiveSignal, static_cast<std::int32_t>(i)};
        continue;
      }
      std::uint64_t raw = 0;
      const EncodeResult r = raw_of(i, v, raw);
      if (!r.ok()) return r;
      if (p.end <= kBufferSize - 8) insert(p, buffer, raw);
    }
  }
  if (length) std::memcpy(payload.data(), buffer, length);
  return {};
}

EncodeResult MessageCodec::encode_signal(std::size_t index, const EncodeValue& value, std::span<std::uint8_t> payload,
                                         const EncodeOptions& options) const noexcept {
  if (index >= plans_.size()) return {EncodeStatus::kMissingSignal, static_cast<std::int32_t>(index)};
  const SignalPlan& p = plans_[index];
  if (p.end > payload.size()) return {EncodeStatus::kBufferTooSmall, static_cast<std::int32_t>(index)};
  std::uint64_t raw;
  if (!fast_to_raw(p, value, options, raw)) {
    const EncodeResult r = general_to_raw(index, value, raw, options);
    if (!r.ok()) return r;
  }
  if (payload.size() >= fast_length_) {  // every window lies inside the payload: in place
    insert(p, payload.data(), raw);
  } else {
    insert_into_short_payload(p, payload, raw);
  }
  return {};
}

Codec::Codec(const Database& db) {
  messages_.reserve(db.messages.size());
  for (const Message& m : db.messages) {
    MessageCodec mc;
    mc.message_ = &m;
    mc.multiplexed_ = false;
    const std::size_t n = m.signals.size();
    // Window limit: 8 bytes at least, and every signal that fits in 64 bytes.
    std::uint32_t fast = 8;
    for (const Signal& s : m.signals) {
      const std::uint32_t last = s.last_byte();
      if (last < 64) fast = std::max(fast, last + 1);
    }
    mc.fast_length_ = fast;
    mc.plans_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Signal& s = m.signals[i];
      SignalPlan& p = mc.plans_[i];
      p.length = static_cast<std::uint8_t>(s.length);
      p.mask = s.length >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << s.length) - 1;
      p.big_endian = s.byte_order == ByteOrder::kBigEndian;
      p.is_signed = s.is_signed;
      p.is_multiplexer = s.is_multiplexer;
      p.value_type = static_cast<std::uint8_t>(s.value_type);
      p.factor = s.factor;
      p.offset = s.offset;
      p.multiplexer = s.multiplexer;
      p.mux_ranges = s.multiplexer_values.data();
      p.mux_count = static_cast<std::uint32_t>(s.multiplexer_values.size());
      if (s.multiplexer >= 0) mc.multiplexed_ = true;
      const bool identity = s.factor == 1.0 && s.offset == 0.0;
      if (s.is_float()) {
        p.conversion = identity ? kFloatIdentity : kFloatLinear;
      } else if (identity) {
        p.conversion = kIdentity;
      } else if (s.integral_scaling()) {
        p.conversion = kIntLinear;
        p.int_factor = static_cast<std::int64_t>(s.factor);
        p.int_offset = static_cast<std::int64_t>(s.offset);
      } else {
        p.conversion = kDoubleLinear;
      }
      // Byte window.
      std::uint32_t byte0;
      std::uint32_t off;
      if (!p.big_endian) {
        byte0 = s.start_bit / 8;
        off = s.start_bit % 8;
      } else {
        const std::uint32_t msb = (s.start_bit / 8) * 8 + 7 - s.start_bit % 8;
        byte0 = msb / 8;
        off = msb % 8;
      }
      const std::uint32_t last = s.last_byte();
      p.end = last + 1;
      if (last >= 64) {
        p.end = 0xFFFFFFFFu;  // never inside a payload
        p.window = 0;
        continue;
      }
      p.wide = off + s.length > 64;
      if (p.wide) {
        p.window = byte0;
        p.shift = static_cast<std::uint8_t>(off);
      } else {
        p.window = std::min(byte0, fast - 8);
        p.shift = static_cast<std::uint8_t>((byte0 - p.window) * 8 + off);
        p.rshift = static_cast<std::uint8_t>(p.big_endian ? 64u - p.shift - s.length : p.shift);
      }
      p.raw_kind = static_cast<std::uint8_t>(s.is_signed ? Value::Kind::kInt : Value::Kind::kUint);
      p.sext = static_cast<std::uint8_t>(s.is_signed ? 64u - s.length : 0u);
      p.sign_bit = s.is_signed && s.length > 0 ? std::uint64_t{1} << (s.length - 1) : 0;
      if (!p.wide && std::endian::native == std::endian::little) {
        if (p.conversion == kIdentity) p.fast = 1;
        else if (p.conversion == kDoubleLinear && (s.is_signed || s.length < 64)) p.fast = 2;
      }
      p.double_read = double_read_kind(p, s);
      p.has_range = s.has_range();
      p.phys_min = s.minimum;
      p.phys_max = s.maximum;
      if (!s.is_float() && s.length <= 53) {
        p.fast_raw_encode = true;
        // A signal that does not scale takes the general path, which refuses physical values.
        p.fast_encode = (p.conversion == kIdentity || p.conversion == kDoubleLinear) && scales(s);
        p.raw_min = s.is_signed ? -std::ldexp(1.0, static_cast<int>(s.length) - 1) : 0.0;
        p.raw_max = s.is_signed ? std::ldexp(1.0, static_cast<int>(s.length) - 1) - 1 : std::ldexp(1.0, static_cast<int>(s.length)) - 1;
      }
    }
    mc.all_end_ = 0;
    mc.all_fast_ = true;
    for (const SignalPlan& p : mc.plans_) {
      mc.all_end_ = std::max(mc.all_end_, p.end);
      mc.all_fast_ = mc.all_fast_ && p.fast != 0;
    }
    // fast_length_ 8 puts every window at byte 0 and leaves no wide signal.
    mc.single_word_ = fast == 8 && mc.all_end_ <= 8 && m.length <= 8;
    mc.word_decode_ = mc.single_word_ && mc.all_fast_ && !mc.multiplexed_;
    mc.word_encode_ = mc.single_word_ && !mc.multiplexed_ &&
                      std::all_of(mc.plans_.begin(), mc.plans_.end(), [](const SignalPlan& p) { return p.fast_raw_encode; });
    // Evaluation order: by depth in the multiplexer tree.
    std::vector<std::uint32_t> depth(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      std::int32_t q = m.signals[i].multiplexer;
      std::uint32_t d = 0;
      while (q >= 0 && d <= n) {
        ++d;
        q = m.signals[static_cast<std::size_t>(q)].multiplexer;
      }
      depth[i] = d;
    }
    mc.order_.resize(n);
    for (std::size_t i = 0; i < n; ++i) mc.order_[i] = static_cast<std::uint32_t>(i);
    std::stable_sort(mc.order_.begin(), mc.order_.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return depth[a] < depth[b]; });
    // Per multiplexor: the values that select at least one signal.
    for (std::size_t i = 0; i < n; ++i) {
      if (!m.signals[i].is_multiplexer) continue;
      SignalPlan& p = mc.plans_[i];
      p.selects_first = static_cast<std::uint32_t>(mc.selector_ranges_.size());
      for (const Signal& child : m.signals)
        if (child.multiplexer == static_cast<std::int32_t>(i))
          mc.selector_ranges_.insert(mc.selector_ranges_.end(), child.multiplexer_values.begin(),
                                     child.multiplexer_values.end());
      // A value named by a choice is known even when it selects no signal.
      for (const Choice& c : m.signals[i].choices) {
        const auto v = static_cast<std::uint64_t>(c.value);
        mc.selector_ranges_.push_back({v, v});
      }
      p.selects_count = static_cast<std::uint32_t>(mc.selector_ranges_.size()) - p.selects_first;
    }
    messages_.push_back(std::move(mc));
  }

  // Lookup tables.
  standard_.assign(2048, -1);
  std::size_t extended_count = 0;
  for (const auto& mc : messages_) extended_count += mc.message().extended ? 1 : 0;
  std::uint32_t capacity = 16;
  while (capacity < extended_count * 2) capacity *= 2;
  extended_keys_.assign(capacity, 0);
  extended_index_.assign(capacity, -1);
  extended_mask_ = capacity - 1;
  for (std::size_t i = 0; i < messages_.size(); ++i) {
    const Message& m = messages_[i].message();
    if (!m.extended) {
      if (m.id < 2048 && standard_[m.id] < 0) standard_[m.id] = static_cast<std::int32_t>(i);
      continue;
    }
    const std::uint32_t key = m.id + 1;
    std::uint32_t slot = (key * 2654435761u) & extended_mask_;
    while (extended_keys_[slot] != 0 && extended_keys_[slot] != key) slot = (slot + 1) & extended_mask_;
    if (extended_keys_[slot] == 0) {
      extended_keys_[slot] = key;
      extended_index_[slot] = static_cast<std::int32_t>(i);
    }
  }
}

const MessageCodec* Codec::find(std::uint32_t id, bool extended) const noexcept {
  if (!extended) {
    if (id >= standard_.size()) return nullptr;
    const std::int32_t i = standard_[id];
    return i < 0 ? nullptr : &messages_[static_cast<std::size_t>(i)];
  }
  if (extended_keys_.empty() || id > 0x1FFFFFFFu) return nullptr;
  const std::uint32_t key = id + 1;
  std::uint32_t slot = (key * 2654435761u) & extended_mask_;
  while (true) {
    const std::uint32_t k = extended_keys_[slot];
    if (k == key) return &messages_[static_cast<std::size_t>(extended_index_[slot])];
    if (k == 0) return nullptr;
    slot = (slot + 1) & extended_mask_;
  }
}

const MessageCodec* Codec::find(std::string_view name) const noexcept {
  for (const auto& mc : messages_)
    if (mc.message().name == name) return &mc;
  return nullptr;
}

}  // namespace anglegw::dbc
