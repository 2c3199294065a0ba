// anglegw dbc check|dump|decode|encode|doc: the DBC library (dbc/) on the command line.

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
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/frame.hpp"
#include "command_registry.hpp"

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
    throw CliError(e.line == 0 && e.message.rfind("cannot open", 0) == 0 ? kExitIoError : kExitBadData,
                   "dbc: " + e.to_string());
  }
  return std::move(db).value();
}

// DBC text is often cp1252/latin-1: keep valid UTF-8, map other bytes as latin-1.
bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    const std::size_t n = (c >> 5) == 6 ? 1 : (c >> 4) == 14 ? 2 : (c >> 3) == 30 ? 3 : 0;
    if (n == 0 || i + n >= s.size()) return false;
    for (std::size_t k = 1; k <= n; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 2) return false;
    i += n + 1;
  }
  return true;
}

std::string to_utf8(const std::string& s) {
  const bool valid = valid_utf8(s);
  if (valid) return s;
  std::string out;
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out.push_back(ch);
    } else {
      out.push_back(static_cast<char>(0xC0 | (c >> 6)));
      out.push_back(static_cast<char>(0x80 | (c & 0x3F)));
    }
  }
  return out;
}

std::string json_string(const std::string& s) { return nlohmann::json(to_utf8(s)).dump(); }

// A value as a JSON token: integers exact, doubles shortest round-trip, NaN/Inf as strings.
std::string json_number(const Value& v) {
  char buf[64];
  switch (v.kind) {
    case Value::Kind::kInt: return std::to_string(v.i);
    case Value::Kind::kUint: return std::to_string(v.u);
    case Value::Kind::kDouble: break;
  }
  if (std::isnan(v.d)) return "\"NaN\"";
  if (std::isinf(v.d)) return v.d > 0 ? "\"Infinity\"" : "\"-Infinity\"";
  auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v.d);
  std::string s(buf, p);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // stays a float in JSON
  return s;
}

nlohmann::json attribute_json(const AttributeValue& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v)) return *d;
  return to_utf8(std::get<std::string>(v));
}

nlohmann::json attributes_json(const Attributes& attributes) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& a : attributes) j[to_utf8(a.name)] = attribute_json(a.value);
  return j;
}

nlohmann::json choices_json(const std::vector<Choice>& choices) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& c : choices) j[std::to_string(c.value)] = to_utf8(c.name);
  return j;
}

nlohmann::json strings_json(const std::vector<std::string>& v) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& s : v) j.push_back(to_utf8(s));
  return j;
}

const char* object_name(AttributeObject o) {
  switch (o) {
    case AttributeObject::kNetwork: return "network";
    case AttributeObject::kNode: return "node";
    case AttributeObject::kMessage: return "message";
    case AttributeObject::kSignal: return "signal";
    case AttributeObject::kEnvVar: return "env_var";
    case AttributeObject::kNodeSignalRel: return "node_signal";
    case AttributeObject::kNodeMessageRel: return "node_message";
    case AttributeObject::kNodeEnvVarRel: return "node_env_var";
  }
  return "?";
}

const char* type_name(AttributeType t) {
  switch (t) {
    case AttributeType::kInt: return "INT";
    case AttributeType::kHex: return "HEX";
    case AttributeType::kFloat: return "FLOAT";
    case AttributeType::kString: return "STRING";
    case AttributeType::kEnum: return "ENUM";
  }
  return "?";
}

nlohmann::json dump_json(const Database& db) {
  using nlohmann::json;
  json j;
  j["version"] = to_utf8(db.version);
  j["comment"] = to_utf8(db.comment);
  if (db.baudrate) j["baudrate"] = *db.baudrate;
  j["nodes"] = json::array();
  for (const auto& n : db.nodes)
    j["nodes"].push_back({{"name", to_utf8(n.name)}, {"comment", to_utf8(n.comment)}, {"attributes", attributes_json(n.attributes)}});
  j["value_tables"] = json::object();
  for (const auto& t : db.value_tables) j["value_tables"][to_utf8(t.name)] = choices_json(t.choices);
  j["attribute_definitions"] = json::array();
  for (const auto& d : db.attribute_definitions) {
    json a{{"name", to_utf8(d.name)}, {"object", object_name(d.object)}, {"type", type_name(d.type)}};
    if (d.type == AttributeType::kEnum) a["values"] = strings_json(d.enum_values);
    else if (d.type != AttributeType::kString) a["range"] = {d.minimum, d.maximum};
    if (d.default_value) a["default"] = attribute_json(*d.default_value);
    j["attribute_definitions"].push_back(a);
  }
  j["attributes"] = attributes_json(db.attributes);
  j["messages"] = json::array();
  for (const auto& m : db.messages) {
    json jm{{"name", to_utf8(m.name)},
            {"id", m.id},
            {"extended", m.extended},
            {"length", m.length},
            {"is_fd", m.is_fd},
            {"brs", m.brs},
            {"format", m.format == FrameFormat::kFd ? "fd" : m.format == FrameFormat::kJ1939 ? "j1939" : "classic"},
            {"senders", strings_json(m.senders)},
            {"comment", to_utf8(m.comment)},
            {"attributes", attributes_json(m.attributes)}};
    if (m.cycle_time_ms) jm["cycle_time_ms"] = *m.cycle_time_ms;
    if (m.j1939) {
      jm["j1939"] = {{"pgn", m.j1939->pgn}, {"priority", m.j1939->priority}, {"source_address", m.j1939->source_address}};
      if (m.j1939->destination) jm["j1939"]["destination"] = *m.j1939->destination;
    }
    jm["signals"] = json::array();
    for (const auto& s : m.signals) {
      json js{{"name", to_utf8(s.name)},
              {"start_bit", s.start_bit},
              {"length", s.length},
              {"byte_order", s.byte_order == ByteOrder::kLittleEndian ? "little_endian" : "big_endian"},
              {"signed", s.is_signed},
              {"type", s.value_type == ValueType::kFloat32 ? "float" : s.value_type == ValueType::kFloat64 ? "double" : "integer"},
              {"factor", s.factor},
              {"offset", s.offset},
              {"minimum", s.minimum},
              {"maximum", s.maximum},
              {"unit", to_utf8(s.unit)},
              {"receivers", strings_json(s.receivers)},
              {"comment", to_utf8(s.comment)},
              {"choices", choices_json(s.choices)},
              {"attributes", attributes_json(s.attributes)},
              {"is_multiplexer", s.is_multiplexer}};
      if (s.initial_raw) js["initial_raw"] = *s.initial_raw;
      if (s.multiplexer >= 0) {
        js["multiplexer"] = to_utf8(m.signals[static_cast<std::size_t>(s.multiplexer)].name);
        json ranges = json::array();
        for (const auto& r : s.multiplexer_values) ranges.push_back({r.low, r.high});
        js["multiplexer_values"] = ranges;
      }
      jm["signals"].push_back(js);
    }
    jm["signal_groups"] = json::array();
    for (const auto& g : m.signal_groups)
      jm["signal_groups"].push_back({{"name", to_utf8(g.name)}, {"repetitions", g.repetitions}, {"signals", strings_json(g.signals)}});
    j["messages"].push_back(jm);
  }
  j["env_vars"] = json::array();
  for (const auto& e : db.env_vars) {
    json je{{"name", to_utf8(e.name)}, {"type", e.type}, {"minimum", e.minimum}, {"maximum", e.maximum},
            {"unit", to_utf8(e.unit)}, {"initial_value", e.initial_value}, {"id", e.id},
            {"access_type", to_utf8(e.access_type)}, {"access_nodes", strings_json(e.access_nodes)},
            {"comment", to_utf8(e.comment)}, {"choices", choices_json(e.choices)}, {"attributes", attributes_json(e.attributes)}};
    if (e.data_size) je["data_size"] = *e.data_size;
    j["env_vars"].push_back(je);
  }
  j["relation_attributes"] = json::array();
  for (const auto& r : db.relation_attributes) {
    json jr{{"name", to_utf8(r.name)}, {"relation", object_name(r.object)}, {"node", to_utf8(r.node)},
            {"value", attribute_json(r.value)}};
    if (r.object != AttributeObject::kNodeEnvVarRel) jr["message_id"] = r.message_id;
    if (r.object == AttributeObject::kNodeSignalRel) jr["signal"] = to_utf8(r.signal);
    if (r.object == AttributeObject::kNodeEnvVarRel) jr["env_var"] = to_utf8(r.env_var);
    j["relation_attributes"].push_back(jr);
  }
  return j;
}

// ---- check ------------------------------------------------------------------------------
int run_check(const std::vector<std::string>& files, const LoadFlags& flags, bool json) {
  int code = kExitSuccess;
  for (const auto& file : files) {
    auto db = load_file(file, {.strict = flags.strict, .lenient_ids = flags.lenient_ids});
    if (!db) {
      const ParseError& e = db.error();
      std::fprintf(stderr, "anglegw: dbc check: %s\n", e.to_string().c_str());
      const int c = e.line == 0 && e.message.rfind("cannot open", 0) == 0 ? kExitIoError : kExitBadData;
      if (code == kExitSuccess || c == kExitBadData) code = c;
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
  return code;
}

// ---- decode -----------------------------------------------------------------------------
std::string format_timestamp(std::int64_t ns) {
  const bool negative = ns < 0;
  const std::uint64_t a = negative ? 0 - static_cast<std::uint64_t>(ns) : static_cast<std::uint64_t>(ns);
  std::string frac = fmt::format("{:09d}", a % 1000000000u);
  while (frac.size() > 1 && frac.back() == '0') frac.pop_back();
  return fmt::format("{}{}.{}", negative ? "-" : "", a / 1000000000u, frac);
}

std::string to_hex(std::span<const std::uint8_t> data) {
  std::string s;
  for (auto b : data) s += fmt::format("{:02x}", b);
  return s;
}

int run_decode(const std::string& dbc_file, const std::string& log_file, const LoadFlags& flags, bool unknown) {
  const Database db = load_or_throw(dbc_file, flags);
  const Codec codec(db);
  protocol::CandumpReader reader = [&] {
    if (log_file.empty() || log_file == "-") {
      std::stringstream ss;
      ss << std::cin.rdbuf();
      return protocol::CandumpReader::from_string(ss.str(), "<stdin>", protocol::ReadMode::kSkipAndCount);
    }
    auto r = protocol::CandumpReader::open(log_file, protocol::ReadMode::kSkipAndCount);
    if (!r) throw CliError(kExitIoError, "dbc decode: " + r.error().message);
    return std::move(r).value();
  }();
  std::vector<DecodedSignal> out;
  protocol::LogRecord record;
  std::string line;
  while (true) {
    auto more = reader.next(record);
    if (!more) throw CliError(more.error().io ? kExitIoError : kExitBadData, "dbc decode: " + more.error().message);
    if (!more.value()) break;
    const protocol::Frame& f = record.frame;
    if (f.is_error() || f.is_rtr()) continue;
    line.clear();
    line += "{\"timestamp\": " + format_timestamp(f.timestamp_ns) + ", \"interface\": " +
            json_string(std::string(record.interface_name())) + ", \"id\": " + std::to_string(f.id) +
            ", \"extended\": " + (f.extended ? "true" : "false");
    const MessageCodec* mc = codec.find(f.id, f.extended);
    if (!mc) {
      if (unknown) std::printf("%s, \"unknown\": true, \"data\": \"%s\"}\n", line.c_str(), to_hex(f.payload()).c_str());
      continue;
    }
    const Message& m = mc->message();
    out.resize(mc->signal_count());
    const DecodeResult r = mc->decode(f.payload(), out);
    line += ", \"message\": " + json_string(m.name) + ", \"signals\": {";
    std::string choices;
    bool first = true;
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (!out[i].present) continue;
      const Signal& s = m.signals[i];
      line += (first ? "" : ", ") + json_string(s.name) + ": " + json_number(out[i].physical);
      first = false;
      if (!s.choices.empty() && out[i].raw.kind != Value::Kind::kDouble) {
        if (const std::string* name = s.choice_name(out[i].raw.i))
          choices += (choices.empty() ? "" : ", ") + json_string(s.name) + ": " + json_string(*name);
      }
    }
    line += "}, \"choices\": {" + choices + "}";
    if (r.flags & kDecodeShortFrame) line += ", \"short_frame\": true";
    if (r.flags & kDecodeUnknownMultiplexer) line += ", \"unknown_multiplexer\": true";
    line += "}\n";
    std::fputs(line.c_str(), stdout);
  }
  if (reader.malformed_lines() > 0) {
    for (const auto& e : reader.first_errors()) std::fprintf(stderr, "anglegw: dbc decode: %s\n", e.c_str());
    std::fprintf(stderr, "anglegw: dbc decode: %zu malformed lines skipped\n", reader.malformed_lines());
    return kExitBadData;
  }
  return kExitSuccess;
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

int run_encode(const std::string& dbc_file, const std::string& message, const std::vector<std::string>& assignments,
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
  if (!mc) throw CliError(kExitUsage, "dbc encode: no message " + message + " in " + dbc_file);
  const Message& m = mc->message();
  std::vector<EncodeValue> values(mc->signal_count());
  for (const auto& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0) throw CliError(kExitUsage, "dbc encode: expected SIGNAL=VALUE, got '" + a + "'");
    const std::string name = a.substr(0, eq);
    const std::string text = a.substr(eq + 1);
    const std::int32_t idx = m.find_signal(name);
    if (idx < 0) throw CliError(kExitUsage, "dbc encode: message " + m.name + " has no signal " + name);
    const Signal& s = m.signals[static_cast<std::size_t>(idx)];
    Value v;
    if (parse_number(text, v)) {
      values[static_cast<std::size_t>(idx)] = EncodeValue::physical(v);
    } else if (auto c = s.choice_value(text)) {
      values[static_cast<std::size_t>(idx)] = EncodeValue::raw(Value::from_int(*c));
    } else {
      throw CliError(kExitBadData, "dbc encode: '" + text + "' is neither a number nor a choice of " + name);
    }
  }
  EncodeOptions options;
  if (eflags.range == "clamp") options.range = RangePolicy::kClamp;
  else if (eflags.range == "wrap") options.range = RangePolicy::kWrap;
  else if (eflags.range != "error") throw CliError(kExitUsage, "dbc encode: --range must be error, clamp or wrap");
  options.missing = eflags.fill ? MissingPolicy::kStartValue : MissingPolicy::kError;
  options.check_physical_range = !eflags.no_physical_range;
  protocol::Frame frame;
  frame.id = m.id;
  frame.extended = m.extended;
  frame.length = static_cast<std::uint8_t>(m.is_fd ? protocol::fd_length_for(m.length) : std::min<std::uint32_t>(m.length, 8));
  if (m.is_fd) frame.flags = static_cast<std::uint8_t>(protocol::kFlagFd | (m.brs ? protocol::kFlagBrs : 0));
  if (!m.is_fd && m.length > 8) throw CliError(kExitBadData, "dbc encode: classic message " + m.name + " longer than 8 bytes");
  const EncodeResult r = mc->encode(values, std::span<std::uint8_t>(frame.data.data(), std::max<std::size_t>(m.length, frame.length)), options);
  if (!r.ok()) {
    const std::string sig = r.signal >= 0 ? m.signals[static_cast<std::size_t>(r.signal)].name : std::string("-");
    throw CliError(kExitBadData, fmt::format("dbc encode: {}: {}", sig, to_string(r.status)));
  }
  std::array<char, protocol::kMaxCandumpLineLength + 1> buf{};
  const std::size_t n = protocol::format_candump_frame(frame, buf);
  std::printf("%.*s\n", static_cast<int>(n), buf.data());
  return kExitSuccess;
}

// ---- doc --------------------------------------------------------------------------------
std::string md(const std::string& s) {
  std::string out;
  for (char c : to_utf8(s)) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += "<br>";
    else if (c != '\r') out.push_back(c);
  }
  return out;
}

std::string num(double d) { return json_number(Value::from_double(d)).substr(0); }
std::string short_num(double d) {
  std::string s = num(d);
  if (s.size() > 2 && s.compare(s.size() - 2, 2, ".0") == 0) s.resize(s.size() - 2);
  return s;
}

int run_doc(const std::string& dbc_file, const LoadFlags& flags) {
  const Database db = load_or_throw(dbc_file, flags);
  std::string o;
  o += "# " + md(std::filesystem::path(dbc_file).filename().string()) + "\n\n";
  if (!db.version.empty()) o += "Version: " + md(db.version) + "\n\n";
  if (!db.comment.empty()) o += md(db.comment) + "\n\n";
  o += fmt::format("{} messages, {} signals", db.messages.size(), db.signal_count());
  if (db.baudrate) o += fmt::format(", {} bit/s", *db.baudrate);
  o += ".\n\n";
  if (!db.nodes.empty()) {
    o += "## Nodes\n\n| node | comment |\n|---|---|\n";
    for (const auto& n : db.nodes) o += "| " + md(n.name) + " | " + md(n.comment) + " |\n";
    o += "\n";
  }
  for (const auto& m : db.messages) {
    o += fmt::format("## {} (0x{:X}{})\n\n", md(m.name), m.id, m.extended ? ", extended" : "");
    o += fmt::format("{} bytes, {}", m.length, m.is_fd ? (m.brs ? "CAN FD with BRS" : "CAN FD") : "classic CAN");
    if (!m.senders.empty()) {
      std::string s;
      for (const auto& x : m.senders) s += (s.empty() ? "" : ", ") + md(x);
      o += ", sent by " + s;
    }
    if (m.cycle_time_ms) o += fmt::format(", cycle {} ms", *m.cycle_time_ms);
    if (m.j1939) o += fmt::format(", J1939 PGN 0x{:X}", m.j1939->pgn);
    o += ".\n\n";
    if (!m.comment.empty()) o += md(m.comment) + "\n\n";
    if (m.signals.empty()) continue;
    o += "| signal | bits | byte order | type | factor | offset | range | unit | choices | comment |\n";
    o += "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& s : m.signals) {
      std::string name = md(s.name);
      if (s.is_multiplexer) name += " (multiplexer)";
      if (s.multiplexer >= 0) {
        std::string vals;
        for (const auto& r : s.multiplexer_values)
          vals += (vals.empty() ? "" : ",") + (r.low == r.high ? std::to_string(r.low) : fmt::format("{}-{}", r.low, r.high));
        name += " [" + md(m.signals[static_cast<std::size_t>(s.multiplexer)].name) + "=" + vals + "]";
      }
      const char* type = s.value_type == ValueType::kFloat32 ? "float" : s.value_type == ValueType::kFloat64 ? "double"
                         : s.is_signed ? "signed" : "unsigned";
      std::string choices;
      for (const auto& c : s.choices) choices += (choices.empty() ? "" : "<br>") + std::to_string(c.value) + " = " + md(c.name);
      o += fmt::format("| {} | {}\\|{} | {} | {} | {} | {} | {} | {} | {} | {} |\n", name, s.start_bit, s.length,
                       s.byte_order == ByteOrder::kLittleEndian ? "Intel" : "Motorola", type, short_num(s.factor),
                       short_num(s.offset), s.has_range() ? "[" + short_num(s.minimum) + ", " + short_num(s.maximum) + "]" : "",
                       md(s.unit), choices, md(s.comment));
    }
    o += "\n";
  }
  std::fputs(o.c_str(), stdout);
  return kExitSuccess;
}

void register_dbc(CLI::App& app, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("dbc", "Check, dump, decode with, encode with and document DBC files");
  cmd->require_subcommand(1);

  auto check_flags = std::make_shared<LoadFlags>();
  auto check_files = std::make_shared<std::vector<std::string>>();
  auto check_json = std::make_shared<bool>(false);
  CLI::App* check = cmd->add_subcommand("check", "Parse DBC files; print message/signal counts and warnings (exit 1 on a bad file)");
  check->add_option("FILE", *check_files, "DBC files")->required();
  add_load_flags(check, check_flags);
  check->add_flag("--json", *check_json, "One JSON object per file");
  check->callback([=, &exit_code] { exit_code = run_check(*check_files, *check_flags, *check_json); });

  auto dump_flags = std::make_shared<LoadFlags>();
  auto dump_file = std::make_shared<std::string>();
  CLI::App* dump = cmd->add_subcommand("dump", "Print the DBC model as JSON");
  dump->add_option("FILE", *dump_file, "DBC file")->required();
  add_load_flags(dump, dump_flags);
  dump->callback([=, &exit_code] {
    const Database db = load_or_throw(*dump_file, *dump_flags);
    std::printf("%s\n", dump_json(db).dump(2).c_str());
    exit_code = kExitSuccess;
  });

  auto dec_flags = std::make_shared<LoadFlags>();
  auto dec_file = std::make_shared<std::string>();
  auto dec_log = std::make_shared<std::string>();
  auto dec_unknown = std::make_shared<bool>(false);
  CLI::App* decode = cmd->add_subcommand("decode", "Decode candump log lines (file or stdin) to JSON lines");
  decode->add_option("FILE", *dec_file, "DBC file")->required();
  decode->add_option("LOG", *dec_log, "candump -l log (default: stdin)");
  decode->add_flag("--unknown", *dec_unknown, "Report frames with unknown ids instead of skipping them");
  add_load_flags(decode, dec_flags);
  decode->callback([=, &exit_code] { exit_code = run_decode(*dec_file, *dec_log, *dec_flags, *dec_unknown); });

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
  encode->callback([=, &exit_code] { exit_code = run_encode(*enc_file, *enc_message, *enc_values, *enc_flags, *enc_eflags); });

  auto doc_flags = std::make_shared<LoadFlags>();
  auto doc_file = std::make_shared<std::string>();
  CLI::App* doc = cmd->add_subcommand("doc", "Print the database as Markdown (a table per message)");
  doc->add_option("FILE", *doc_file, "DBC file")->required();
  add_load_flags(doc, doc_flags);
  doc->callback([=, &exit_code] { exit_code = run_doc(*doc_file, *doc_flags); });
}

const CommandRegistration registration(20, &register_dbc);

}  // namespace
}  // namespace anglegw::cli
