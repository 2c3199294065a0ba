// libFuzzer target: the DBC parser on arbitrary text, then a compiled codec on what loads.
// Invariants: no crash, no sanitizer report; every error has a location message; whatever
// loads compiles and decodes/encodes without reading past a payload.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace anglegw::dbc;
  if (size > (1u << 20)) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const bool strict = size > 0 && (data[0] & 1);
  auto db = parse_string(text, {.strict = strict, .lenient_ids = size > 0 && (data[0] & 2)}, "fuzz.dbc");
  if (!db) {
    if (db.error().message.empty()) std::abort();
    return 0;
  }
  const Codec codec(*db);
  std::vector<DecodedSignal> out;
  std::vector<EncodeValue> in;
  for (const MessageCodec& mc : codec.messages()) {
    if (codec.find(mc.message().id, mc.message().extended) == nullptr) std::abort();
    out.resize(mc.signal_count());
    in.resize(mc.signal_count());
    // Decode the input's own bytes at every length up to the message length (exact-size copies
    // so that ASan sees any read past the payload).
    for (std::size_t len = 0; len <= mc.length(); ++len) {
      std::vector<std::uint8_t> payload(len);
      for (std::size_t i = 0; i < len; ++i) payload[i] = data[(i * 7) % (size ? size : 1)];
      mc.decode(payload, out);
    }
    std::vector<std::uint8_t> frame(mc.length());
    for (std::size_t i = 0; i < in.size(); ++i) in[i] = out[i].present ? EncodeValue::raw(out[i].raw) : EncodeValue{};
    (void)mc.encode(in, frame, {.range = RangePolicy::kWrap, .missing = MissingPolicy::kStartValue});
  }
  return 0;
}
