#pragma once
// What `anglegw dbc decode` prints per frame: JSON lines (one object per frame, unchanged since
// the first release) or CSV (one row per frame of the selected messages, one column per signal).
// Both build their lines in one growing buffer from text prepared once per message (quoted names,
// keys, choice names), so that a frame costs its decode and its numbers, not allocations.

#include <cstdio>
#include <memory>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/protocol/log_record.hpp"

namespace anglegw::cli {

class DecodeOutput {
 public:
  virtual ~DecodeOutput() = default;
  virtual void frame(const protocol::LogRecord& record) = 0;
  // Writes what is buffered; throws CliError (I/O) when the stream refused it.
  virtual void finish() = 0;
};

// {"timestamp": 1.5, "interface": "vcan0", "id": 37, "extended": false, "message": "STEER",
//  "signals": {...}, "choices": {...}} per decoded frame; with `unknown`, frames of unknown ids too.
[[nodiscard]] std::unique_ptr<DecodeOutput> make_json_output(const dbc::Codec& codec, bool unknown, std::FILE* out);
// timestamp,interface,id,message,<signal>... (a signal's name, or MESSAGE.SIGNAL where two of the
// selected messages share it); rows only for frames of `messages`.
[[nodiscard]] std::unique_ptr<DecodeOutput> make_csv_output(const dbc::Codec& codec,
                                                            std::vector<const dbc::MessageCodec*> messages, std::FILE* out);

}  // namespace anglegw::cli
