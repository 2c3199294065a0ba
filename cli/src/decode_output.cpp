// dbc decode's JSON-lines and CSV writers.

#include "decode_output.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <string>
#include <string_view>

#include "anglegw/dbc/export.hpp"
#include "command_registry.hpp"

namespace anglegw::cli {
namespace {

using dbc::DecodedSignal;
using dbc::MessageCodec;
using dbc::Value;

constexpr std::size_t kFlushAt = 256 * 1024;

void append_int(std::string& out, std::int64_t v) {
  char buf[24];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, end);
}

void append_uint(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, end);
}

// As dbc::json_number(): integers exact, doubles shortest round-trip and always with a '.', 'e'
// or 'n'. Non-finite values: JSON's quoted names, or CSV's bare ones.
void append_number(std::string& out, const Value& v, bool csv) {
  switch (v.kind) {
    case Value::Kind::kInt: return append_int(out, v.i);
    case Value::Kind::kUint: return append_uint(out, v.u);
    case Value::Kind::kDouble: break;
  }
  if (std::isnan(v.d)) {
    out += csv ? "NaN" : "\"NaN\"";
    return;
  }
  if (std::isinf(v.d)) {
    out += v.d > 0 ? (csv ? "inf" : "\"Infinity\"") : (csv ? "-inf" : "\"-Infinity\"");
    return;
  }
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v.d);
  const std::string_view text(buf, static_cast<std::size_t>(end - buf));
  out += text;
  if (text.find_first_of(".eEn") == std::string_view::npos) out += ".0";  // stays a float
}

// Seconds with the fraction's trailing zeros dropped ("1700000000.1234", "5.0").
void append_timestamp(std::string& out, std::int64_t ns) {
  const bool negative = ns < 0;
  const std::uint64_t a = negative ? 0 - static_cast<std::uint64_t>(ns) : static_cast<std::uint64_t>(ns);
  if (negative) out += '-';
  append_uint(out, a / 1'000'000'000u);
  out += '.';
  char frac[9];
  std::uint64_t f = a % 1'000'000'000u;
  for (int i = 8; i >= 0; --i, f /= 10) frac[i] = static_cast<char>('0' + f % 10);
  std::size_t n = 9;
  while (n > 1 && frac[n - 1] == '0') --n;
  out.append(frac, n);
}

// The text of one message prepared once: its JSON pieces and its choice names.
struct MessageText {
  std::string prefix;                                       // , "message": "NAME", "signals": {
  std::vector<std::string> keys;                            // "SIGNAL": per signal
  std::vector<std::vector<std::string>> choices;            // per signal: quoted names in choice order
};

class Buffered : public DecodeOutput {
 public:
  explicit Buffered(std::FILE* out) : out_(out) { text_.reserve(kFlushAt + 4096); }
  void finish() override {
    write_out();
    if (std::fflush(out_) != 0) throw CliError(stdout_write_error(errno, "dbc decode"));
  }

 protected:
  void maybe_flush() {
    if (text_.size() >= kFlushAt) write_out();
  }
  void write_out() {
    if (!text_.empty() && std::fwrite(text_.data(), 1, text_.size(), out_) != text_.size())
      throw CliError(stdout_write_error(errno, "dbc decode"));
    text_.clear();
  }
  // The interface as JSON (or CSV) text, kept for the next frame of the same interface.
  const std::string& interface_text(std::string_view name, bool csv) {
    if (name != last_interface_ || interface_text_.empty()) {
      last_interface_.assign(name);
      interface_text_ = csv ? csv_field(name) : dbc::json_string(name);
    }
    return interface_text_;
  }
  static std::string csv_field(std::string_view text) {
    if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
    std::string quoted = "\"";
    for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  }

  std::FILE* out_;
  std::string text_;
  std::vector<DecodedSignal> decoded_;

 private:
  std::string last_interface_;
  std::string interface_text_;
};

class JsonOutput final : public Buffered {
 public:
  JsonOutput(const dbc::Codec& codec, bool unknown, std::FILE* out)
      : Buffered(out), codec_(codec), unknown_(unknown), texts_(codec.messages().size()) {}

  void frame(const protocol::LogRecord& record) override {
    const protocol::Frame& f = record.frame;
    if (f.is_error() || f.is_rtr()) return;
    const MessageCodec* mc = codec_.find(f.id, f.extended);
    if (mc == nullptr && !unknown_) return;
    std::string& t = text_;
    t += "{\"timestamp\": ";
    append_timestamp(t, f.timestamp_ns);
    t += ", \"interface\": ";
    t += interface_text(record.interface_name(), false);
    t += ", \"id\": ";
    append_uint(t, f.id);
    t += f.extended ? ", \"extended\": true" : ", \"extended\": false";
    if (mc == nullptr) {
      static constexpr char kHex[] = "0123456789abcdef";
      t += ", \"unknown\": true, \"data\": \"";
      for (std::uint8_t b : f.payload()) {
        t += kHex[b >> 4];
        t += kHex[b & 0xF];
      }
      t += "\"}\n";
      maybe_flush();
      return;
    }
    const MessageText& m = text_of(*mc);
    const dbc::Message& message = mc->message();
    if (decoded_.size() < mc->signal_count()) decoded_.resize(mc->signal_count());
    const dbc::DecodeResult r = mc->decode(f.payload(), decoded_);
    t += m.prefix;
    choices_.clear();
    bool first = true;
    for (std::size_t i = 0; i < mc->signal_count(); ++i) {
      const DecodedSignal& s = decoded_[i];
      if (!s.present) continue;
      if (!first) t += ", ";
      first = false;
      t += m.keys[i];
      append_number(t, s.physical, false);
      if (!m.choices[i].empty() && s.raw.kind != Value::Kind::kDouble) {
        const auto& list = message.signals[i].choices;
        const auto it = std::lower_bound(list.begin(), list.end(), s.raw.i,
                                         [](const dbc::Choice& c, std::int64_t v) { return c.value < v; });
        if (it != list.end() && it->value == s.raw.i) {
          if (!choices_.empty()) choices_ += ", ";
          choices_ += m.keys[i];
          choices_ += m.choices[i][static_cast<std::size_t>(it - list.begin())];
        }
      }
    }
    t += "}, \"choices\": {";
    t += choices_;
    t += '}';
    if ((r.flags & dbc::kDecodeShortFrame) != 0) t += ", \"short_frame\": true";
    if ((r.flags & dbc::kDecodeUnknownMultiplexer) != 0) t += ", \"unknown_multiplexer\": true";
    t += "}\n";
    maybe_flush();
  }

 private:
  const MessageText& text_of(const MessageCodec& mc) {
    MessageText& m = texts_[static_cast<std::size_t>(&mc - codec_.messages().data())];
    if (m.prefix.empty()) {
      const dbc::Message& message = mc.message();
      m.prefix = ", \"message\": " + dbc::json_string(message.name) + ", \"signals\": {";
      for (const dbc::Signal& s : message.signals) {
        m.keys.push_back(dbc::json_string(s.name) + ": ");
        std::vector<std::string> names;
        for (const dbc::Choice& c : s.choices) names.push_back(dbc::json_string(c.name));
        m.choices.push_back(std::move(names));
      }
    }
    return m;
  }

  const dbc::Codec& codec_;
  bool unknown_;
  std::vector<MessageText> texts_;
  std::string choices_;
};

class CsvOutput final : public Buffered {
 public:
  CsvOutput(const dbc::Codec& codec, std::vector<const MessageCodec*> messages, std::FILE* out)
      : Buffered(out), codec_(codec), layouts_(codec.messages().size()) {
    // A signal's column: its name, or MESSAGE.SIGNAL where selected messages share the name.
    std::map<std::string, int> uses;
    for (const MessageCodec* mc : messages)
      for (const dbc::Signal& s : mc->message().signals) ++uses[s.name];
    std::string& header = text_;
    header = "timestamp,interface,id,message";
    for (const MessageCodec* mc : messages) {
      Layout& layout = layouts_[index_of(*mc)];
      layout.selected = true;
      layout.name = csv_field(dbc::to_utf8(mc->message().name));
      for (std::size_t i = 0; i < mc->message().signals.size(); ++i) {
        const dbc::Signal& s = mc->message().signals[i];
        const std::string column = uses[s.name] > 1 ? mc->message().name + "." + s.name : s.name;
        header += ',';
        header += csv_field(dbc::to_utf8(column));
        layout.columns.emplace_back(columns_++, i);
      }
    }
    header += '\n';
  }

  void frame(const protocol::LogRecord& record) override {
    const protocol::Frame& f = record.frame;
    if (f.is_error() || f.is_rtr()) return;
    const MessageCodec* mc = codec_.find(f.id, f.extended);
    if (mc == nullptr) return;
    const Layout& layout = layouts_[index_of(*mc)];
    if (!layout.selected) return;
    if (decoded_.size() < mc->signal_count()) decoded_.resize(mc->signal_count());
    (void)mc->decode(f.payload(), decoded_);
    std::string& t = text_;
    append_timestamp(t, f.timestamp_ns);
    t += ',';
    t += interface_text(record.interface_name(), true);
    t += ',';
    append_uint(t, f.id);
    t += ',';
    t += layout.name;
    std::size_t column = 0;
    for (const auto& [at, signal] : layout.columns) {
      for (; column <= at; ++column) t += ',';
      if (decoded_[signal].present) append_number(t, decoded_[signal].physical, true);
    }
    for (; column < columns_; ++column) t += ',';
    t += '\n';
    maybe_flush();
  }

 private:
  struct Layout {
    bool selected = false;
    std::string name;
    std::vector<std::pair<std::size_t, std::size_t>> columns;  // (column, signal index), ascending
  };
  std::size_t index_of(const MessageCodec& mc) const { return static_cast<std::size_t>(&mc - codec_.messages().data()); }

  const dbc::Codec& codec_;
  std::vector<Layout> layouts_;
  std::size_t columns_ = 0;
};

}  // namespace

std::unique_ptr<DecodeOutput> make_json_output(const dbc::Codec& codec, bool unknown, std::FILE* out) {
  return std::make_unique<JsonOutput>(codec, unknown, out);
}

std::unique_ptr<DecodeOutput> make_csv_output(const dbc::Codec& codec, std::vector<const MessageCodec*> messages,
                                              std::FILE* out) {
  return std::make_unique<CsvOutput>(codec, std::move(messages), out);
}

}  // namespace anglegw::cli
