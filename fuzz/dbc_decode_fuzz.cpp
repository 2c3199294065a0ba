// libFuzzer target: the compiled codec on arbitrary payloads for a fixed set of layouts
// (Intel/Motorola, signed, 1-64 bits, 9-byte spans, floats, cascaded multiplexing, FD).
// Invariants: decode never reads past the payload (exact-size heap copy under ASan); for a full
// frame, encoding the decoded raw values and decoding again gives the same raw values.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"

namespace {

constexpr const char* kDbc = R"(VERSION ""
BO_ 37 STEER: 8 EPS
 SG_ ANGLE : 7|16@0- (0.1,0) [-3276.8|3276.7] "deg" GW
 SG_ RATE : 23|12@0+ (0.5,0) [0|2047.5] "deg/s" GW
 SG_ STATUS : 27|4@0+ (1,0) [0|15] "" GW
 SG_ TORQUE : 32|10@1- (0.01,0) [-5.12|5.11] "Nm" GW
 SG_ FLAG_A : 42|1@1+ (1,0) [0|1] "" GW
 SG_ FLAG_B : 43|1@1+ (1,0) [0|1] "" GW
 SG_ COUNTER : 44|4@1+ (1,0) [0|15] "" GW
 SG_ CHECKSUM : 56|8@1+ (1,0) [0|255] "" GW
BO_ 2 WIDE: 9 X
 SG_ LE : 3|64@1+ (1,0) [0|0] "" X
BO_ 5 WIDEBE: 9 X
 SG_ BE : 4|64@0- (3,-7) [0|0] "" X
BO_ 3 FLOATS: 12 X
 SG_ F : 0|32@1- (1,0) [0|0] "" X
 SG_ D : 39|64@0- (0.5,1) [0|0] "" X
BO_ 2147483905 MUXED: 8 X
 SG_ MUX_A M : 0|8@1+ (1,0) [0|0] "" X
 SG_ A0 m0 : 8|16@1+ (1,0) [0|0] "" X
 SG_ A1_MUX_B m1M : 8|8@1+ (1,0) [0|0] "" X
 SG_ B0 m0 : 16|8@1+ (1,0) [0|0] "" X
 SG_ B1 m1 : 16|8@1- (1,0) [0|0] "" X
 SG_ MULTI m2 : 31|32@0- (0.001,5) [0|0] "" X
BO_ 100 FD: 64 X
 SG_ FIRST : 0|1@1+ (1,0) [0|0] "" X
 SG_ LAST : 511|1@1+ (1,0) [0|0] "" X
 SG_ MID : 250|61@1- (1,0) [0|0] "" X
 SG_ MIDBE : 400|33@0+ (1,0) [0|0] "" X
BO_ 4 SHORT: 3 X
 SG_ X : 0|24@1+ (1,0) [0|0] "" X
SIG_VALTYPE_ 3 F : 1;
SIG_VALTYPE_ 3 D : 2;
SG_MUL_VAL_ 2147483905 B0 A1_MUX_B 0-0;
SG_MUL_VAL_ 2147483905 B1 A1_MUX_B 1-1, 5-7;
SG_MUL_VAL_ 2147483905 MULTI MUX_A 2-3;
)";

struct Fixture {
  anglegw::dbc::Database db;
  std::unique_ptr<anglegw::dbc::Codec> codec;
  Fixture() {
    auto r = anglegw::dbc::parse_string(kDbc);
    if (!r) std::abort();
    db = std::move(r).value();
    codec = std::make_unique<anglegw::dbc::Codec>(db);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace anglegw::dbc;
  static const Fixture fixture;
  if (size < 1) return 0;
  const auto messages = fixture.codec->messages();
  const MessageCodec& mc = messages[data[0] % messages.size()];
  const std::size_t len = std::min<std::size_t>(size - 1, 64);
  // Exact-size heap copy: any read past the payload is an ASan report.
  std::unique_ptr<std::uint8_t[]> payload(new std::uint8_t[len ? len : 1]);
  if (len) std::memcpy(payload.get(), data + 1, len);
  std::vector<DecodedSignal> out(mc.signal_count());
  const DecodeResult r = mc.decode({payload.get(), len}, out);
  if (len < mc.length() && !(r.flags & kDecodeShortFrame)) std::abort();
  if (len < mc.length() || (r.flags & kDecodeUnknownMultiplexer)) return 0;
  // Round trip of raw values through encode.
  std::vector<EncodeValue> in(mc.signal_count());
  for (std::size_t i = 0; i < in.size(); ++i)
    if (out[i].present) in[i] = EncodeValue::raw(out[i].raw);
  std::vector<std::uint8_t> frame(mc.length());
  const EncodeResult e = mc.encode(in, frame);
  if (!e.ok()) std::abort();
  std::vector<DecodedSignal> again(mc.signal_count());
  mc.decode(frame, again);
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (again[i].present != out[i].present) std::abort();
    if (!out[i].present) continue;
    const Value& a = out[i].raw;
    const Value& b = again[i].raw;
    if (a.kind != b.kind) std::abort();
    if (a.kind == Value::Kind::kDouble ? (a.d == a.d && std::memcmp(&a.d, &b.d, 8) != 0) : a.u != b.u) std::abort();
  }
  return 0;
}
