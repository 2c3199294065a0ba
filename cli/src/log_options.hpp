#pragma once
// The log flags every command that reads or writes a CAN log spells the same way:
// --input-format, --output-format (candump|asc|blf), --skip-malformed, --channel-map 1=can0,...;
// and how a log's counts and errors reach the user.

#include <CLI/CLI.hpp>

#include <string>

#include "anglegw/common/error.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {

struct LogFlags {
  std::string input_format = "auto";
  std::string output_format = "auto";
  std::string channel_map;
  bool skip_malformed = false;
};

// --input-format, --skip-malformed and --channel-map.
void add_log_input_options(CLI::App& command, LogFlags& flags);
// --output-format, and --channel-map unless the input options added it.
void add_log_output_options(CLI::App& command, LogFlags& flags, bool add_channel_map);

// Throw CliError (usage) on a bad --channel-map.
[[nodiscard]] protocol::LogReadOptions log_read_options(const LogFlags& flags);
[[nodiscard]] protocol::LogWriteOptions log_write_options(const LogFlags& flags);

// An Error as the CliError its kind calls for: "context: message".
[[nodiscard]] CliError cli_error(const Error& error, const std::string& context);

// On stderr: the first malformed records and the counts, when there are any ("anglegw: <what>: ...").
void report_log_counts(const std::string& what, const protocol::LogReader& reader);

}  // namespace anglegw::cli
