#pragma once
// A CAN log as columns (one numpy array per field, no Python object per frame): what read_log()
// returns and replay() gives back as its output frames.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/protocol/log_io.hpp"
#include "bindings.hpp"

namespace anglegw::python {

class LogColumns {
 public:
  void reserve(std::size_t frames);
  void append(const protocol::LogRecord& record);
  [[nodiscard]] std::size_t size() const { return timestamp_ns_.size(); }
  // {"timestamp_ns", "id", "extended", "flags", "dlc", "length", "data" (N×64), "interface"
  //  (index into "interfaces"), "interfaces", "direction" (0 unknown, 1 rx, 2 tx)}. Moves the columns.
  [[nodiscard]] py::dict take();

 private:
  [[nodiscard]] std::int16_t interface_index(std::string_view name);
  std::vector<std::int64_t> timestamp_ns_;
  std::vector<std::uint32_t> id_;
  std::vector<std::uint8_t> extended_, flags_, dlc_, length_, data_, direction_;
  std::vector<std::int16_t> interface_;
  std::vector<std::string> interfaces_;
};

// Hands every record of `reader` to on_record(const LogRecord&); the reader's error, if any.
template <typename OnRecord>
[[nodiscard]] std::optional<Error> read_each(protocol::LogReader& reader, OnRecord&& on_record) {
  protocol::LogRecord record;
  while (true) {
    auto next = reader.next(record);
    if (!next) return next.error();
    if (!next.value()) return std::nullopt;
    on_record(record);
  }
}

// Reads a whole log (GIL released) into columns; errors raise. Returns the columns with the
// reader's counts ("format", "records", "skipped", "malformed", "first_errors", "summary").
[[nodiscard]] py::dict read_log_columns(const std::string& path, const protocol::LogReadOptions& options);

// The log options of the CLI's --format / --skip-malformed / --channels.
[[nodiscard]] protocol::LogReadOptions read_options(const std::optional<std::string>& format, bool skip_malformed,
                                                    const std::optional<std::string>& channels);

}  // namespace anglegw::python
