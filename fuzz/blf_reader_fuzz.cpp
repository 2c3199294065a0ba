// libFuzzer target: the Vector BLF reader on arbitrary bytes. The first byte picks how the rest is
// read: as a whole file, or as the data of one container of a valid file (stored or zlib-compressed
// here), so that the fuzzer reaches the objects without having to forge zlib streams; and
// stop-at-first-error or skip-and-count. Invariants: see log_fuzz.hpp.

#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "log_fuzz.hpp"

namespace {

void put32(std::string& s, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
}

// A file header and one container around `inner`.
std::string wrapped(const std::string& inner, bool compress) {
  std::string file = "LOGG";
  put32(file, 144);
  file.resize(40, '\0');
  const char start[16] = {static_cast<char>(0xE7), 7, 11, 0, 2, 0, 14, 0, 22, 0, 13, 0, 20, 0, 0, 0};  // 2023-11-14 22:13:20
  file.append(start, 16);
  file.resize(144, '\0');
  std::string payload = inner;
  if (compress) {
    uLongf length = compressBound(static_cast<uLong>(inner.size()));
    payload.assign(length, '\0');
    if (compress2(reinterpret_cast<Bytef*>(payload.data()), &length, reinterpret_cast<const Bytef*>(inner.data()),
                  static_cast<uLong>(inner.size()), 1) != Z_OK)
      return file;
    payload.resize(length);
  }
  file += "LOBJ";
  file += std::string("\x10\x00\x01\x00", 4);
  put32(file, static_cast<std::uint32_t>(32 + payload.size()));
  put32(file, 10);
  file += compress ? std::string("\x02\x00", 2) : std::string("\x00\x00", 2);
  file.append(6, '\0');
  put32(file, static_cast<std::uint32_t>(inner.size()));
  put32(file, 0);
  return file + payload;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace anglegw::fuzz;
  if (size == 0 || size > (1u << 16)) return 0;
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  const unsigned mode = data[0] % 3;
  const std::string bytes = mode == 0 ? rest : wrapped(rest, mode == 2);
  LogReadOptions options;
  options.format = LogFormat::kBlf;
  options.skip_malformed = (data[0] & 0x80) != 0;
  const auto records = read_records(bytes, options);
  check_round_trip(records, LogFormat::kBlf, 1);
  return 0;
}
