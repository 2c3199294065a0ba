// anglegw dbc check|dump|decode|encode|doc: the DBC library (dbc/) on the command line.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/export.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/frame.hpp"
#include "command_registry.hpp"
#include "decode_output.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

using namespace anglegw::dbc;

struct LoadFlags {
  bool strict = false;
  bool lenient_ids = false;
};

void add_load_flags(CLI::App* cmd, const std::shared_ptr<LoadFlags>& flags) {
  cmd->add_flag("--strict", flags->strict, "Overlapping signals, oversize signals and duplicate names are errors");
  cmd->add_flag("--lenient-ids", flags->lenient_ids, "Load a standard id over 0x7FF as an extended id (warning)");
}

Database load_or_throw(const std::string& path, const LoadFlags& flags) {
  auto db = load_file(path, {.strict = flags.strict, .lenient_ids = flags.lenient_ids});
  if (!db) {
    const ParseError& e = db.error();
    throw CliError(to_error(e).with_context("dbc"));
  }
  return std::move(db).value();
}

// ---- check ------------------------------------------------------------------------------
Outcome run_check(const std::vector<std::string>& files, const LoadFlags& flags, bool json) {
  Outcome outcome;
  for (const auto& file : files) {
    auto db = load_file(file, {.strict = flags.strict, .lenient_ids = flags.lenient_ids});
    if (!db) {
      const ParseError& e = db.error();
      std::fprintf(stderr, "anglegw: dbc check: %s\n", e.to_string().c_str());
      // Bad data outweighs an unreadable file: the worst finding is the exit code.
      const ErrorKind kind = to_error(e).kind;
      if (!outcome || kind == ErrorKind::kBadData) outcome = kind;
      if (json)
        std::printf("%s\n", nlohmann::json{{"file", file}, {"ok", false}, {"error", to_utf8(e.to_string())}}.dump().c_str());
      continue;
    }
    if (json) {
      nlohmann::json w = nlohmann::json::array();
      for (const auto& d : db->warnings) w.push_back(to_utf8(d.to_string()));
      std::printf("%s\n", nlohmann::json{{"file", file}, {"ok", true}, {"messages", db->messages.size()},
                                         {"signals", db->signal_count()}, {"warnings", w}}.dump().c_str());
      continue;
    }
    std::printf("%s: %zu messages, %zu signals, %zu warnings\n", file.c_str(), db->messages.size(), db->signal_count(),
                db->warnings.size());
    for (const auto& d : db->warnings) std::printf("  warning: %s\n", d.to_string().c_str());
  }
  return outcome;
}

bool parse_number(const std::string& text, Value& out);

// ---- decode -----------------------------------------------------------------------------
struct DecodeFlags {
  bool unknown = false;
  std::string format = "json";
  std::vector<std::string> messages;  // --message: names or ids (CSV columns)
  LogFlags log;
};

std::vector<const MessageCodec*> selected_messages(const Codec& codec, const std::vector<std::string>& names,
                                                   const std::string& dbc_file) {
  std::vector<const MessageCodec*> selected;
  if (names.empty()) {
    for (const MessageCodec& mc : codec.messages()) selected.push_back(&mc);
    return selected;
  }
  for (const std::string& name : names) {
    const MessageCodec* mc = codec.find(name);
    Value v;
    if (mc == nullptr && parse_number(name, v) && v.is_integer()) {
      mc = codec.find(static_cast<std::uint32_t>(v.u), false);
      if (mc == nullptr) mc = codec.find(static_cast<std::uint32_t>(v.u), true);
    }
    if (mc == nullptr) throw CliError(Error::usage("dbc decode: no message " + name + " in " + dbc_file));
    if (std::find(selected.begin(), selected.end(), mc) == selected.end()) selected.push_back(mc);
  }
  return selected;
}

Outcome run_decode(const std::string& dbc_file, const std::string& log_file, const LoadFlags& flags,
               const DecodeFlags& decode) {
  const Database db = load_or_throw(dbc_file, flags);
  const Codec codec(db);
  if (decode.format == "csv" && decode.unknown)
    throw CliError(Error::usage("dbc decode: --unknown has no columns in CSV: use it with --format json"));
  if (decode.format == "json" && !decode.messages.empty())
    throw CliError(Error::usage("dbc decode: --message selects CSV columns: use it with --format csv"));
  auto output = decode.format == "csv" ? make_csv_output(codec, selected_messages(codec, decode.messages, dbc_file), stdout)
                                       : make_json_output(codec, decode.unknown, stdout);
  auto reader = protocol::LogReader::open(log_file.empty() ? "-" : log_file, log_read_options(decode.log));
  if (!reader) throw cli_error(reader.error(), "dbc decode");
  protocol::LogRecord record;
  for (;;) {
    auto more = reader->next(record);
    if (!more) {
      output->finish();  // what was decoded before the fault is kept
      throw cli_error(more.error(), "dbc decode");
    }
    if (!more.value()) break;
    output->frame(record);
  }
  output->finish();
  report_log_counts("dbc decode", *reader);
  return {};
}

// ---- encode -----------------------------------------------------------------------------
bool parse_number(const std::string& text, Value& out) {
  const char* b = text.data();
  const char* e = b + text.size();
  std::int64_t i = 0;
  if (auto [p, ec] = std::from_chars(b, e, i); ec == std::errc() && p == e) {
    out = Value::from_int(i);
    return true;
  }
  std::uint64_t u = 0;
  if (auto [p, ec] = std::from_chars(b, e, u); ec == std::errc() && p == e) {
    out = Value::from_uint(u);
    return true;
  }
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    if (auto [p, ec] = std::from_chars(b + 2, e, u, 16); ec == std::errc() && p == e) {
      out = Value::from_uint(u);
      return true;
    }
  }
  double d = 0;
  if (auto [p, ec] = std::from_chars(b, e, d); ec == std::errc() && p == e) {
    out = Value::from_double(d);
    return true;
  }
  if (text == "nan" || text == "NaN") out = Value::from_double(std::nan(""));
  else if (text == "inf" || text == "Infinity") out = Value::from_double(HUGE_VAL);
  else if (text == "-inf" || text == "-Infinity") out = Value::from_double(-HUGE_VAL);
  else return false;
  return true;
}

struct EncodeFlags {
  std::string range = "error";
  bool fill = false;
  bool no_physical_range = false;
};

Outcome run_encode(const std::string& dbc_file, const std::string& message, const std::vector<std::string>& assignments,
               const LoadFlags& flags, const EncodeFlags& eflags) {
  const Database db = load_or_throw(dbc_file, flags);
  const Codec codec(db);
  const MessageCodec* mc = codec.find(message);
  if (!mc) {
    // Also accept the id (decimal or 0x hex).
    Value v;
    if (parse_number(message, v) && v.is_integer()) {
      const auto id = static_cast<std::uint32_t>(v.u);
      mc = codec.find(id, false);
      if (!mc) mc = codec.find(id, true);
    }
  }
  if (!mc) throw CliError(Error::usage("dbc encode: no message " + message + " in " + dbc_file));
  const Message& m = mc->message();
  std::vector<EncodeValue> values(mc->signal_count());
  for (const auto& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) throw CliError(Error::usage("dbc encode: expected SIGNAL=VALUE, got '" + a + "'"));
    const std::string name = a.substr(0, eq);
    const std::string text = a.substr(eq + 1);
    const std::int32_t idx = m.find_signal(name);
    if (idx < 0) throw CliError(Error::usage("dbc encode: message " + m.name + " has no signal " + name));
    const Signal& s = m.signals[static_cast<std::size_t>(idx)];
    Value v;
    if (parse_number(text, v)) {
      values[static_cast<std::size_t>(idx)] = EncodeValue::physical(v);
    } else if (auto c = s.choice_value(text)) {
      values[static_cast<std::size_t>(idx)] = EncodeValue::raw(Value::from_int(*c));
    } else {
      throw CliError(Error::bad_data("dbc encode: '" + text + "' is neither a number nor a choice of " + name));
    }
  }
  EncodeOptions options;
  if (eflags.range == "clamp") options.range = RangePolicy::kClamp;
  else if (eflags.range == "wrap") options.range = RangePolicy::kWrap;
  else if (eflags.range != "error") throw CliError(Error::usage("dbc encode: --range must be error, clamp or wrap"));
  options.missing = eflags.fill ? MissingPolicy::kStartValue : MissingPolicy::kError;
  options.check_physical_range = !eflags.no_physical_range;
  protocol::Frame frame;
  frame.id = m.id;
  frame.extended = m.extended;
  frame.length = static_cast<std::uint8_t>(m.is_fd ? protocol::fd_length_for(m.length) : std::min<std::uint32_t>(m.length, 8));
  if (m.is_fd) frame.flags = static_cast<std::uint8_t>(protocol::kFlagFd | (m.brs ? protocol::kFlagBrs : 0));
  if (!m.is_fd && m.length > 8) throw CliError(Error::bad_data("dbc encode: classic message " + m.name + " longer than 8 bytes"));
  const EncodeResult r = mc->encode(values, std::span<std::uint8_t>(frame.data.data(), std::max<std::size_t>(m.length, frame.length)), options);
  if (!r.ok()) {
    const std::string sig = r.signal >= 0 ? m.signals[static_cast<std::size_t>(r.signal)].name : std::string("-");
    throw CliError(Error::bad_data(fmt::format("dbc encode: {}: {}", sig, to_string(r.status))));
  }
  std::array<char, protocol::kMaxCandumpLineLength + 1> buf{};
  const std::size_t n = protocol::format_candump_frame(frame, buf);
  std::printf("%.*s\n", static_cast<int>(n), buf.data());
  return {};
}

// ---- doc --------------------------------------------------------------------------------
Outcome run_doc(const std::string& dbc_file, const LoadFlags& flags) {
  const Database db = load_or_throw(dbc_file, flags);
  std::fputs(markdown_doc(db, std::filesystem::path(dbc_file).filename().string()).c_str(), stdout);
  return {};
}

void register_dbc(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand("dbc", "Check, dump, decode with, encode with and document DBC files");
  cmd->require_subcommand(1);

  auto check_flags = std::make_shared<LoadFlags>();
  auto check_files = std::make_shared<std::vector<std::string>>();
  auto check_json = std::make_shared<bool>(false);
  CLI::App* check = cmd->add_subcommand("check", "Parse DBC files; print message/signal counts and warnings (exit 1 on a bad file)");
  check->add_option("FILE", *check_files, "DBC files")->required();
  add_load_flags(check, check_flags);
  check->add_flag("--json", *check_json, "One JSON object per file");
  check->callback([=, &outcome] { outcome = run_check(*check_files, *check_flags, *check_json); });

  auto dump_flags = std::make_shared<LoadFlags>();
  auto dump_file = std::make_shared<std::string>();
  CLI::App* dump = cmd->add_subcommand("dump", "Print the DBC model as JSON");
  dump->add_option("FILE", *dump_file, "DBC file")->required();
  add_load_flags(dump, dump_flags);
  dump->callback([=] {
    const Database db = load_or_throw(*dump_file, *dump_flags);
    std::printf("%s\n", dump_json(db).c_str());
  });

  auto dec_flags = std::make_shared<LoadFlags>();
  auto dec_file = std::make_shared<std::string>();
  auto dec_log = std::make_shared<std::string>();
  auto dec = std::make_shared<DecodeFlags>();
  CLI::App* decode = cmd->add_subcommand(
      "decode", "Decode a CAN log (candump, Vector ASC or BLF; file or stdin) to JSON lines or CSV");
  decode->add_option("FILE", *dec_file, "DBC file")->required();
  decode->add_option("LOG", *dec_log, "log to decode (default: stdin)");
  decode->add_flag("--unknown", dec->unknown, "JSON: report frames with unknown ids instead of skipping them");
  decode->add_option("--format", dec->format,
                     "json (default: one object per frame) or csv (one row per frame, one column per signal)")
      ->check(CLI::IsMember({"json", "csv"}));
  decode->add_option("--message", dec->messages,
                     "CSV: the messages (names or ids) whose frames and signals to write (repeatable; default all)")
      ->allow_extra_args(false);
  add_log_input_options(*decode, dec->log);
  add_load_flags(decode, dec_flags);
  decode->callback([=, &outcome] { outcome = run_decode(*dec_file, *dec_log, *dec_flags, *dec); });

  auto enc_flags = std::make_shared<LoadFlags>();
  auto enc_eflags = std::make_shared<EncodeFlags>();
  auto enc_file = std::make_shared<std::string>();
  auto enc_message = std::make_shared<std::string>();
  auto enc_values = std::make_shared<std::vector<std::string>>();
  CLI::App* encode = cmd->add_subcommand("encode", "Encode a message; print the frame in candump syntax (123#..., 123##1... for FD)");
  encode->add_option("FILE", *enc_file, "DBC file")->required();
  encode->add_option("MESSAGE", *enc_message, "Message name (or id)")->required();
  encode->add_option("SIGNAL=VALUE", *enc_values, "Physical values or choice names");
  encode->add_option("--range", enc_eflags->range, "Out-of-range policy: error (default), clamp or wrap");
  encode->add_flag("--fill", enc_eflags->fill, "Signals not given take GenSigStartValue (else 0) instead of an error");
  encode->add_flag("--no-physical-range", enc_eflags->no_physical_range, "Check only the raw range, not [min|max]");
  add_load_flags(encode, enc_flags);
  encode->callback([=, &outcome] { outcome = run_encode(*enc_file, *enc_message, *enc_values, *enc_flags, *enc_eflags); });

  auto doc_flags = std::make_shared<LoadFlags>();
  auto doc_file = std::make_shared<std::string>();
  CLI::App* doc = cmd->add_subcommand("doc", "Print the database as Markdown (a table per message)");
  doc->add_option("FILE", *doc_file, "DBC file")->required();
  add_load_flags(doc, doc_flags);
  doc->callback([=, &outcome] { outcome = run_doc(*doc_file, *doc_flags); });
}

const CommandRegistration registration(20, &register_dbc);

}  // namespace
}  // namespace anglegw::cli
