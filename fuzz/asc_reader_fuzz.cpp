// libFuzzer target: the Vector ASC reader (and format recognition) on arbitrary text.
// Invariants: see log_fuzz.hpp; the first byte picks stop-at-first-error or skip-and-count.

#include <cstddef>
#include <cstdint>
#include <string>

#include "log_fuzz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace anglegw::fuzz;
  if (size == 0 || size > (1u << 16)) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  LogReadOptions options;
  options.format = LogFormat::kAsc;
  options.skip_malformed = (data[0] & 1) != 0;
  const auto records = read_records(text, options);
  check_round_trip(records, LogFormat::kAsc, 1000);
  (void)read_records(text, LogReadOptions{});  // recognition, then whichever reader it picks
  return 0;
}
