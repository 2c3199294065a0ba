// anglegw.replay: the gateway's pipeline over a log, as `anglegw run --replay` runs it. The output
// goes to a log file, or (no out_path) to a private candump file with nanosecond times that is read
// back into columns: the replay's own writer, so both ways give the same frames.

#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "anglegw/gateway/replay.hpp"
#include "bindings.hpp"
#include "log_columns.hpp"

namespace anglegw::python {
namespace {

// A private folder for the output log, removed on every way out.
class TempFolder {
 public:
  TempFolder() {
    std::string pattern = (std::filesystem::temp_directory_path() / "anglegw-replay.XXXXXX").string();
    if (::mkdtemp(pattern.data()) != nullptr) path_ = pattern;
  }
  ~TempFolder() {
    std::error_code ignored;
    if (!path_.empty()) std::filesystem::remove_all(path_, ignored);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

config::GatewayConfig replay_config(const py::object& config_path, const py::object& dbc, const py::object& calib) {
  config::GatewayConfig config;
  if (!config_path.is_none()) {
    auto loaded = config::load_config(path_string(config_path), config);
    if (!loaded) raise(loaded.error());
    config = std::move(loaded.value());
  }
  if (!dbc.is_none()) config.dbc_path = path_string(dbc);
  if (!calib.is_none()) config.calib_path = path_string(calib);
  return config;
}

py::dict summary_dict(const gateway::ReplaySummary& s) {
  py::dict d;
  d["input_records"] = s.input_records;
  d["output_frames"] = s.output_frames;
  d["malformed"] = s.malformed_lines;
  d["skipped"] = s.skipped_lines;
  d["first_errors"] = s.first_errors;
  d["input_summary"] = s.input_summary;
  d["clamped_outputs"] = s.clamped_outputs;
  d["time_jumps"] = s.time_jumps;
  d["backward_timestamps"] = s.backward_timestamps;
  d["time_notes"] = s.first_time_notes;
  return d;
}

py::dict replay(const py::object& in_path, const py::object& out_path, const py::object& config_path,
                const py::object& dbc, const py::object& calib, std::optional<std::string> format,
                bool skip_malformed, std::optional<std::string> channels, bool merge) {
  const config::GatewayConfig config = replay_config(config_path, dbc, calib);
  std::vector<std::string> messages;
  auto log = [&messages](const std::string& message, bool /*error*/) { messages.push_back(message); };
  gateway::ReplayOptions options;
  options.input_path = path_string(in_path);
  options.iface_out = config.iface_out;
  options.merge = merge;
  options.read = read_options(format, skip_malformed, channels);
  std::optional<TempFolder> folder;
  if (out_path.is_none()) {
    folder.emplace();
    if (folder->path().empty()) raise(Error::io("replay: cannot create a temporary folder"));
    options.output_path = (folder->path() / "output.log").string();
    options.write.format = protocol::LogFormat::kCandump;
    options.write.candump_digits = protocol::FractionDigits::k9;
  } else {
    options.output_path = path_string(out_path);
  }
  std::optional<Error> failed;
  gateway::ReplaySummary summary;
  std::string stats;
  {
    py::gil_scoped_release released;
    // A replay never writes the store (a bench's store must not change by analysis), as the CLI.
    auto gw = gateway::Gateway::create(config, log, false);
    if (!gw) {
      failed = gw.error();
    } else if (auto ran = gateway::run_replay(*gw.value(), options); !ran) {
      failed = ran.error().with_context("replay");
    } else {
      summary = std::move(ran.value());
      stats = gw.value()->stats_json(0);
    }
  }
  if (failed) raise(*failed);
  py::dict out = summary_dict(summary);
  out["stats"] = py::module_::import("json").attr("loads")(stats);
  out["log"] = messages;
  if (folder) out["frames"] = read_log_columns(options.output_path, {});
  return out;
}

}  // namespace

void bind_replay(py::module_& m) {
  m.def("_replay", &replay, py::arg("in_path"), py::arg("out_path"), py::arg("config"), py::arg("dbc"),
        py::arg("calib"), py::arg("format"), py::arg("skip_malformed"), py::arg("channels"), py::arg("merge"));
}

}  // namespace anglegw::python
