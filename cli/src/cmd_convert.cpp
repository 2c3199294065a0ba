// anglegw convert IN OUT: a CAN log from one format into another (candump, Vector ASC, BLF),
// streaming, record for record.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "anglegw/protocol/log_io.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

struct ConvertFlags {
  std::string input, output;
  LogFlags log;
  bool json = false;
};

void refuse_same_file(const std::string& input, const std::string& output) {
  if (input == "-" || output == "-") return;
  std::error_code ec;
  if (std::filesystem::exists(output, ec) && std::filesystem::equivalent(input, output, ec))
    throw CliError(Error::usage("convert: " + output + " is the input file: writing it would destroy what is read"));
}

void convert_command(const ConvertFlags& flags) {
  refuse_same_file(flags.input, flags.output);
  auto reader = protocol::LogReader::open(flags.input, log_read_options(flags.log));
  if (!reader) throw cli_error(reader.error(), "convert");
  auto writer = protocol::LogWriter::open(flags.output, log_write_options(flags.log));
  if (!writer) throw cli_error(writer.error(), "convert");
  protocol::LogRecord record;
  for (;;) {
    auto more = reader->next(record);
    if (!more) throw cli_error(more.error(), "convert");
    if (!*more) break;
    if (auto written = writer->write(record); !written) throw cli_error(written.error(), "convert");
  }
  if (auto closed = writer->close(); !closed) throw cli_error(closed.error(), "convert");

  report_log_counts("convert", *reader);
  if (writer->clamped() > 0)
    std::fprintf(stderr, "anglegw: convert: %zu records earlier than the first were written at the log's start\n",
                 writer->clamped());
  std::FILE* out = flags.output == "-" ? stderr : stdout;
  if (flags.json) {
    const nlohmann::ordered_json j{{"input", flags.input},
                                   {"input_format", protocol::to_string(reader->format())},
                                   {"output", flags.output},
                                   {"output_format", protocol::to_string(writer->format())},
                                   {"records", reader->records()},
                                   {"malformed", reader->malformed()},
                                   {"skipped", reader->skipped()},
                                   {"clamped", writer->clamped()}};
    std::fprintf(out, "%s\n", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  } else {
    std::fprintf(out, "convert: %s (%.*s) -> %s (%.*s): %s\n", flags.input.c_str(),
                 static_cast<int>(protocol::to_string(reader->format()).size()), protocol::to_string(reader->format()).data(),
                 flags.output.c_str(), static_cast<int>(protocol::to_string(writer->format()).size()),
                 protocol::to_string(writer->format()).data(), reader->summary().c_str());
  }
}

void register_convert(CLI::App& app, Outcome& /*outcome: success or an exception*/) {
  auto flags = std::make_shared<ConvertFlags>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert a CAN log between candump (-l/-L), Vector ASC and Vector BLF: the input format is recognised from "
      "the content, the output's from its extension (.asc, .blf, else candump) unless given.");
  cmd->add_option("IN", flags->input, "log to read ('-' = stdin)")->required();
  cmd->add_option("OUT", flags->output, "log to write ('-' = stdout; BLF needs a file)")->required();
  add_log_input_options(*cmd, flags->log);
  add_log_output_options(*cmd, flags->log, false);
  cmd->add_flag("--json", flags->json, "print the counts as one JSON object");
  cmd->callback([flags]() { convert_command(*flags); });
}

const CommandRegistration kRegistration{25, &register_convert};

}  // namespace
}  // namespace anglegw::cli
