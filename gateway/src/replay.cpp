#include "anglegw/gateway/replay.hpp"

#include <limits>
#include <optional>

namespace anglegw::gateway {

Result<ReplaySummary, Error> run_replay(Gateway& gateway, const ReplayOptions& options) {
  auto reader = protocol::LogReader::open(options.input_path, options.read);
  if (!reader) return unexpected(reader.error());
  auto writer = protocol::LogWriter::open(options.output_path, options.write);
  if (!writer) return unexpected(writer.error());

  ReplaySummary summary;
  OutputBuffer out;
  std::optional<Error> write_error;
  auto write_outputs = [&]() {
    for (std::size_t i = 0; i < out.count && !write_error; ++i) {
      if (auto written = writer->write(out.frames[i], options.iface_out); !written) write_error = written.error();
    }
    summary.output_frames += out.count;
    out.clear();
  };

  protocol::LogRecord record;
  for (;;) {
    auto next = reader->next(record);
    if (!next) return unexpected(next.error());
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
      if (auto written = writer->write(record); !written) write_error = written.error();
    }
    gateway.process(record.frame, out);
    write_outputs();
    gateway.persist(now_ns);
    if (write_error) return unexpected(*write_error);
  }
  if (auto closed = writer->close(); !closed) return unexpected(closed.error());
  summary.malformed_lines = reader->malformed();
  summary.skipped_lines = reader->skipped();
  summary.first_errors = reader->first_errors();
  summary.input_summary = reader->summary();
  summary.clamped_outputs = writer->clamped();
  return summary;
}

}  // namespace anglegw::gateway
