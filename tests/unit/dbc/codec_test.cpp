// Compiled codec: a randomised differential test against a bit-by-bit reference decoder, and
// the behaviours of decode (short frames, multiplexing) and encode (rounding, range policy).

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <random>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"

namespace {

using namespace anglegw::dbc;

// ---- reference: one bit at a time -------------------------------------------------------
bool get_bit(const std::vector<std::uint8_t>& d, std::uint32_t b) { return (d[b / 8] >> (b % 8)) & 1; }
void set_bit(std::vector<std::uint8_t>& d, std::uint32_t b, bool v) {
  if (v) d[b / 8] = static_cast<std::uint8_t>(d[b / 8] | (1u << (b % 8)));
  else d[b / 8] = static_cast<std::uint8_t>(d[b / 8] & ~(1u << (b % 8)));
}
// DBC bit numbers of a signal, from its most significant bit to its least.
std::vector<std::uint32_t> bits_msb_first(const Signal& s) {
  std::vector<std::uint32_t> out;
  if (s.byte_order == ByteOrder::kLittleEndian) {
    for (std::uint32_t k = s.length; k-- > 0;) out.push_back(s.start_bit + k);
  } else {
    std::uint32_t cur = s.start_bit;
    for (std::uint32_t k = 0; k < s.length; ++k) {
      out.push_back(cur);
      cur = cur % 8 == 0 ? cur + 15 : cur - 1;
    }
  }
  return out;
}
std::uint64_t reference_raw(const Signal& s, const std::vector<std::uint8_t>& d) {
  std::uint64_t v = 0;
  for (auto b : bits_msb_first(s)) v = (v << 1) | (get_bit(d, b) ? 1u : 0u);
  return v;
}
void reference_put(const Signal& s, std::vector<std::uint8_t>& d, std::uint64_t raw) {
  const auto bits = bits_msb_first(s);
  for (std::size_t k = 0; k < bits.size(); ++k) set_bit(d, bits[k], (raw >> (bits.size() - 1 - k)) & 1);
}
Value reference_physical(const Signal& s, std::uint64_t bits, Value& raw_out) {
  if (s.value_type == ValueType::kFloat32) {
    float f;
    auto b = static_cast<std::uint32_t>(bits);
    std::memcpy(&f, &b, 4);
    raw_out = Value::from_double(f);
  } else if (s.value_type == ValueType::kFloat64) {
    raw_out = Value::from_double(std::bit_cast<double>(bits));
  } else if (s.is_signed) {
    std::int64_t v = static_cast<std::int64_t>(bits);
    if (s.length < 64 && ((bits >> (s.length - 1)) & 1)) v = static_cast<std::int64_t>(bits | (~std::uint64_t{0} << s.length));
    raw_out = Value::from_int(v);
  } else {
    raw_out = Value::from_uint(bits);
  }
  if (s.factor == 1 && s.offset == 0) return raw_out;
  if (s.is_float() || !s.integral_scaling())
    return Value::from_double(raw_out.as_double() * s.factor + s.offset);
  __extension__ using I128 = __int128;
  const I128 r = raw_out.kind == Value::Kind::kInt ? I128{raw_out.i} : static_cast<I128>(raw_out.u);
  const I128 p = r * static_cast<std::int64_t>(s.factor) + static_cast<std::int64_t>(s.offset);
  if (p >= INT64_MIN && p <= INT64_MAX) return Value::from_int(static_cast<std::int64_t>(p));
  if (p > 0 && p <= static_cast<I128>(UINT64_MAX)) return Value::from_uint(static_cast<std::uint64_t>(p));
  return Value::from_double(static_cast<double>(p));
}
bool same(const Value& a, const Value& b) {
  if (a.kind != b.kind) return false;
  if (a.kind == Value::Kind::kDouble)
    return (std::isnan(a.d) && std::isnan(b.d)) || std::bit_cast<std::uint64_t>(a.d) == std::bit_cast<std::uint64_t>(b.d);
  return a.u == b.u;
}

// A random signal that fits in `length` bytes.
Signal random_signal(std::mt19937_64& rng, std::uint32_t length, int index) {
  Signal s;
  s.name = "S" + std::to_string(index);
  const int kind = static_cast<int>(rng() % 10);
  s.byte_order = rng() % 2 ? ByteOrder::kBigEndian : ByteOrder::kLittleEndian;
  if (kind == 0 && length >= 4) {
    s.value_type = ValueType::kFloat32;
    s.length = 32;
  } else if (kind == 1 && length >= 8) {
    s.value_type = ValueType::kFloat64;
    s.length = 64;
  } else {
    const std::uint32_t max_len = std::min<std::uint32_t>(64, length * 8);
    const int pick = static_cast<int>(rng() % 4);
    s.length = pick == 0 ? max_len : pick == 1 ? 1 + static_cast<std::uint32_t>(rng() % std::min<std::uint32_t>(8, max_len))
                                                  : 1 + static_cast<std::uint32_t>(rng() % max_len);
    s.is_signed = rng() % 2;
  }
  const std::uint32_t p = static_cast<std::uint32_t>(rng() % (length * 8 - s.length + 1));  // first bit, linear
  if (s.byte_order == ByteOrder::kLittleEndian) s.start_bit = p;  // LSB
  else s.start_bit = (p / 8) * 8 + 7 - p % 8;                       // MSB, sawtooth
  switch (rng() % 4) {
    case 0: break;  // identity
    case 1: s.factor = static_cast<double>(static_cast<int>(rng() % 7) - 3); s.offset = static_cast<double>(static_cast<int>(rng() % 201) - 100);
            if (s.factor == 0) s.factor = 2;
            break;
    case 2: s.factor = 0.1; s.offset = -40.5; break;
    default: s.factor = std::ldexp(static_cast<double>(rng() % 1000) + 1, -static_cast<int>(rng() % 12)) / 3.0; s.offset = 1e-3 * static_cast<double>(rng() % 1000); break;
  }
  return s;
}

TEST(DbcCodec, RandomisedDifferentialAgainstBitByBitReference) {
  constexpr std::uint64_t kSeed = 0x5EED2026DBCull;
  std::printf("DbcCodec differential test seed: 0x%llx\n", static_cast<unsigned long long>(kSeed));
  std::mt19937_64 rng(kSeed);
  const std::uint32_t lengths[] = {1, 2, 3, 4, 5, 6, 7, 8, 8, 8, 12, 16, 20, 24, 32, 48, 64};
  std::size_t frames = 0, checked = 0, encodes = 0;
  for (int layout = 0; layout < 1500; ++layout) {
    Database db;
    Message m;
    m.name = "M";
    m.id = 0x100;
    m.length = lengths[rng() % std::size(lengths)];
    const int count = 1 + static_cast<int>(rng() % 12);
    for (int i = 0; i < count; ++i) m.signals.push_back(random_signal(rng, m.length, i));
    db.messages.push_back(m);
    Codec codec(db);
    const MessageCodec* mc = codec.find(0x100, false);
    ASSERT_NE(mc, nullptr);
    const Message& msg = mc->message();
    std::vector<DecodedSignal> out(msg.signals.size());
    for (int f = 0; f < 8; ++f, ++frames) {
      std::vector<std::uint8_t> data(msg.length);
      for (auto& b : data) b = static_cast<std::uint8_t>(rng());
      // Every fourth frame is short (or long).
      std::size_t size = msg.length;
      if (f % 4 == 3) size = static_cast<std::size_t>(rng() % (msg.length + 1));
      std::vector<std::uint8_t> payload(data.begin(), data.begin() + static_cast<std::ptrdiff_t>(size));
      const DecodeResult r = mc->decode(payload, out);
      EXPECT_EQ((r.flags & kDecodeShortFrame) != 0, size < msg.length);
      for (std::size_t i = 0; i < msg.signals.size(); ++i) {
        const Signal& s = msg.signals[i];
        const bool fits = s.last_byte() < size;
        ASSERT_EQ(out[i].present, fits) << "layout " << layout << " signal " << i;
        if (!fits) continue;
        Value raw;
        const Value phys = reference_physical(s, reference_raw(s, data), raw);
        ASSERT_TRUE(same(raw, out[i].raw)) << "layout " << layout << " signal " << i << " start " << s.start_bit
                                           << " len " << s.length << " order " << int(s.byte_order);
        ASSERT_TRUE(same(phys, out[i].physical)) << "layout " << layout << " signal " << i;
        ASSERT_TRUE(same(mc->decode_signal(payload, i).physical, phys));
        // The frame path's one-signal read: the same double, inline or not.
        double value = -1.0;
        ASSERT_TRUE(mc->read_double(i, payload, value)) << "layout " << layout << " signal " << i;
        ASSERT_TRUE(same(Value::from_double(value), Value::from_double(phys.as_double())))
            << "layout " << layout << " signal " << i << ": read_double " << value << ", decode " << phys.as_double();
        ++checked;
      }
      for (std::size_t i = 0; i < msg.signals.size(); ++i) {
        if (msg.signals[i].last_byte() < size) continue;
        double untouched = 7.0;
        ASSERT_FALSE(mc->read_double(i, payload, untouched)) << "layout " << layout << " signal " << i;
        ASSERT_EQ(untouched, 7.0);
      }
    }
    // Encode raw values one signal at a time (signals may overlap) and check with the reference.
    std::vector<std::uint8_t> payload(msg.length, 0);
    std::vector<std::uint8_t> expected(msg.length, 0);
    std::vector<std::uint8_t> by_insert(msg.length, 0);  // insert_raw() of to_raw()'s bits
    std::uint64_t word = 0;                               // insert_into_word(), single-word messages
    const bool word_built = mc->single_word() && msg.length == 8;
    for (std::size_t i = 0; i < msg.signals.size(); ++i) {
      const Signal& s = msg.signals[i];
      const std::uint64_t mask = s.length == 64 ? ~0ull : (1ull << s.length) - 1;
      const std::uint64_t bits = rng() & mask;
      EncodeValue v;
      if (s.value_type == ValueType::kFloat32) {
        float x;
        auto b32 = static_cast<std::uint32_t>(bits);
        std::memcpy(&x, &b32, 4);
        if (std::isnan(x)) continue;  // NaN payload bits need not survive float conversions
        v = EncodeValue::raw(Value::from_double(x));
      } else if (s.value_type == ValueType::kFloat64) {
        v = EncodeValue::raw(Value::from_double(std::bit_cast<double>(bits)));
      } else if (s.is_signed) {
        std::int64_t x = static_cast<std::int64_t>(bits);
        if (s.length < 64 && ((bits >> (s.length - 1)) & 1)) x = static_cast<std::int64_t>(bits | ~mask);
        v = EncodeValue::raw(Value::from_int(x));
      } else {
        v = EncodeValue::raw(Value::from_uint(bits));
      }
      ASSERT_TRUE(mc->encode_signal(i, v, payload).ok());
      reference_put(s, expected, bits);
      ASSERT_EQ(payload, expected) << "layout " << layout << " signal " << i;
      std::uint64_t raw_bits = 0;
      ASSERT_TRUE(mc->to_raw(i, v, raw_bits).ok());
      ASSERT_TRUE(mc->insert_raw(i, raw_bits, by_insert));
      ASSERT_EQ(by_insert, expected) << "layout " << layout << " signal " << i << ": insert_raw";
      if (word_built) {
        word = mc->insert_into_word(i, word, raw_bits);
        std::vector<std::uint8_t> from_word(8);
        for (std::size_t k = 0; k < 8; ++k) from_word[k] = static_cast<std::uint8_t>(word >> (8 * k));
        ASSERT_EQ(from_word, expected) << "layout " << layout << " signal " << i << ": insert_into_word";
      }
      ++encodes;
    }
  }
  std::printf("DbcCodec differential: %zu frames, %zu signal values, %zu encodes\n", frames, checked, encodes);
  EXPECT_GE(frames, 10000u);
}

Database parse(std::string_view text) {
  auto db = parse_string(text);
  EXPECT_TRUE(db.has_value()) << (db ? "" : db.error().to_string());
  return db ? std::move(db).value() : Database{};
}

constexpr std::string_view kSteering = R"(VERSION ""
BO_ 37 STEER: 8 EPS
 SG_ ANGLE : 7|16@0- (0.1,0) [-3276.8|3276.7] "deg" GW
 SG_ RATE : 23|12@0+ (1,0) [0|4095] "deg/s" GW
 SG_ STATUS : 27|4@0+ (1,0) [0|15] "" GW
 SG_ TORQUE : 32|10@1- (0.01,0) [-5|5] "Nm" GW
 SG_ FLAG_A : 42|1@1+ (1,0) [0|1] "" GW
 SG_ FLAG_B : 43|1@1+ (1,0) [0|1] "" GW
 SG_ COUNTER : 44|4@1+ (1,0) [0|15] "" GW
 SG_ CHECKSUM : 56|8@1+ (1,0) [0|255] "" GW
VAL_ 37 STATUS 0 "OK" 1 "DEGRADED" 15 "FAULT";
)";

TEST(DbcCodec, EncodeDecodeRoundTripAndRounding) {
  const Database db = parse(kSteering);
  const Codec codec(db);
  const MessageCodec* mc = codec.find(37, false);
  ASSERT_NE(mc, nullptr);
  EXPECT_EQ(codec.find(37, true), nullptr);
  EXPECT_EQ(codec.find("STEER"), mc);
  std::vector<EncodeValue> in(mc->signal_count());
  in[0] = EncodeValue::physical(-123.45);
  in[1] = EncodeValue::physical(Value::from_int(300));
  in[2] = EncodeValue::raw(Value::from_int(*db.messages[0].signals[2].choice_value("FAULT")));
  in[3] = EncodeValue::physical(0.125);  // 12.5 raw: half to even -> 12
  in[4] = EncodeValue::physical(1.0);
  in[5] = EncodeValue::physical(0.0);
  in[6] = EncodeValue::physical(Value::from_int(9));
  in[7] = EncodeValue::physical(Value::from_uint(0xA5));
  std::array<std::uint8_t, 8> payload{};
  ASSERT_TRUE(mc->encode(in, payload).ok());
  std::array<DecodedSignal, 8> out{};
  const DecodeResult r = mc->decode(payload, out);
  EXPECT_TRUE(r.complete());
  EXPECT_EQ(r.present, 8);
  EXPECT_EQ(out[0].raw.i, static_cast<std::int64_t>(std::nearbyint(-123.45 / 0.1)));
  EXPECT_EQ(out[1].physical.i, 300);
  EXPECT_EQ(out[2].raw.u, 15u);
  EXPECT_EQ(*db.messages[0].signals[2].choice_name(static_cast<std::int64_t>(out[2].raw.u)), "FAULT");
  EXPECT_EQ(out[3].raw.i, 12);
  EXPECT_EQ(out[6].physical.u, 9u);
  EXPECT_EQ(out[7].physical.u, 0xA5u);
  // Exact halves round to even.
  std::uint64_t raw = 0;
  ASSERT_TRUE(mc->to_raw(1, EncodeValue::physical(2.5), raw).ok());
  EXPECT_EQ(raw, 2u);
  ASSERT_TRUE(mc->to_raw(1, EncodeValue::physical(3.5), raw).ok());
  EXPECT_EQ(raw, 4u);
}

TEST(DbcCodec, OutOfRangePolicy) {
  const Database db = parse(kSteering);
  const Codec codec(db);
  const MessageCodec* mc = codec.find(37, false);
  std::uint64_t raw = 0;
  // COUNTER: 4 bits, [0|15].
  EXPECT_EQ(mc->to_raw(6, EncodeValue::physical(16.0), raw).status, EncodeStatus::kOutOfRange);
  EXPECT_TRUE(mc->to_raw(6, EncodeValue::physical(16.0), raw, {.range = RangePolicy::kClamp}).ok());
  EXPECT_EQ(raw, 15u);
  EXPECT_TRUE(mc->to_raw(6, EncodeValue::physical(17.0), raw, {.range = RangePolicy::kWrap}).ok());
  EXPECT_EQ(raw, 1u);
  EXPECT_TRUE(mc->to_raw(0, EncodeValue::physical(-5000.0), raw, {.range = RangePolicy::kClamp}).ok());
  EXPECT_EQ(raw, static_cast<std::uint64_t>(static_cast<std::uint16_t>(-32768)));
  EXPECT_EQ(mc->to_raw(0, EncodeValue::physical(std::nan("")), raw).status, EncodeStatus::kNotANumber);
  // Physical range declared [-5|5] on TORQUE: 5.05 is out even though the raw fits.
  EXPECT_EQ(mc->to_raw(3, EncodeValue::physical(5.05), raw).status, EncodeStatus::kOutOfRange);
  EXPECT_TRUE(mc->to_raw(3, EncodeValue::physical(5.05), raw, {.check_physical_range = false}).ok());
  EXPECT_EQ(raw, 505u);
  EXPECT_TRUE(mc->to_raw(3, EncodeValue::physical(7.0), raw, {.range = RangePolicy::kClamp}).ok());
  EXPECT_EQ(raw, 500u);
  // Missing signal.
  std::vector<EncodeValue> in(mc->signal_count());
  std::array<std::uint8_t, 8> payload{};
  EXPECT_EQ(mc->encode(in, payload).status, EncodeStatus::kMissingSignal);
  EXPECT_TRUE(mc->encode(in, payload, {.missing = MissingPolicy::kStartValue}).ok());
  std::array<std::uint8_t, 4> small{};
  EXPECT_EQ(mc->encode(in, small, {.missing = MissingPolicy::kStartValue}).status, EncodeStatus::kBufferTooSmall);
}

TEST(DbcCodec, ShortFrameDecodesOnlyContainedSignals) {
  const Database db = parse(kSteering);
  const Codec codec(db);
  const MessageCodec* mc = codec.find(37, false);
  const std::array<std::uint8_t, 3> payload{0x12, 0x34, 0x56};
  std::array<DecodedSignal, 8> out{};
  const DecodeResult r = mc->decode(payload, out);
  EXPECT_FALSE(r.complete());
  EXPECT_TRUE(r.flags & kDecodeShortFrame);
  EXPECT_TRUE(out[0].present);  // bytes 0-1
  EXPECT_EQ(out[0].raw.i, 0x1234);
  EXPECT_FALSE(out[1].present);  // RATE needs bytes 2-3
  EXPECT_FALSE(out[7].present);
  EXPECT_EQ(r.present, 1);
  const std::array<std::uint8_t, 0> none{};
  EXPECT_EQ(mc->decode(none, out).present, 0);
}

constexpr std::string_view kMux = R"(
BO_ 2147483905 MUXED: 8 Vector__XXX
 SG_ MUX_A M : 0|8@1+ (1,0) [0|0] "" Vector__XXX
 SG_ A0 m0 : 8|16@1+ (1,0) [0|0] "" Vector__XXX
 SG_ A1_MUX_B m1M : 8|8@1+ (1,0) [0|0] "" Vector__XXX
 SG_ B0 m0 : 16|8@1+ (1,0) [0|0] "" Vector__XXX
 SG_ B1 m1 : 16|8@1- (1,0) [0|0] "" Vector__XXX
 SG_ ALWAYS : 56|8@1+ (2,1) [0|0] "" Vector__XXX
 SG_ MULTI m2 : 24|8@1+ (1,0) [0|0] "" Vector__XXX
SG_MUL_VAL_ 2147483905 B0 A1_MUX_B 0-0;
SG_MUL_VAL_ 2147483905 B1 A1_MUX_B 1-1, 5-7;
SG_MUL_VAL_ 2147483905 MULTI MUX_A 2-3, 9-9;
)";

TEST(DbcCodec, CascadedMultiplexing) {
  const Database db = parse(kMux);
  ASSERT_EQ(db.messages.size(), 1u);
  const Message& m = db.messages[0];
  EXPECT_TRUE(m.extended);
  EXPECT_EQ(m.id, 0x101u);
  EXPECT_EQ(m.signals[m.find_signal("B1")].multiplexer, m.find_signal("A1_MUX_B"));
  const Codec codec(db);
  const MessageCodec* mc = codec.find(0x101, true);
  ASSERT_NE(mc, nullptr);
  std::array<DecodedSignal, 7> out{};
  auto present = [&](std::array<std::uint8_t, 8> data) {
    const DecodeResult r = mc->decode(data, out);
    std::string s;
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out[i].present) s += m.signals[i].name + " ";
    if (r.flags & kDecodeUnknownMultiplexer) s += "(unknown mux)";
    return s;
  };
  EXPECT_EQ(present({0, 1, 2, 3, 4, 5, 6, 7}), "MUX_A A0 ALWAYS ");
  EXPECT_EQ(present({1, 6, 0xFE, 3, 4, 5, 6, 7}), "MUX_A A1_MUX_B B1 ALWAYS ");
  EXPECT_EQ(out[4].raw.i, -2);
  EXPECT_EQ(out[5].physical.i, 15);
  EXPECT_EQ(present({1, 0, 0xFE, 3, 4, 5, 6, 7}), "MUX_A A1_MUX_B B0 ALWAYS ");
  EXPECT_EQ(present({1, 2, 0xFE, 3, 4, 5, 6, 7}), "MUX_A A1_MUX_B ALWAYS (unknown mux)");
  EXPECT_EQ(present({9, 2, 0xFE, 3, 4, 5, 6, 7}), "MUX_A ALWAYS MULTI ");
  EXPECT_EQ(present({4, 2, 0xFE, 3, 4, 5, 6, 7}), "MUX_A ALWAYS (unknown mux)");

  // Encode: the selected branch only.
  std::vector<EncodeValue> in(mc->signal_count());
  in[0] = EncodeValue::physical(Value::from_int(1));
  in[2] = EncodeValue::physical(Value::from_int(6));
  in[4] = EncodeValue::physical(Value::from_int(-3));
  in[5] = EncodeValue::physical(Value::from_int(21));
  std::array<std::uint8_t, 8> payload{};
  ASSERT_TRUE(mc->encode(in, payload).ok());
  EXPECT_EQ(payload, (std::array<std::uint8_t, 8>{1, 6, 0xFD, 0, 0, 0, 0, 10}));
  in[3] = EncodeValue::physical(Value::from_int(1));  // B0 is in branch A1_MUX_B = 0
  const EncodeResult r = mc->encode(in, payload);
  EXPECT_EQ(r.status, EncodeStatus::kInactiveSignal);
  EXPECT_EQ(r.signal, 3);
  in[3] = {};
  in[6] = EncodeValue::physical(Value::from_int(1));  // MULTI needs MUX_A 2, 3 or 9
  EXPECT_EQ(mc->encode(in, payload).status, EncodeStatus::kInactiveSignal);
}

TEST(DbcCodec, SixtyFourBitValuesStayExact) {
  const Database db = parse(R"(
BO_ 1 BIG: 16 Vector__XXX
 SG_ U64 : 0|64@1+ (1,0) [0|0] "" Vector__XXX
 SG_ S64 : 71|64@0- (1,0) [0|0] "" Vector__XXX
 SG_ SCALED : 64|8@1+ (1,-100) [0|0] "" Vector__XXX
)");
  // U64 at bits 0-63 (Intel), S64 Motorola from byte 8 bit 7 (bytes 8-15); SCALED overlaps S64 on purpose.
  const Codec codec(db);
  const MessageCodec* mc = codec.find(1, false);
  std::array<std::uint8_t, 16> data{};
  for (int i = 0; i < 8; ++i) data[static_cast<std::size_t>(i)] = 0xFF;
  data[8] = 0x80;
  data[15] = 0x01;
  std::array<DecodedSignal, 3> out{};
  mc->decode(data, out);
  EXPECT_EQ(out[0].physical.kind, Value::Kind::kUint);
  EXPECT_EQ(out[0].physical.u, 0xFFFFFFFFFFFFFFFFull);
  EXPECT_EQ(out[1].physical.kind, Value::Kind::kInt);
  EXPECT_EQ(out[1].physical.i, static_cast<std::int64_t>(0x8000000000000001ull));
  EXPECT_EQ(out[2].physical.i, 128 - 100);
}

TEST(DbcCodec, UnalignedSixtyFourBitSignalsSpanNineBytes) {
  const Database db = parse(R"(
BO_ 2 WIDE: 9 Vector__XXX
 SG_ LE : 3|64@1+ (1,0) [0|0] "" Vector__XXX
BO_ 3 WIDEBE: 9 Vector__XXX
 SG_ BE : 4|64@0+ (1,0) [0|0] "" Vector__XXX
)");
  const Codec codec(db);
  for (std::uint32_t id : {2u, 3u}) {
    const MessageCodec* mc = codec.find(id, false);
    ASSERT_NE(mc, nullptr);
    EXPECT_TRUE(mc->plans()[0].wide);
    std::array<std::uint8_t, 9> payload{};
    const std::uint64_t v = 0x8123456789ABCDEFull;
    ASSERT_TRUE(mc->encode(std::array{EncodeValue::raw(Value::from_uint(v))}, payload).ok());
    std::array<DecodedSignal, 1> out{};
    mc->decode(payload, out);
    EXPECT_EQ(out[0].raw.u, v) << id;
  }
}

}  // namespace
