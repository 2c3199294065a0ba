// anglegw.read_log: candump, ASC or BLF into numpy columns, through the one LogReader.

#include <array>
#include <optional>

#include "anglegw/dbc/database.hpp"
#include "log_columns.hpp"

namespace anglegw::python {

void LogColumns::reserve(std::size_t frames) {
  timestamp_ns_.reserve(frames);
  id_.reserve(frames);
  extended_.reserve(frames);
  flags_.reserve(frames);
  dlc_.reserve(frames);
  length_.reserve(frames);
  data_.reserve(frames * protocol::kMaxFdLength);
  direction_.reserve(frames);
  interface_.reserve(frames);
}

std::int16_t LogColumns::interface_index(std::string_view name) {
  // Logs have a handful of interfaces: the last one seen is nearly always the one.
  for (std::size_t i = interfaces_.size(); i-- > 0;) {
    if (interfaces_[i] == name) return static_cast<std::int16_t>(i);
  }
  interfaces_.emplace_back(name);
  return static_cast<std::int16_t>(interfaces_.size() - 1);
}

void LogColumns::append(const protocol::LogRecord& record) {
  const protocol::Frame& frame = record.frame;
  timestamp_ns_.push_back(frame.timestamp_ns);
  id_.push_back(frame.id);
  extended_.push_back(frame.extended ? 1 : 0);
  flags_.push_back(frame.flags);
  const int dlc = dbc::length_to_dlc(frame.length);
  dlc_.push_back(static_cast<std::uint8_t>(dlc < 0 ? frame.length : dlc));
  length_.push_back(frame.length);
  data_.insert(data_.end(), frame.data.begin(), frame.data.end());
  direction_.push_back(static_cast<std::uint8_t>(record.direction));
  interface_.push_back(interface_index(record.interface_name()));
}

py::dict LogColumns::take() {
  const auto n = static_cast<py::ssize_t>(timestamp_ns_.size());
  py::dict out;
  out["timestamp_ns"] = to_numpy(std::move(timestamp_ns_));
  out["id"] = to_numpy(std::move(id_));
  out["extended"] = to_numpy(std::move(extended_)).attr("view")("bool");
  out["flags"] = to_numpy(std::move(flags_));
  out["dlc"] = to_numpy(std::move(dlc_));
  out["length"] = to_numpy(std::move(length_));
  out["data"] = to_numpy(std::move(data_), {n, static_cast<py::ssize_t>(protocol::kMaxFdLength)});
  out["direction"] = to_numpy(std::move(direction_));
  out["interface"] = to_numpy(std::move(interface_));
  out["interfaces"] = py::cast(interfaces_);
  return out;
}

protocol::LogReadOptions read_options(const std::optional<std::string>& format, bool skip_malformed,
                                      const std::optional<std::string>& channels) {
  protocol::LogReadOptions options;
  if (format) {
    options.format = protocol::parse_log_format(*format);
    if (!options.format) raise(Error::usage("format: must be candump, asc or blf, not '" + *format + "'"));
  }
  options.skip_malformed = skip_malformed;
  if (channels) {
    auto parsed = protocol::ChannelMap::parse(*channels);
    if (!parsed) raise(parsed.error().with_context("channels"));
    options.channels = std::move(parsed.value());
  }
  return options;
}

py::dict read_log_columns(const std::string& path, const protocol::LogReadOptions& options) {
  LogColumns columns;
  std::optional<Error> failed;
  std::optional<protocol::LogReader> reader;
  {
    py::gil_scoped_release released;
    auto opened = protocol::LogReader::open(path, options);
    if (!opened) {
      failed = opened.error();
    } else {
      reader.emplace(std::move(opened.value()));
      failed = read_each(*reader, [&](const protocol::LogRecord& record) { columns.append(record); });
    }
  }
  if (failed) raise(*failed);
  py::dict out = columns.take();
  out["format"] = std::string(protocol::to_string(reader->format()));
  out["records"] = reader->records();
  out["skipped"] = reader->skipped();
  out["malformed"] = reader->malformed();
  out["first_errors"] = reader->first_errors();
  out["summary"] = reader->summary();
  return out;
}

void bind_logs(py::module_& m) {
  m.def("read_log", [](const py::object& path, std::optional<std::string> format, bool skip_malformed,
                       std::optional<std::string> channels) {
    return read_log_columns(path_string(path), read_options(format, skip_malformed, channels));
  }, py::arg("path"), py::arg("format") = py::none(), py::arg("skip_malformed") = false,
     py::arg("channels") = py::none(),
     "Reads a candump, ASC or BLF log into a dict of numpy columns (see anglegw.read_log).");
}

}  // namespace anglegw::python
