// The shared log flags of the commands that read or write logs.

#include "log_options.hpp"

#include <cstdio>

namespace anglegw::cli {
namespace {

constexpr const char* kFormats = "candump, asc or blf";

void add_channel_map(CLI::App& command, LogFlags& flags) {
  command.add_option("--channel-map", flags.channel_map,
                     "ASC/BLF channels <-> interfaces, e.g. 1=can0,2=vcan1 (default: channel N is can{N-1}; "
                     "when writing, interfaces take channels 1, 2, ... as they first appear)");
}

std::optional<protocol::LogFormat> format_of(const std::string& name) {
  if (name == "auto") return std::nullopt;
  return protocol::parse_log_format(name);
}

protocol::ChannelMap channel_map_of(const LogFlags& flags) {
  auto map = protocol::ChannelMap::parse(flags.channel_map);
  if (!map) throw CliError(Error::usage("--channel-map: " + map.error().message));
  return std::move(map).value();
}

}  // namespace

void add_log_input_options(CLI::App& command, LogFlags& flags) {
  command.add_option("--input-format", flags.input_format,
                     std::string("log format: ") + kFormats + " (default: recognised from the content)")
      ->check(CLI::IsMember({"auto", "candump", "asc", "blf"}));
  command.add_flag("--skip-malformed", flags.skip_malformed,
                   "skip malformed log records and report their count at the end, instead of stopping at the first");
  add_channel_map(command, flags);
}

void add_log_output_options(CLI::App& command, LogFlags& flags, bool add_map) {
  command.add_option("--output-format", flags.output_format,
                     std::string("output log format: ") + kFormats + " (default: from the extension, .asc or .blf, else candump)")
      ->check(CLI::IsMember({"auto", "candump", "asc", "blf"}));
  if (add_map) add_channel_map(command, flags);
}

protocol::LogReadOptions log_read_options(const LogFlags& flags) {
  protocol::LogReadOptions options;
  options.format = format_of(flags.input_format);
  options.skip_malformed = flags.skip_malformed;
  options.channels = channel_map_of(flags);
  return options;
}

protocol::LogWriteOptions log_write_options(const LogFlags& flags) {
  protocol::LogWriteOptions options;
  options.format = format_of(flags.output_format);
  options.channels = channel_map_of(flags);
  return options;
}

CliError cli_error(const Error& error, const std::string& context) {
  return CliError(context.empty() ? error : error.with_context(context));
}

void report_log_counts(const std::string& what, const protocol::LogReader& reader) {
  for (const auto& e : reader.first_errors()) std::fprintf(stderr, "anglegw: %s: %s\n", what.c_str(), e.c_str());
  if (reader.malformed() > 0 || reader.skipped() > 0)
    std::fprintf(stderr, "anglegw: %s: %s: %s\n", what.c_str(), reader.name().c_str(), reader.summary().c_str());
}

}  // namespace anglegw::cli
