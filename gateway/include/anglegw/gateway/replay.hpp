#pragma once
// Offline replay: the gateway's pipeline over a CAN log (candump, ASC or BLF), as fast as it can.
// Time comes from the log; each output frame carries the timestamp of the input frame that caused
// it (cyclic frames: their due time on the log's clock) and the output interface name.
//
// The log's clock is the pipeline's clock, so it never goes back and never runs through a jump:
// a record dated before the previous one is processed at the previous one's time, counted and
// reported with its line; a step forward longer than kReplayJumpNs is a jump (a log spliced from
// two sessions, a wrong date), after which the cyclic frames resume as they do live after a pause
// (one frame, then the cycle) instead of filling the gap. Output therefore stays bounded by the
// input plus the log's active time (its intervals of at most kReplayJumpNs).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/protocol/log_io.hpp"

namespace anglegw::gateway {

inline constexpr std::int64_t kReplayJumpNs = 10'000'000'000;  // 10 s

struct ReplayOptions {
  std::string input_path;    // log ("-" = stdin)
  std::string output_path;   // log ("-" = stdout)
  std::string iface_out = "vcan0";
  bool merge = false;        // write the input frames too, in time order
  protocol::LogReadOptions read;    // input format (else recognised), --skip-malformed, channels
  protocol::LogWriteOptions write;  // output format (else by extension), channels
};

struct ReplaySummary {
  std::size_t input_records = 0;
  std::size_t output_frames = 0;
  std::size_t malformed_lines = 0;          // --skip-malformed: skipped and counted, never used
  std::size_t skipped_lines = 0;            // comments, other events and objects of the log
  std::vector<std::string> first_errors;    // "file:line:col: reason" of the first malformed records
  std::string input_summary;                // the reader's counts in words
  std::size_t clamped_outputs = 0;          // ASC/BLF output: records before the log's start
  std::size_t time_jumps = 0;               // steps forward longer than kReplayJumpNs
  std::size_t backward_timestamps = 0;      // records dated before the previous one
  std::vector<std::string> first_time_notes;  // "file:line: ..." of the first jumps and steps back
};

[[nodiscard]] Result<ReplaySummary, Error> run_replay(Gateway& gateway, const ReplayOptions& options);

}  // namespace anglegw::gateway
