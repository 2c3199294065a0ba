#include "anglegw/gateway/replay.hpp"

#include <fmt/format.h>

#include <limits>
#include <optional>

namespace anglegw::gateway {
namespace {

constexpr std::size_t kMaxTimeNotes = 10;

// The log's time as the pipeline's clock: never backwards, never through a jump.
class ReplayClock {
 public:
  // The time to process a record dated `timestamp_ns` at; notes a step back or a jump.
  std::int64_t at(std::int64_t timestamp_ns, const protocol::LogReader& reader, ReplaySummary& summary) {
    if (!started_) {
      started_ = true;
      now_ns_ = timestamp_ns;
      return now_ns_;
    }
    jumped_ = false;
    if (timestamp_ns < now_ns_) {
      ++summary.backward_timestamps;
      note(summary, reader, fmt::format("time goes back {:.6f} s: processed at the previous record's time",
                                        static_cast<double>(now_ns_ - timestamp_ns) * 1e-9));
      return now_ns_;
    }
    if (timestamp_ns - now_ns_ > kReplayJumpNs) {
      ++summary.time_jumps;
      jumped_ = true;
      note(summary, reader, fmt::format("time jumps forward {:.6f} s: cyclic frames resume after it, not through it",
                                        static_cast<double>(timestamp_ns - now_ns_) * 1e-9));
    }
    now_ns_ = timestamp_ns;
    return now_ns_;
  }
  [[nodiscard]] bool jumped() const { return jumped_; }

 private:
  static void note(ReplaySummary& summary, const protocol::LogReader& reader, const std::string& what) {
    if (summary.first_time_notes.size() < kMaxTimeNotes) summary.first_time_notes.push_back(reader.location() + ": " + what);
  }
  bool started_ = false;
  bool jumped_ = false;
  std::int64_t now_ns_ = 0;
};

}  // namespace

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
  ReplayClock clock;
  for (;;) {
    auto next = reader->next(record);
    if (!next) return unexpected(next.error());
    if (!next.value()) break;
    ++summary.input_records;
    const std::int64_t now_ns = clock.at(record.frame.timestamp_ns, *reader, summary);
    if (clock.jumped()) {
      // As live after a pause: one tick at the new time sends each due stream once, on its grid.
      gateway.tick(now_ns, out);
      write_outputs();
    }
    // Cyclic frames due before this input fire first, on the log's clock.
    while (gateway.next_deadline_ns() <= now_ns) {
      gateway.tick(gateway.next_deadline_ns(), out);
      write_outputs();
    }
    if (gateway.next_deadline_ns() == std::numeric_limits<std::int64_t>::max()) gateway.tick(now_ns, out);
    if (options.merge) {
      if (auto written = writer->write(record); !written) write_error = written.error();
    }
    protocol::Frame frame = record.frame;
    frame.timestamp_ns = now_ns;
    gateway.process(frame, out);
    write_outputs();
    // A command's write: no event loop to wake, so wait for it and answer at the command's time.
    if (gateway.commands_in_flight()) {
      gateway.wait_for_commands();
      gateway.answer_commands(now_ns, out);
      write_outputs();
    }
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
