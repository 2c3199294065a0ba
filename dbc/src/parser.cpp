// DBC parser: statements in any order; references (CM_, BA_, VAL_, SIG_VALTYPE_, SG_MUL_VAL_,
// SIG_GROUP_, BO_TX_BU_) are collected with their locations and resolved after the whole file
// has been read, then the model is checked.

#include "anglegw/dbc/parser.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <unordered_map>

#include "anglegw/common/regular_file.hpp"
#include "lexer.hpp"

namespace anglegw::dbc {
namespace {

using detail::LexError;
using detail::Lexer;
using detail::Token;
using detail::TokenKind;

struct Location {
  std::uint32_t line = 0;
  std::uint32_t column = 0;
};
Location at(const Token& t) { return {t.line, t.column}; }

// Raised to abort parsing; turned into a ParseError by parse_string.
struct Failure {
  Location where;
  std::string message;
};

constexpr std::array<std::string_view, 13> kSkippedKeywords{
    "CAT_DEF_", "CAT_",       "FILTER",        "SGTYPE_VAL_", "BA_DEF_SGTYPE_", "BA_SGTYPE_", "SIG_TYPE_REF_",
    "SIGTYPE_VALTYPE_", "EV_DATA_", "NS_DESC_", "BU_SG_REL_", "BU_EV_REL_", "BU_BO_REL_"};
constexpr std::array<std::string_view, 23> kKeywords{
    "VERSION",      "NS_",          "BS_",     "BU_",           "VAL_TABLE_",  "BO_",      "SG_",     "BO_TX_BU_",
    "EV_",          "ENVVAR_DATA_", "SGTYPE_", "CM_",           "BA_DEF_",     "BA_DEF_DEF_", "BA_",   "BA_DEF_REL_",
    "BA_DEF_DEF_REL_", "BA_REL_",   "VAL_",    "SIG_GROUP_",    "SIG_VALTYPE_", "SG_MUL_VAL_", "SIG_TYPE_REF_"};

bool is_keyword(std::string_view s) {
  return std::find(kKeywords.begin(), kKeywords.end(), s) != kKeywords.end() ||
         std::find(kSkippedKeywords.begin(), kSkippedKeywords.end(), s) != kSkippedKeywords.end();
}

std::string describe(const Token& t) {
  switch (t.kind) {
    case TokenKind::kEnd: return "end of file";
    case TokenKind::kString: {
      std::string s(t.text.substr(0, 40));
      return "string \"" + s + (t.text.size() > 40 ? "...\"" : "\"");
    }
    case TokenKind::kNumber: return "number '" + std::string(t.text) + "'";
    case TokenKind::kIdent: return "'" + std::string(t.text.substr(0, 60)) + "'";
    case TokenKind::kPunct: {
      const auto c = static_cast<unsigned char>(t.text[0]);
      if (c < 0x20 || c >= 0x7F) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "byte 0x%02X", c);
        return buf;
      }
      return "'" + std::string(t.text) + "'";
    }
  }
  return "token";
}

// Deferred references.
struct PendingComment {
  Location where;
  int kind = 0;  // 0 network, 1 node, 2 message, 3 signal, 4 env var
  std::string object;
  std::uint64_t message_id = 0;
  std::string text;
};
struct PendingAttribute {
  Location where;
  AttributeObject object = AttributeObject::kNetwork;
  std::string name;
  std::string target;  // node, env var or signal name
  std::uint64_t message_id = 0;
  Token value;          // number or string
  std::string string_value;
};
struct PendingDefault {
  Location where;
  std::string name;
  bool relation = false;
  Token value;
  std::string string_value;
};
struct PendingChoices {
  Location where;
  bool env_var = false;
  std::string object;  // signal or env var
  std::uint64_t message_id = 0;
  std::vector<Choice> choices;
  std::string table;  // VAL_ id sig TableName;
};
struct PendingValType {
  Location where;
  std::uint64_t message_id = 0;
  std::string signal;
  std::uint32_t type = 0;
};
struct PendingMuxVal {
  Location where;
  std::uint64_t message_id = 0;
  std::string signal;
  std::string multiplexer;
  std::vector<MuxRange> ranges;
};
struct PendingGroup {
  Location where;
  std::uint64_t message_id = 0;
  SignalGroup group;
};
struct PendingSenders {
  Location where;
  std::uint64_t message_id = 0;
  std::vector<std::string> senders;
};
struct PendingEnvData {
  Location where;
  std::string name;
  std::uint32_t size = 0;
};
struct RawSignalInfo {
  Location where;
  char mux_kind = 0;  // 0 none, 'M' multiplexor, 'm' muxed, 'B' both (mNM)
  std::uint64_t mux_value = 0;
};
struct RawMessage {
  Location where;
  std::uint64_t dbc_id = 0;
  Message message;
  std::vector<RawSignalInfo> info;
};

class Parser {
 public:
  Parser(std::string_view text, const ParseOptions& options, std::string_view file)
      : lexer_(text), options_(options), file_(file) {}

  Database run();

 private:
  // token stream
  const Token& peek() {
    if (!has_peek_) {
      peeked_ = lexer_.next();
      has_peek_ = true;
    }
    return peeked_;
  }
  Token next() {
    if (has_peek_) {
      has_peek_ = false;
      last_ = peeked_;
    } else {
      last_ = lexer_.next();
    }
    return last_;
  }
  [[noreturn]] void fail(const Token& t, const std::string& expected) {
    throw Failure{at(t), "expected " + expected + ", found " + describe(t)};
  }
  [[noreturn]] void fail_at(Location where, std::string message) { throw Failure{where, std::move(message)}; }
  void expect_punct(char c, std::string_view context) {
    Token t = next();
    if (!t.is_punct(c)) fail(t, std::string("'") + c + "' " + std::string(context));
  }
  bool accept_punct(char c) {
    if (peek().is_punct(c)) {
      next();
      return true;
    }
    return false;
  }
  std::string expect_ident(std::string_view what) {
    Token t = next();
    if (t.kind != TokenKind::kIdent) fail(t, std::string(what));
    return std::string(t.text);
  }
  std::string expect_string(std::string_view what) {
    Token t = next();
    if (t.kind != TokenKind::kString) fail(t, std::string(what));
    return t.escaped ? detail::unescape(t.text) : std::string(t.text);
  }
  Token expect_number_token(std::string_view what) {
    Token t = next();
    if (t.kind != TokenKind::kNumber) fail(t, std::string(what));
    return t;
  }
  // Any number token as a double (hex as integer; overflow gives +-inf as strtod does).
  double number_value(const Token& t) {
    std::string_view s = t.text;
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) return static_cast<double>(uint_value(t));
    double v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (p != s.data() + s.size() || ec == std::errc::invalid_argument)
      fail_at(at(t), "bad number '" + std::string(t.text) + "'");
    if (ec == std::errc::result_out_of_range) v = std::strtod(std::string(s).c_str(), nullptr);
    return v;
  }
  double expect_double(std::string_view what) { return number_value(expect_number_token(what)); }
  std::uint64_t uint_value(const Token& t) {
    std::string_view s = t.text;
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    int base = 10;
    if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
      s.remove_prefix(2);
      base = 16;
    }
    std::uint64_t v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
    if (ec == std::errc() && p == s.data() + s.size()) return v;
    // An integral float literal such as 8.0 or 1E+3.
    double d = 0;
    auto [p2, ec2] = std::from_chars(s.data(), s.data() + s.size(), d);
    if (ec2 == std::errc() && p2 == s.data() + s.size() && d >= 0 && d < 18446744073709551616.0 &&
        std::floor(d) == d)
      return static_cast<std::uint64_t>(d);
    fail_at(at(t), "expected a non-negative integer, found number '" + std::string(t.text) + "'");
  }
  std::uint64_t expect_uint(std::string_view what) { return uint_value(expect_number_token(what)); }
  std::uint32_t expect_u32(std::string_view what) {
    Token t = expect_number_token(what);
    std::uint64_t v = uint_value(t);
    if (v > 0xFFFFFFFFu) fail_at(at(t), "number '" + std::string(t.text) + "' out of range for " + std::string(what));
    return static_cast<std::uint32_t>(v);
  }
  // A signed integer (choice values): int64, or a uint64 bit pattern above INT64_MAX.
  std::int64_t int_value(const Token& t) {
    std::string_view s = t.text;
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    std::int64_t v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec == std::errc() && p == s.data() + s.size()) return v;
    if (!s.empty() && s[0] != '-') return static_cast<std::int64_t>(uint_value(t));
    double d = 0;
    auto [p2, ec2] = std::from_chars(s.data(), s.data() + s.size(), d);
    if (ec2 == std::errc() && p2 == s.data() + s.size() && std::floor(d) == d && d >= -9223372036854775808.0)
      return static_cast<std::int64_t>(d);
    fail_at(at(t), "expected an integer, found number '" + std::string(t.text) + "'");
  }

  void warn(Location where, std::string message) {
    db_.warnings.push_back({std::string(file_), where.line, where.column, std::move(message)});
  }
  // A check that is an error with --strict and a warning otherwise.
  void check(Location where, std::string message) {
    if (options_.strict) fail_at(where, message + " (an error with strict checking)");
    warn(where, std::move(message));
  }

  void skip_statement(const Token& keyword) {
    while (true) {
      Token t = next();
      if (t.kind == TokenKind::kEnd) fail_at(at(keyword), "unterminated " + std::string(keyword.text) + " statement: expected ';' before end of file");
      if (t.is_punct(';')) return;
    }
  }

  void parse_statement(const Token& keyword);
  void parse_ns();
  void parse_bs();
  void parse_bu();
  void parse_val_table();
  void parse_bo(const Token& keyword);
  void parse_sg(RawMessage& message, const Token& keyword);
  void parse_bo_tx_bu(const Token& keyword);
  void parse_ev(const Token& keyword);
  void parse_envvar_data(const Token& keyword);
  void parse_cm(const Token& keyword);
  void parse_ba_def(const Token& keyword, bool relation);
  void parse_ba_def_def(const Token& keyword, bool relation);
  void parse_ba(const Token& keyword);
  void parse_ba_rel(const Token& keyword);
  void parse_val(const Token& keyword);
  void parse_sig_group(const Token& keyword);
  void parse_sig_valtype(const Token& keyword);
  void parse_sg_mul_val(const Token& keyword);
  std::vector<Choice> parse_choice_list();
  std::pair<Token, std::string> parse_attribute_value_token();

  void resolve();
  RawMessage* find_raw(std::uint64_t dbc_id);
  Signal* find_signal(std::uint64_t dbc_id, std::string_view name, RawMessage** message_out = nullptr);
  AttributeValue convert_value(const AttributeDefinition* def, const Token& t, const std::string& s, Location where);
  void resolve_mux(RawMessage& raw);
  void check_message(RawMessage& raw);
  void derive_properties(Message& m);

  Lexer lexer_;
  ParseOptions options_;
  std::string_view file_;
  Token peeked_;
  Token last_;
  bool has_peek_ = false;
  Database db_;

  std::vector<RawMessage> raw_messages_;
  std::unordered_map<std::uint64_t, std::size_t> message_by_id_;
  std::vector<PendingComment> comments_;
  std::vector<PendingAttribute> attributes_;
  std::vector<PendingDefault> defaults_;
  std::vector<PendingChoices> choices_;
  std::vector<PendingValType> valtypes_;
  std::vector<PendingMuxVal> muxvals_;
  std::vector<PendingGroup> groups_;
  std::vector<PendingSenders> senders_;
  std::vector<PendingEnvData> envdata_;
  std::vector<Location> env_locations_;
  std::set<std::string> skipped_notes_;
};

Database Parser::run() {
  while (true) {
    Token t = next();
    if (t.kind == TokenKind::kEnd) break;
    if (t.kind != TokenKind::kIdent) fail(t, "a keyword such as BO_, SG_, CM_ or BA_");
    parse_statement(t);
  }
  resolve();
  return std::move(db_);
}

void Parser::parse_statement(const Token& k) {
  const std::string_view s = k.text;
  if (s == "VERSION") {
    db_.version = expect_string("a version string after VERSION");
  } else if (s == "NS_") {
    parse_ns();
  } else if (s == "BS_") {
    parse_bs();
  } else if (s == "BU_") {
    parse_bu();
  } else if (s == "VAL_TABLE_") {
    parse_val_table();
  } else if (s == "BO_") {
    parse_bo(k);
  } else if (s == "SG_") {
    fail_at(at(k), "SG_ outside of a message: expected BO_ before it");
  } else if (s == "BO_TX_BU_") {
    parse_bo_tx_bu(k);
  } else if (s == "EV_") {
    parse_ev(k);
  } else if (s == "ENVVAR_DATA_") {
    parse_envvar_data(k);
  } else if (s == "CM_") {
    parse_cm(k);
  } else if (s == "BA_DEF_") {
    parse_ba_def(k, false);
  } else if (s == "BA_DEF_REL_") {
    parse_ba_def(k, true);
  } else if (s == "BA_DEF_DEF_") {
    parse_ba_def_def(k, false);
  } else if (s == "BA_DEF_DEF_REL_") {
    parse_ba_def_def(k, true);
  } else if (s == "BA_") {
    parse_ba(k);
  } else if (s == "BA_REL_") {
    parse_ba_rel(k);
  } else if (s == "VAL_") {
    parse_val(k);
  } else if (s == "SIG_GROUP_") {
    parse_sig_group(k);
  } else if (s == "SIG_VALTYPE_") {
    parse_sig_valtype(k);
  } else if (s == "SG_MUL_VAL_") {
    parse_sg_mul_val(k);
  } else if (s == "SGTYPE_" ||
             std::find(kSkippedKeywords.begin(), kSkippedKeywords.end(), s) != kSkippedKeywords.end()) {
    if (skipped_notes_.insert(std::string(s)).second)
      warn(at(k), "note: " + std::string(s) + " statements are not used and were skipped");
    skip_statement(k);
  } else {
    fail_at(at(k), "unknown keyword '" + std::string(s.substr(0, 60)) + "'");
  }
}

void Parser::parse_ns() {
  expect_punct(':', "after NS_");
  while (true) {
    const Token& t = peek();
    if (t.kind != TokenKind::kIdent) return;
    const std::string_view s = t.text;
    if (s == "BS_" || s == "BU_" || s == "BO_" || s == "VERSION" || s == "NS_" || s == "SG_") return;
    if (t.column == 1 && is_keyword(s)) {
      // A statement keyword at the start of a line has its content on the same line; an NS_
      // entry stands alone.
      Token kw = next();
      const Token& after = peek();
      if (after.kind != TokenKind::kEnd && after.line == kw.line) {
        parse_statement(kw);
        // parse_statement consumed a statement: NS_ is over.
        return;
      }
      db_.new_symbols.emplace_back(kw.text);
      continue;
    }
    db_.new_symbols.emplace_back(next().text);
  }
}

void Parser::parse_bs() {
  expect_punct(':', "after BS_");
  if (peek().kind == TokenKind::kNumber) {
    db_.baudrate = expect_u32("a baud rate");
    if (accept_punct(':')) {
      expect_uint("BTR1");
      expect_punct(',', "between BTR1 and BTR2");
      expect_uint("BTR2");
    }
  }
}

void Parser::parse_bu() {
  expect_punct(':', "after BU_");
  while (peek().kind == TokenKind::kIdent && !is_keyword(peek().text)) {
    Node n;
    n.name = std::string(next().text);
    db_.nodes.push_back(std::move(n));
  }
}

std::vector<Choice> Parser::parse_choice_list() {
  std::vector<Choice> out;
  while (peek().kind == TokenKind::kNumber) {
    Token v = next();
    Choice c;
    c.value = int_value(v);
    c.name = expect_string("a choice name string after the value " + std::string(v.text));
    out.push_back(std::move(c));
  }
  return out;
}

void Parser::parse_val_table() {
  ValueTable table;
  table.name = expect_ident("a value table name after VAL_TABLE_");
  table.choices = parse_choice_list();
  expect_punct(';', "at the end of VAL_TABLE_ (or a value)");
  std::stable_sort(table.choices.begin(), table.choices.end(),
                   [](const Choice& a, const Choice& b) { return a.value < b.value; });
  db_.value_tables.push_back(std::move(table));
}

void Parser::parse_bo(const Token& k) {
  RawMessage raw;
  raw.where = at(k);
  raw.dbc_id = expect_uint("a message id after BO_");
  raw.message.name = expect_ident("a message name after the id");
  expect_punct(':', "after the message name");
  Token len = expect_number_token("the message length in bytes");
  const std::uint64_t length = uint_value(len);
  if (length > 64) fail_at(at(len), "message length " + std::string(len.text) + " out of range (0 to 64 bytes)");
  raw.message.length = static_cast<std::uint32_t>(length);
  // The transmitter is optional in some files.
  if (peek().kind == TokenKind::kIdent && !is_keyword(peek().text)) {
    std::string sender(next().text);
    if (sender != "Vector__XXX") raw.message.senders.push_back(std::move(sender));
  }
  while (peek().is_ident("SG_")) {
    Token sg = next();
    parse_sg(raw, sg);
  }
  raw_messages_.push_back(std::move(raw));
}

void Parser::parse_sg(RawMessage& raw, const Token& k) {
  Signal s;
  RawSignalInfo info;
  info.where = at(k);
  s.name = expect_ident("a signal name after SG_");
  if (peek().kind == TokenKind::kIdent) {
    Token mux = next();
    std::string_view m = mux.text;
    if (m == "M") {
      info.mux_kind = 'M';
    } else if (m.size() >= 2 && m[0] == 'm') {
      std::string_view digits = m.substr(1);
      const bool both = digits.back() == 'M';
      if (both) digits.remove_suffix(1);
      std::uint64_t v = 0;
      auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      if (digits.empty() || ec != std::errc() || p != digits.data() + digits.size())
        fail(mux, "a multiplexer indicator (M, mN or mNM) or ':'");
      info.mux_kind = both ? 'B' : 'm';
      info.mux_value = v;
    } else {
      fail(mux, "a multiplexer indicator (M, mN or mNM) or ':'");
    }
  }
  expect_punct(':', "after the signal name");
  Token start = expect_number_token("the start bit");
  s.start_bit = static_cast<std::uint32_t>(std::min<std::uint64_t>(uint_value(start), 0xFFFFFFFF));
  expect_punct('|', "between start bit and length");
  Token len = expect_number_token("the signal length in bits");
  const std::uint64_t length = uint_value(len);
  if (length < 1 || length > 64)
    fail_at(at(len), "signal length " + std::string(len.text) + " out of range (1 to 64 bits)");
  s.length = static_cast<std::uint32_t>(length);
  expect_punct('@', "after the signal length");
  Token order = expect_number_token("the byte order 0 (Motorola) or 1 (Intel) after '@'");
  if (order.text == "0") {
    s.byte_order = ByteOrder::kBigEndian;
  } else if (order.text == "1") {
    s.byte_order = ByteOrder::kLittleEndian;
  } else {
    fail(order, "the byte order 0 (Motorola) or 1 (Intel) after '@'");
  }
  Token sign = next();
  if (sign.is_punct('+')) {
    s.is_signed = false;
  } else if (sign.is_punct('-')) {
    s.is_signed = true;
  } else {
    fail(sign, "'+' (unsigned) or '-' (signed) after the byte order");
  }
  if (s.byte_order == ByteOrder::kLittleEndian && s.start_bit + s.length > 64 * 8 + 64) {
    fail_at(at(start), "start bit " + std::string(start.text) + " out of range");
  }
  if (s.start_bit >= 64 * 8 + 64) fail_at(at(start), "start bit " + std::string(start.text) + " out of range");
  expect_punct('(', "before the factor");
  s.factor = expect_double("the factor");
  expect_punct(',', "between factor and offset");
  s.offset = expect_double("the offset");
  expect_punct(')', "after the offset");
  expect_punct('[', "before the minimum");
  s.minimum = expect_double("the minimum");
  expect_punct('|', "between minimum and maximum");
  s.maximum = expect_double("the maximum");
  expect_punct(']', "after the maximum");
  s.unit = expect_string("the unit string");
  while (true) {
    const Token& t = peek();
    if (t.is_punct(',')) {
      next();
      continue;
    }
    if (t.kind != TokenKind::kIdent || is_keyword(t.text)) break;
    // Receivers continue on the next line only after a comma.
    if (t.line != last_.line && !last_.is_punct(',')) break;
    std::string r(next().text);
    if (r != "Vector__XXX") s.receivers.push_back(std::move(r));
  }
  raw.message.signals.push_back(std::move(s));
  raw.info.push_back(info);
}

void Parser::parse_bo_tx_bu(const Token& k) {
  PendingSenders p;
  p.where = at(k);
  p.message_id = expect_uint("a message id after BO_TX_BU_");
  expect_punct(':', "after the message id");
  while (true) {
    const Token& t = peek();
    if (t.is_punct(',')) {
      next();
      continue;
    }
    if (t.kind != TokenKind::kIdent) break;
    p.senders.emplace_back(next().text);
  }
  expect_punct(';', "at the end of BO_TX_BU_");
  senders_.push_back(std::move(p));
}

void Parser::parse_ev(const Token& k) {
  EnvironmentVariable ev;
  env_locations_.push_back(at(k));
  ev.name = expect_ident("an environment variable name after EV_");
  expect_punct(':', "after the environment variable name");
  ev.type = expect_u32("the environment variable type (0, 1 or 2)");
  expect_punct('[', "before the minimum");
  ev.minimum = expect_double("the minimum");
  expect_punct('|', "between minimum and maximum");
  ev.maximum = expect_double("the maximum");
  expect_punct(']', "after the maximum");
  ev.unit = expect_string("the unit string");
  ev.initial_value = expect_double("the initial value");
  ev.id = expect_u32("the environment variable id");
  ev.access_type = expect_ident("the access type (DUMMY_NODE_VECTORn)");
  while (true) {
    const Token& t = peek();
    if (t.is_punct(',')) {
      next();
      continue;
    }
    if (t.kind != TokenKind::kIdent) break;
    std::string n(next().text);
    if (n != "Vector__XXX") ev.access_nodes.push_back(std::move(n));
  }
  expect_punct(';', "at the end of EV_");
  db_.env_vars.push_back(std::move(ev));
}

void Parser::parse_envvar_data(const Token& k) {
  PendingEnvData p;
  p.where = at(k);
  p.name = expect_ident("an environment variable name after ENVVAR_DATA_");
  expect_punct(':', "after the environment variable name");
  p.size = expect_u32("the data size");
  expect_punct(';', "at the end of ENVVAR_DATA_");
  envdata_.push_back(std::move(p));
}

void Parser::parse_cm(const Token& k) {
  PendingComment c;
  c.where = at(k);
  const Token& t = peek();
  if (t.kind == TokenKind::kString) {
    c.kind = 0;
  } else if (t.is_ident("BU_")) {
    next();
    c.kind = 1;
    c.object = expect_ident("a node name after CM_ BU_");
  } else if (t.is_ident("BO_")) {
    next();
    c.kind = 2;
    c.message_id = expect_uint("a message id after CM_ BO_");
  } else if (t.is_ident("SG_")) {
    next();
    c.kind = 3;
    c.message_id = expect_uint("a message id after CM_ SG_");
    c.object = expect_ident("a signal name");
  } else if (t.is_ident("EV_")) {
    next();
    c.kind = 4;
    c.object = expect_ident("an environment variable name after CM_ EV_");
  } else {
    fail(next(), "a comment string or BU_, BO_, SG_, EV_ after CM_");
  }
  c.text = expect_string("a comment string");
  expect_punct(';', "at the end of CM_");
  comments_.push_back(std::move(c));
}

void Parser::parse_ba_def(const Token& k, bool relation) {
  AttributeDefinition def;
  const Token& t = peek();
  if (relation) {
    if (t.is_ident("BU_SG_REL_")) def.object = AttributeObject::kNodeSignalRel;
    else if (t.is_ident("BU_BO_REL_")) def.object = AttributeObject::kNodeMessageRel;
    else if (t.is_ident("BU_EV_REL_")) def.object = AttributeObject::kNodeEnvVarRel;
    else fail(next(), "BU_SG_REL_, BU_BO_REL_ or BU_EV_REL_ after BA_DEF_REL_");
    next();
  } else if (t.kind == TokenKind::kIdent) {
    if (t.text == "BU_") def.object = AttributeObject::kNode;
    else if (t.text == "BO_") def.object = AttributeObject::kMessage;
    else if (t.text == "SG_") def.object = AttributeObject::kSignal;
    else if (t.text == "EV_") def.object = AttributeObject::kEnvVar;
    else fail(next(), "BU_, BO_, SG_, EV_ or the attribute name after BA_DEF_");
    next();
  }
  def.name = expect_string("the attribute name string");
  Token type = next();
  if (type.is_ident("INT") || type.is_ident("HEX") || type.is_ident("FLOAT")) {
    def.type = type.text == "INT" ? AttributeType::kInt : type.text == "HEX" ? AttributeType::kHex : AttributeType::kFloat;
    if (peek().kind == TokenKind::kNumber) {
      def.minimum = expect_double("the minimum");
      def.maximum = expect_double("the maximum");
    }
  } else if (type.is_ident("STRING")) {
    def.type = AttributeType::kString;
  } else if (type.is_ident("ENUM")) {
    def.type = AttributeType::kEnum;
    while (peek().kind == TokenKind::kString) {
      def.enum_values.push_back(expect_string("an enum value"));
      if (!accept_punct(',')) break;
    }
  } else {
    fail(type, "an attribute type (INT, HEX, FLOAT, STRING or ENUM)");
  }
  expect_punct(';', std::string("at the end of ") + std::string(k.text));
  for (auto& d : db_.attribute_definitions) {
    if (d.name == def.name && d.object == def.object) {
      warn(at(k), "attribute \"" + def.name + "\" defined twice; the second definition wins");
      d = std::move(def);
      return;
    }
  }
  db_.attribute_definitions.push_back(std::move(def));
}

std::pair<Token, std::string> Parser::parse_attribute_value_token() {
  Token v = next();
  if (v.kind == TokenKind::kString) return {v, v.escaped ? detail::unescape(v.text) : std::string(v.text)};
  if (v.kind == TokenKind::kNumber) return {v, std::string()};
  fail(v, "an attribute value (number or string)");
}

void Parser::parse_ba_def_def(const Token& k, bool relation) {
  PendingDefault d;
  d.where = at(k);
  d.relation = relation;
  d.name = expect_string("the attribute name string");
  auto [tok, str] = parse_attribute_value_token();
  d.value = tok;
  d.string_value = std::move(str);
  expect_punct(';', std::string("at the end of ") + std::string(k.text));
  defaults_.push_back(std::move(d));
}

void Parser::parse_ba(const Token& k) {
  PendingAttribute a;
  a.where = at(k);
  a.name = expect_string("the attribute name string after BA_");
  const Token& t = peek();
  if (t.is_ident("BU_")) {
    next();
    a.object = AttributeObject::kNode;
    a.target = expect_ident("a node name");
  } else if (t.is_ident("BO_")) {
    next();
    a.object = AttributeObject::kMessage;
    a.message_id = expect_uint("a message id");
  } else if (t.is_ident("SG_")) {
    next();
    a.object = AttributeObject::kSignal;
    a.message_id = expect_uint("a message id");
    a.target = expect_ident("a signal name");
  } else if (t.is_ident("EV_")) {
    next();
    a.object = AttributeObject::kEnvVar;
    a.target = expect_ident("an environment variable name");
  } else if (t.kind != TokenKind::kNumber && t.kind != TokenKind::kString) {
    fail(next(), "BU_, BO_, SG_, EV_ or a value");
  }
  auto [tok, str] = parse_attribute_value_token();
  a.value = tok;
  a.string_value = std::move(str);
  expect_punct(';', "at the end of BA_");
  attributes_.push_back(std::move(a));
}

void Parser::parse_ba_rel(const Token& k) {
  PendingAttribute a;
  a.where = at(k);
  a.name = expect_string("the attribute name string after BA_REL_");
  RelationAttribute rel;
  Token kind = next();
  std::string node;
  if (kind.is_ident("BU_SG_REL_")) {
    rel.object = AttributeObject::kNodeSignalRel;
    rel.node = expect_ident("a node name");
    Token sg = next();
    if (!sg.is_ident("SG_")) fail(sg, "SG_ after the node name");
    rel.message_id = static_cast<std::uint32_t>(expect_u32("a message id"));
    rel.signal = expect_ident("a signal name");
  } else if (kind.is_ident("BU_BO_REL_")) {
    rel.object = AttributeObject::kNodeMessageRel;
    rel.node = expect_ident("a node name");
    rel.message_id = expect_u32("a message id");
  } else if (kind.is_ident("BU_EV_REL_")) {
    rel.object = AttributeObject::kNodeEnvVarRel;
    rel.node = expect_ident("a node name");
    rel.env_var = expect_ident("an environment variable name");
  } else {
    fail(kind, "BU_SG_REL_, BU_BO_REL_ or BU_EV_REL_ after the attribute name");
  }
  auto [tok, str] = parse_attribute_value_token();
  expect_punct(';', "at the end of BA_REL_");
  rel.name = a.name;
  const AttributeDefinition* def = db_.find_definition(rel.name, rel.object);
  rel.value = convert_value(def, tok, str, a.where);
  db_.relation_attributes.push_back(std::move(rel));
}

void Parser::parse_val(const Token& k) {
  PendingChoices c;
  c.where = at(k);
  const Token& t = peek();
  if (t.kind == TokenKind::kNumber) {
    c.message_id = expect_uint("a message id");
    c.object = expect_ident("a signal name");
  } else if (t.kind == TokenKind::kIdent) {
    c.env_var = true;
    c.object = expect_ident("an environment variable name");
  } else {
    fail(next(), "a message id or an environment variable name after VAL_");
  }
  if (peek().kind == TokenKind::kIdent) c.table = std::string(next().text);
  else c.choices = parse_choice_list();
  expect_punct(';', "at the end of VAL_ (or a value)");
  choices_.push_back(std::move(c));
}

void Parser::parse_sig_group(const Token& k) {
  PendingGroup g;
  g.where = at(k);
  g.message_id = expect_uint("a message id after SIG_GROUP_");
  g.group.name = expect_ident("a signal group name");
  g.group.repetitions = expect_u32("the repetitions");
  expect_punct(':', "after the repetitions");
  while (true) {
    const Token& t = peek();
    if (t.is_punct(',')) {
      next();
      continue;
    }
    if (t.kind != TokenKind::kIdent) break;
    g.group.signals.emplace_back(next().text);
  }
  expect_punct(';', "at the end of SIG_GROUP_");
  groups_.push_back(std::move(g));
}

void Parser::parse_sig_valtype(const Token& k) {
  PendingValType v;
  v.where = at(k);
  v.message_id = expect_uint("a message id after SIG_VALTYPE_");
  v.signal = expect_ident("a signal name");
  accept_punct(':');
  Token type = expect_number_token("the value type 0, 1 (float) or 2 (double)");
  const std::uint64_t n = uint_value(type);
  if (n > 2) fail(type, "the value type 0, 1 (float) or 2 (double)");
  v.type = static_cast<std::uint32_t>(n);
  expect_punct(';', "at the end of SIG_VALTYPE_");
  valtypes_.push_back(std::move(v));
}

void Parser::parse_sg_mul_val(const Token& k) {
  PendingMuxVal m;
  m.where = at(k);
  m.message_id = expect_uint("a message id after SG_MUL_VAL_");
  m.signal = expect_ident("a signal name");
  m.multiplexer = expect_ident("the multiplexer switch name");
  while (true) {
    Token low = expect_number_token("a value range low-high");
    MuxRange r;
    r.low = uint_value(low);
    // "3-5" lexes as 3 and -5.
    Token high = next();
    if (high.is_punct('-')) high = expect_number_token("the high end of the range");
    else if (high.kind != TokenKind::kNumber || high.text[0] != '-') fail(high, "'-' and the high end of the range");
    std::string_view h = high.text;
    if (h[0] == '-') h.remove_prefix(1);
    Token copy = high;
    copy.text = h;
    r.high = uint_value(copy);
    if (r.high < r.low) fail_at(at(low), "empty multiplexer value range");
    m.ranges.push_back(r);
    if (!accept_punct(',')) break;
  }
  expect_punct(';', "at the end of SG_MUL_VAL_");
  muxvals_.push_back(std::move(m));
}

RawMessage* Parser::find_raw(std::uint64_t dbc_id) {
  auto it = message_by_id_.find(dbc_id);
  return it == message_by_id_.end() ? nullptr : &raw_messages_[it->second];
}

Signal* Parser::find_signal(std::uint64_t dbc_id, std::string_view name, RawMessage** message_out) {
  RawMessage* m = find_raw(dbc_id);
  if (message_out) *message_out = m;
  if (!m) return nullptr;
  for (auto& s : m->message.signals)
    if (s.name == name) return &s;
  return nullptr;
}

// A number the file wrote where an integer belongs, clamped: a cast of a value beyond int64 is
// undefined behaviour, and the file, not the parser, is what is wrong.
std::int64_t saturated_int64(double d) {
  if (std::isnan(d)) return 0;
  if (d >= 9223372036854775807.0) return std::numeric_limits<std::int64_t>::max();
  if (d <= -9223372036854775808.0) return std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(d);
}

AttributeValue Parser::convert_value(const AttributeDefinition* def, const Token& t, const std::string& s,
                                     Location where) {
  if (t.kind == TokenKind::kString) {
    if (def && def->type != AttributeType::kString && def->type != AttributeType::kEnum) {
      // A number written as a string: keep the string, note it.
      warn(where, "attribute \"" + def->name + "\" expects a number, found a string");
    }
    return s;
  }
  const double d = number_value(t);
  if (def) {
    switch (def->type) {
      case AttributeType::kInt:
      case AttributeType::kHex: {
        // Exact integers (beyond 2^53) from the text when possible.
        std::int64_t i = 0;
        std::string_view txt = t.text;
        if (!txt.empty() && txt[0] == '+') txt.remove_prefix(1);
        auto [p, ec] = std::from_chars(txt.data(), txt.data() + txt.size(), i);
        if (ec == std::errc() && p == txt.data() + txt.size()) return i;
        return saturated_int64(d);
      }
      case AttributeType::kFloat: return d;
      case AttributeType::kString: return std::string(t.text);
      case AttributeType::kEnum: {
        if (d >= 0 && std::floor(d) == d && d < static_cast<double>(def->enum_values.size()))
          return def->enum_values[static_cast<std::size_t>(d)];
        warn(where, "attribute \"" + def->name + "\": enum index " + std::string(t.text) + " out of range");
        return saturated_int64(d);
      }
    }
  }
  if (std::floor(d) == d && std::fabs(d) < 9.2e18 && t.text.find_first_of(".eE") == std::string_view::npos)
    return static_cast<std::int64_t>(d);
  return d;
}


void Parser::resolve() {
  // Message ids and names.
  std::unordered_map<std::string, std::size_t> names;
  for (std::size_t i = 0; i < raw_messages_.size(); ++i) {
    RawMessage& raw = raw_messages_[i];
    if (!message_by_id_.emplace(raw.dbc_id, i).second)
      check(raw.where, "duplicate message id " + std::to_string(raw.dbc_id) + " (message " + raw.message.name + ")");
    if (!names.emplace(raw.message.name, i).second)
      check(raw.where, "duplicate message name " + raw.message.name);
  }
  const auto is_pseudo = [](std::uint64_t id) { return id == 0xC0000000u; };  // VECTOR__INDEPENDENT_SIG_MSG
  auto unknown_message = [&](Location where, std::uint64_t id, const std::string& what) {
    if (!is_pseudo(id)) warn(where, what + " refers to unknown message id " + std::to_string(id) + "; ignored");
  };

  // Attribute defaults.
  for (const PendingDefault& d : defaults_) {
    bool found = false;
    for (auto& def : db_.attribute_definitions) {
      const bool rel = def.object == AttributeObject::kNodeSignalRel || def.object == AttributeObject::kNodeMessageRel ||
                       def.object == AttributeObject::kNodeEnvVarRel;
      if (def.name != d.name || rel != d.relation) continue;
      def.default_value = convert_value(&def, d.value, d.string_value, d.where);
      found = true;
    }
    if (!found) warn(d.where, "default for undefined attribute \"" + d.name + "\"; ignored");
  }

  // Attribute values.
  for (const PendingAttribute& a : attributes_) {
    const AttributeDefinition* def = db_.find_definition(a.name, a.object);
    if (!def) warn(a.where, "attribute \"" + a.name + "\" is not defined by BA_DEF_");
    Attribute attr{a.name, convert_value(def, a.value, a.string_value, a.where)};
    Attributes* target = nullptr;
    switch (a.object) {
      case AttributeObject::kNetwork: target = &db_.attributes; break;
      case AttributeObject::kNode: {
        for (auto& n : db_.nodes)
          if (n.name == a.target) target = &n.attributes;
        if (!target) warn(a.where, "attribute \"" + a.name + "\" for unknown node " + a.target + "; ignored");
        break;
      }
      case AttributeObject::kMessage: {
        RawMessage* m = find_raw(a.message_id);
        if (m) target = &m->message.attributes;
        else unknown_message(a.where, a.message_id, "attribute \"" + a.name + "\"");
        break;
      }
      case AttributeObject::kSignal: {
        RawMessage* m = nullptr;
        Signal* sig = find_signal(a.message_id, a.target, &m);
        if (sig) target = &sig->attributes;
        else if (m) warn(a.where, "attribute \"" + a.name + "\" for unknown signal " + a.target + "; ignored");
        else unknown_message(a.where, a.message_id, "attribute \"" + a.name + "\"");
        break;
      }
      case AttributeObject::kEnvVar: {
        for (auto& e : db_.env_vars)
          if (e.name == a.target) target = &e.attributes;
        if (!target) warn(a.where, "attribute \"" + a.name + "\" for unknown environment variable " + a.target);
        break;
      }
      default: break;
    }
    if (!target) continue;
    bool replaced = false;
    for (auto& existing : *target)
      if (existing.name == attr.name) {
        existing.value = attr.value;
        replaced = true;
      }
    if (!replaced) target->push_back(std::move(attr));
  }

  // Comments.
  for (PendingComment& c : comments_) {
    switch (c.kind) {
      case 0: db_.comment = std::move(c.text); break;
      case 1: {
        bool found = false;
        for (auto& n : db_.nodes)
          if (n.name == c.object) {
            n.comment = c.text;
            found = true;
          }
        if (!found) warn(c.where, "comment for unknown node " + c.object + "; ignored");
        break;
      }
      case 2: {
        RawMessage* m = find_raw(c.message_id);
        if (m) m->message.comment = std::move(c.text);
        else unknown_message(c.where, c.message_id, "comment");
        break;
      }
      case 3: {
        RawMessage* m = nullptr;
        Signal* sig = find_signal(c.message_id, c.object, &m);
        if (sig) sig->comment = std::move(c.text);
        else if (m) warn(c.where, "comment for unknown signal " + c.object + "; ignored");
        else unknown_message(c.where, c.message_id, "comment");
        break;
      }
      default: {
        bool found = false;
        for (auto& e : db_.env_vars)
          if (e.name == c.object) {
            e.comment = c.text;
            found = true;
          }
        if (!found) warn(c.where, "comment for unknown environment variable " + c.object + "; ignored");
      }
    }
  }

  // Choices.
  auto sorted = [](std::vector<Choice> v) {
    std::stable_sort(v.begin(), v.end(), [](const Choice& a, const Choice& b) { return a.value < b.value; });
    return v;
  };
  for (PendingChoices& c : choices_) {
    if (!c.table.empty()) {
      const ValueTable* table = nullptr;
      for (const auto& t : db_.value_tables)
        if (t.name == c.table) table = &t;
      if (!table) fail_at(c.where, "unknown value table " + c.table);
      c.choices = table->choices;
    }
    if (c.env_var) {
      bool found = false;
      for (auto& e : db_.env_vars)
        if (e.name == c.object) {
          e.choices = sorted(c.choices);
          found = true;
        }
      if (!found) warn(c.where, "VAL_ for unknown environment variable " + c.object + "; ignored");
      continue;
    }
    RawMessage* m = nullptr;
    Signal* sig = find_signal(c.message_id, c.object, &m);
    if (sig) sig->choices = sorted(std::move(c.choices));
    else if (m) warn(c.where, "VAL_ for unknown signal " + c.object + "; ignored");
    else unknown_message(c.where, c.message_id, "VAL_");
  }

  // Float and double signals.
  for (const PendingValType& v : valtypes_) {
    RawMessage* m = nullptr;
    Signal* sig = find_signal(v.message_id, v.signal, &m);
    if (!sig) {
      if (m) warn(v.where, "SIG_VALTYPE_ for unknown signal " + v.signal + "; ignored");
      else unknown_message(v.where, v.message_id, "SIG_VALTYPE_");
      continue;
    }
    sig->value_type = v.type == 1 ? ValueType::kFloat32 : v.type == 2 ? ValueType::kFloat64 : ValueType::kInteger;
    if (v.type == 1 && sig->length != 32)
      fail_at(v.where, "float signal " + sig->name + " must be 32 bits long, not " + std::to_string(sig->length));
    if (v.type == 2 && sig->length != 64)
      fail_at(v.where, "double signal " + sig->name + " must be 64 bits long, not " + std::to_string(sig->length));
  }

  // Senders.
  for (PendingSenders& p : senders_) {
    RawMessage* m = find_raw(p.message_id);
    if (!m) {
      unknown_message(p.where, p.message_id, "BO_TX_BU_");
      continue;
    }
    for (auto& s : p.senders)
      if (std::find(m->message.senders.begin(), m->message.senders.end(), s) == m->message.senders.end())
        m->message.senders.push_back(std::move(s));
  }

  // Signal groups.
  for (PendingGroup& g : groups_) {
    RawMessage* m = find_raw(g.message_id);
    if (!m) {
      unknown_message(g.where, g.message_id, "SIG_GROUP_");
      continue;
    }
    for (const auto& name : g.group.signals)
      if (m->message.find_signal(name) < 0)
        warn(g.where, "signal group " + g.group.name + " lists unknown signal " + name);
    m->message.signal_groups.push_back(std::move(g.group));
  }

  // ENVVAR_DATA_.
  for (const PendingEnvData& e : envdata_) {
    bool found = false;
    for (auto& ev : db_.env_vars)
      if (ev.name == e.name) {
        ev.data_size = e.size;
        found = true;
      }
    if (!found) {
      EnvironmentVariable ev;
      ev.name = e.name;
      ev.data_size = e.size;
      db_.env_vars.push_back(std::move(ev));
    }
  }

  // Messages: ids, multiplexing, checks, derived properties.
  db_.messages.reserve(raw_messages_.size());
  for (RawMessage& raw : raw_messages_) {
    if (raw.message.name == "VECTOR__INDEPENDENT_SIG_MSG" && is_pseudo(raw.dbc_id)) {
      warn(raw.where, "note: VECTOR__INDEPENDENT_SIG_MSG (signals not assigned to a message) skipped");
      continue;
    }
    std::uint64_t id = raw.dbc_id;
    char buf[64];
    if (id > 0xFFFFFFFFu) fail_at(raw.where, "message id " + std::to_string(id) + " out of range in message " + raw.message.name);
    if (id & 0x80000000u) {
      id &= 0x7FFFFFFFu;
      if (id > 0x1FFFFFFFu) {
        std::snprintf(buf, sizeof buf, "0x%llx", static_cast<unsigned long long>(id));
        fail_at(raw.where, std::string("extended frame id ") + buf + " is more than 29 bits in message " + raw.message.name);
      }
      raw.message.extended = true;
    } else if (id > 0x7FFu) {
      std::snprintf(buf, sizeof buf, "0x%llx", static_cast<unsigned long long>(id));
      if (!options_.lenient_ids || id > 0x1FFFFFFFu)
        fail_at(raw.where, std::string("standard frame id ") + buf + " is more than 11 bits in message " +
                               raw.message.name + (id <= 0x1FFFFFFFu ? " (use --lenient-ids to load it as extended)" : ""));
      warn(raw.where, std::string("standard frame id ") + buf + " is more than 11 bits in message " + raw.message.name +
                          "; loaded as an extended id");
      raw.message.extended = true;
    }
    raw.message.id = static_cast<std::uint32_t>(id);
    resolve_mux(raw);
    derive_properties(raw.message);
    check_message(raw);
    if (raw.message.format == FrameFormat::kClassic && raw.message.length > 8)
      check(raw.where, "message " + raw.message.name + " is " + std::to_string(raw.message.length) +
                           " bytes long but classic CAN (no VFrameFormat CAN FD) carries at most 8");
    db_.messages.push_back(std::move(raw.message));
  }
  for (auto& node : db_.nodes)
    if (const AttributeValue* v = find_attribute(node.attributes, "SystemNodeLongSymbol"))
      if (const auto* n = std::get_if<std::string>(v); n && !n->empty()) node.name = *n;
  for (auto& ev : db_.env_vars)
    if (const AttributeValue* v = find_attribute(ev.attributes, "SystemEnvVarLongSymbol"))
      if (const auto* n = std::get_if<std::string>(v); n && !n->empty()) ev.name = *n;
}

void Parser::resolve_mux(RawMessage& raw) {
  Message& m = raw.message;
  const std::size_t n = m.signals.size();
  for (std::size_t i = 0; i < n; ++i)
    m.signals[i].is_multiplexer = raw.info[i].mux_kind == 'M' || raw.info[i].mux_kind == 'B';
  std::vector<const PendingMuxVal*> extended(n, nullptr);
  for (const PendingMuxVal& mv : muxvals_) {
    if (find_raw(mv.message_id) != &raw) continue;
    const std::int32_t idx = m.find_signal(mv.signal);
    if (idx < 0) {
      warn(mv.where, "SG_MUL_VAL_ for unknown signal " + mv.signal + "; ignored");
      continue;
    }
    if (extended[static_cast<std::size_t>(idx)] && extended[static_cast<std::size_t>(idx)]->multiplexer != mv.multiplexer)
      fail_at(mv.where, "signal " + mv.signal + " has two multiplexer switches in SG_MUL_VAL_");
    extended[static_cast<std::size_t>(idx)] = &mv;
  }
  std::int32_t plain_mux = -1;
  int plain_count = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (raw.info[i].mux_kind == 'M') {
      if (plain_mux < 0) plain_mux = static_cast<std::int32_t>(i);
      ++plain_count;
    }
  for (std::size_t i = 0; i < n; ++i) {
    Signal& s = m.signals[i];
    const RawSignalInfo& info = raw.info[i];
    if (const PendingMuxVal* mv = extended[i]) {
      const std::int32_t parent = m.find_signal(mv->multiplexer);
      if (parent < 0) fail_at(mv->where, "SG_MUL_VAL_: unknown multiplexer switch " + mv->multiplexer + " in message " + m.name);
      if (static_cast<std::size_t>(parent) == i) fail_at(mv->where, "SG_MUL_VAL_: signal " + s.name + " multiplexes itself");
      if (!m.signals[static_cast<std::size_t>(parent)].is_multiplexer)
        fail_at(mv->where, "SG_MUL_VAL_: " + mv->multiplexer + " is not a multiplexer switch (M or mNM) in message " + m.name);
      s.multiplexer = parent;
      s.multiplexer_values = mv->ranges;
      // Merge ranges that several SG_MUL_VAL_ lines give for the same signal.
      for (const PendingMuxVal& other : muxvals_)
        if (&other != mv && find_raw(other.message_id) == &raw && other.signal == s.name)
          s.multiplexer_values.insert(s.multiplexer_values.end(), other.ranges.begin(), other.ranges.end());
      continue;
    }
    if (info.mux_kind == 'm' || info.mux_kind == 'B') {
      std::int32_t parent = plain_mux;
      if (parent < 0) {
        // Only mNM multiplexors: the first one that is not this signal.
        for (std::size_t j = 0; j < n && parent < 0; ++j)
          if (j != i && m.signals[j].is_multiplexer) parent = static_cast<std::int32_t>(j);
      }
      if (parent < 0)
        fail_at(info.where, "signal " + s.name + " is multiplexed (m" + std::to_string(info.mux_value) +
                                ") but message " + m.name + " has no multiplexer switch (M)");
      if (plain_count > 1)
        warn(info.where, "signal " + s.name + " has no SG_MUL_VAL_ and message " + m.name +
                             " has several multiplexer switches; using " + m.signals[static_cast<std::size_t>(parent)].name);
      if (static_cast<std::size_t>(parent) == i)
        fail_at(info.where, "signal " + s.name + " multiplexes itself");
      s.multiplexer = parent;
      s.multiplexer_values = {MuxRange{info.mux_value, info.mux_value}};
    }
  }
  // No cycles.
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t p = m.signals[i].multiplexer;
    std::size_t steps = 0;
    while (p >= 0) {
      if (++steps > n) fail_at(raw.info[i].where, "multiplexer cycle through signal " + m.signals[i].name + " in message " + m.name);
      p = m.signals[static_cast<std::size_t>(p)].multiplexer;
    }
  }
}

// Bits of a signal in DBC numbering (byte * 8 + bit, bit 0 = LSB), up to 80 bytes.
using BitSet = std::array<std::uint64_t, 10>;
BitSet signal_bits(const Signal& s, std::uint32_t& last_byte) {
  BitSet bits{};
  last_byte = 0;
  for (std::uint32_t k = 0; k < s.length; ++k) {
    std::uint32_t b;
    if (s.byte_order == ByteOrder::kLittleEndian) {
      b = s.start_bit + k;
    } else {
      const std::uint32_t q = (s.start_bit / 8) * 8 + 7 - s.start_bit % 8 + k;
      b = (q / 8) * 8 + 7 - q % 8;
    }
    if (b >= 640) {
      last_byte = 80;
      continue;
    }
    bits[b / 64] |= std::uint64_t{1} << (b % 64);
    last_byte = std::max(last_byte, b / 8);
  }
  return bits;
}

// Signals a and b can be present at the same time unless some multiplexor selects them by
// disjoint values.
bool exclusive(const Message& m, std::size_t a, std::size_t b) {
  auto chain = [&](std::size_t i) {
    std::vector<std::pair<std::int32_t, const std::vector<MuxRange>*>> c;
    std::int32_t cur = static_cast<std::int32_t>(i);
    while (cur >= 0) {
      const Signal& s = m.signals[static_cast<std::size_t>(cur)];
      if (s.multiplexer >= 0) c.emplace_back(s.multiplexer, &s.multiplexer_values);
      cur = s.multiplexer;
    }
    return c;
  };
  const auto ca = chain(a);
  const auto cb = chain(b);
  for (const auto& [mux_a, ranges_a] : ca)
    for (const auto& [mux_b, ranges_b] : cb) {
      if (mux_a != mux_b) continue;
      bool intersect = false;
      for (const auto& ra : *ranges_a)
        for (const auto& rb : *ranges_b)
          if (ra.low <= rb.high && rb.low <= ra.high) intersect = true;
      if (!intersect) return true;
    }
  return false;
}

void Parser::check_message(RawMessage& raw) {
  Message& m = raw.message;
  const std::size_t n = m.signals.size();
  std::vector<BitSet> bits(n);
  std::unordered_map<std::string_view, std::size_t> names;
  for (std::size_t i = 0; i < n; ++i) {
    const Signal& s = m.signals[i];
    std::uint32_t last = 0;
    bits[i] = signal_bits(s, last);
    if (last >= m.length)
      check(raw.info[i].where, "signal " + s.name + " does not fit in message " + m.name + " (" +
                                   std::to_string(m.length) + " bytes)");
    if (!names.emplace(s.name, i).second) check(raw.info[i].where, "duplicate signal name " + s.name + " in message " + m.name);
    if (!scales(s))
      check(raw.info[i].where, "signal " + s.name + " in message " + m.name + " has " +
                                   (s.factor == 0 ? std::string("a factor of 0") : std::string("an infinite factor or offset")) +
                                   ": no physical value can be encoded");
  }
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < i; ++j) {
      bool overlap = false;
      for (std::size_t w = 0; w < bits[i].size(); ++w) overlap |= (bits[i][w] & bits[j][w]) != 0;
      if (overlap && !exclusive(m, i, j))
        check(raw.info[i].where, "signals " + m.signals[j].name + " and " + m.signals[i].name +
                                     " are overlapping in message " + m.name);
    }
}

void Parser::derive_properties(Message& m) {
  if (const AttributeValue* v = db_.attribute(m, "VFrameFormat")) {
    if (const auto* s = std::get_if<std::string>(v)) {
      if (s->find("FD") != std::string::npos) m.format = FrameFormat::kFd;
      else if (s->find("J1939") != std::string::npos) m.format = FrameFormat::kJ1939;
    } else if (auto i = attribute_as_int(*v)) {
      if (*i == 14 || *i == 15) m.format = FrameFormat::kFd;
      else if (*i == 3) m.format = FrameFormat::kJ1939;
    }
  }
  m.is_fd = m.format == FrameFormat::kFd;
  if (const AttributeValue* v = db_.attribute(m, "CANFD_BRS")) {
    if (const auto* s = std::get_if<std::string>(v)) m.brs = *s == "1";
    else if (auto i = attribute_as_int(*v)) m.brs = *i != 0;
  }
  if (const AttributeValue* v = db_.attribute(m, "GenMsgCycleTime"))
    if (auto i = attribute_as_int(*v); i && *i >= 0 && *i <= 0xFFFFFFFF) m.cycle_time_ms = static_cast<std::uint32_t>(*i);
  bool j1939 = m.format == FrameFormat::kJ1939;
  if (const AttributeValue* p = db_.network_attribute("ProtocolType"))
    if (const auto* s = std::get_if<std::string>(p); s && *s == "J1939") j1939 = true;
  if (j1939 && m.extended) {
    J1939Info j;
    j.priority = static_cast<std::uint8_t>((m.id >> 26) & 0x7);
    j.source_address = static_cast<std::uint8_t>(m.id & 0xFF);
    const std::uint32_t pf = (m.id >> 16) & 0xFF;
    const std::uint32_t ps = (m.id >> 8) & 0xFF;
    const std::uint32_t edp_dp = (m.id >> 24) & 0x3;
    if (pf < 240) {
      j.pgn = (edp_dp << 16) | (pf << 8);
      j.destination = static_cast<std::uint8_t>(ps);
    } else {
      j.pgn = (edp_dp << 16) | (pf << 8) | ps;
    }
    m.j1939 = j;
  }
  for (auto& s : m.signals)
    if (const AttributeValue* v = db_.attribute(s, "GenSigStartValue")) s.initial_raw = attribute_as_double(*v);
  // Names longer than 32 characters live in the System*LongSymbol attributes.
  auto long_name = [](const Attributes& attributes, std::string_view attribute) -> const std::string* {
    const AttributeValue* v = find_attribute(attributes, attribute);
    const auto* s = v ? std::get_if<std::string>(v) : nullptr;
    return s && !s->empty() ? s : nullptr;
  };
  if (const std::string* n = long_name(m.attributes, "SystemMessageLongSymbol")) m.name = *n;
  for (auto& s : m.signals) {
    const std::string* n = long_name(s.attributes, "SystemSignalLongSymbol");
    if (!n) continue;
    for (auto& g : m.signal_groups)
      for (auto& member : g.signals)
        if (member == s.name) member = *n;
    s.name = *n;
  }
  for (const auto& node : db_.nodes) {
    const std::string* n = long_name(node.attributes, "SystemNodeLongSymbol");
    if (!n) continue;
    for (auto& sender : m.senders)
      if (sender == node.name) sender = *n;
    for (auto& s : m.signals)
      for (auto& r : s.receivers)
        if (r == node.name) r = *n;
  }
}

// The file's text; on failure `error` says why and `io` whether the system refused (else the
// file is too large).
std::string read_file(const std::filesystem::path& path, std::size_t limit, std::string& error, bool& io) {
  io = true;
  if (const auto what = not_a_regular_file(path)) {
    error = *what;
    return {};
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = std::string("cannot open: ") + std::strerror(errno);
    return {};
  }
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  std::error_code not_a_file;
  if (size < 0 || std::filesystem::is_directory(path, not_a_file)) {
    error = "cannot read";
    return {};
  }
  if (static_cast<std::uint64_t>(size) > limit) {
    io = false;
    error = "file too large (" + std::to_string(static_cast<std::uint64_t>(size)) + " bytes)";
    return {};
  }
  std::string text(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  in.read(text.data(), size);
  if (!in) error = "read error";
  return text;
}

}  // namespace

namespace {

// Length of the valid UTF-8 sequence at text[i], 0 when the bytes there are none.
std::size_t utf8_sequence(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  const std::size_t n = lead >= 0xF0 && lead <= 0xF4 ? 4 : lead >= 0xE0 ? 3 : lead >= 0xC2 && lead < 0xE0 ? 2 : 0;
  if (n == 0 || i + n > text.size()) return 0;
  for (std::size_t k = 1; k < n; ++k)
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  return n;
}

}  // namespace

std::string printable(std::string_view text) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(static_cast<char>(c));
      ++i;
    } else if (const std::size_t n = c >= 0x80 ? utf8_sequence(text, i) : 0; n > 0) {
      out.append(text.substr(i, n));
      i += n;
    } else {
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xF]);
      ++i;
    }
  }
  return out;
}

std::string ParseError::to_string() const {
  std::string out = printable(file);
  if (line > 0) out += ":" + std::to_string(line) + ":" + std::to_string(column);
  return out + ": " + printable(message);
}

Result<Database, ParseError> parse_string(std::string_view text, const ParseOptions& options, std::string_view file_name) {
  if (text.size() > options.max_file_size)
    return unexpected(ParseError{std::string(file_name), 0, 0, "input too large (" + std::to_string(text.size()) + " bytes)"});
  try {
    Parser parser(text, options, file_name);
    return parser.run();
  } catch (const Failure& f) {
    return unexpected(ParseError{std::string(file_name), f.where.line, f.where.column, f.message});
  } catch (const LexError& e) {
    return unexpected(ParseError{std::string(file_name), e.line, e.column, e.message});
  }
}

Error to_error(const ParseError& error) {
  return {error.io ? ErrorKind::kIo : ErrorKind::kBadData, error.to_string()};
}

Result<Database, ParseError> load_file(const std::filesystem::path& path, const ParseOptions& options) {
  std::string error;
  bool io = false;
  const std::string text = read_file(path, options.max_file_size, error, io);
  if (!error.empty()) return unexpected(ParseError{path.string(), 0, 0, error, io});
  return parse_string(text, options, path.string());
}

}  // namespace anglegw::dbc
