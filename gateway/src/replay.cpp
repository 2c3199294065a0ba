#include "anglegw/gateway/replay.hpp"

#include <cstdio>
#include <limits>
#include <optional>

#include "anglegw/protocol/candump.hpp"

namespace anglegw::gateway {

Result<ReplaySummary, Error> run_replay(Gateway& gateway, const ReplayOptions& options) {
  auto reader = protocol::CandumpReader::open(options.input_path == "-" ? "/dev/stdin" : options.input_path,
                                              protocol::ReadMode::kSkipAndCount);
  if (!reader) return unexpected(protocol::to_error(reader.error()));
  auto writer = options.output_path == "-"
                    ? Result<protocol::CandumpWriter, protocol::CandumpFileError>(
                          protocol::CandumpWriter::to_stream(stdout, "<stdout>"))
                    : protocol::CandumpWriter::open(options.output_path);
  if (!writer) return unexpected(protocol::to_error(writer.error()));

  ReplaySummary summary;
  OutputBuffer out;
  std::optional<Error> write_error;
  auto write_outputs = [&]() {
    for (std::size_t i = 0; i < out.count && !write_error; ++i) {
      if (auto written = writer->write(out.frames[i], options.iface_out); !written) {
        write_error = protocol::to_error(written.error());
      }
    }
    summary.output_frames += out.count;
    out.clear();
  };

  protocol::LogRecord record;
  for (;;) {
    auto next = reader->next(record);
    if (!next) return unexpected(protocol::to_error(next.error()));
    if (!next.value()) break;
    ++summary.input_records;
    const std::int64_t now_ns = record.frame.timestamp_ns;
    // Cyclic frames due before this input fire first, on the log's clock.
    while (gateway.next_deadline_ns() <= now_ns) {
      gateway.tick(gateway.next_deadline_ns(), out);
      write_outputs();
    }
    if (gateway.next_deadline_ns() == std::numeric_limits<std::int64_t>::max()) gateway.tick(now_ns, out);
    if (options.merge) {
      if (auto written = writer->write(record); !written) write_error = protocol::to_error(written.error());
    }
    gateway.process(record.frame, out);
    write_outputs();
    gateway.persist(now_ns);
    if (write_error) return unexpected(*write_error);
  }
  if (auto closed = writer->close(); !closed) return unexpected(protocol::to_error(closed.error()));
  summary.malformed_lines = reader->malformed_lines();
  summary.first_errors = reader->first_errors();
  return summary;
}

}  // namespace anglegw::gateway
