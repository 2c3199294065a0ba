// The DBC model as JSON (`anglegw dbc dump`) and the JSON tokens of decoded values.

#include <charconv>
#include <cmath>

#include <nlohmann/json.hpp>

#include "anglegw/dbc/export.hpp"

namespace anglegw::dbc {
namespace {

bool valid_utf8(std::string_view s) {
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

}  // namespace

std::string to_utf8(std::string_view s) {
  if (valid_utf8(s)) return std::string(s);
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

std::string json_string(std::string_view s) { return nlohmann::json(to_utf8(s)).dump(); }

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

namespace {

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

nlohmann::json model_json(const Database& db) {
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

}  // namespace

std::string dump_json(const Database& db, int indent) { return model_json(db).dump(indent); }

}  // namespace anglegw::dbc
