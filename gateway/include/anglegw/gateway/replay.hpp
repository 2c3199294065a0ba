#pragma once
// Offline replay: the gateway's pipeline over a candump log, as fast as it can. Time comes from
// the log; each output frame carries the timestamp of the input frame that caused it (cyclic
// frames: their due time on the log's clock) and the output interface name.

#include <cstddef>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/gateway/gateway.hpp"

namespace anglegw::gateway {

struct ReplayOptions {
  std::string input_path;    // candump log ("-" = stdin)
  std::string output_path;   // candump log ("-" = stdout)
  std::string iface_out = "vcan0";
  bool merge = false;        // write the input frames too, in time order
};

struct ReplaySummary {
  std::size_t input_records = 0;
  std::size_t output_frames = 0;
  std::size_t malformed_lines = 0;          // skipped and counted, never used
  std::vector<std::string> first_errors;    // "file:line: reason" of the first malformed lines
};

[[nodiscard]] Result<ReplaySummary, Error> run_replay(Gateway& gateway, const ReplayOptions& options);

}  // namespace anglegw::gateway
