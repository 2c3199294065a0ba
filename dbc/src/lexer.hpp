#pragma once
// DBC tokenizer (internal): identifiers, numbers, strings, punctuation, with line:col.

#include <cstdint>
#include <string>
#include <string_view>

namespace anglegw::dbc::detail {

enum class TokenKind : std::uint8_t { kEnd, kIdent, kNumber, kString, kPunct };

struct Token {
  TokenKind kind = TokenKind::kEnd;
  std::string_view text;  // source text (for strings: without quotes, still escaped)
  std::uint32_t line = 0;
  std::uint32_t column = 0;
  bool escaped = false;  // string contains backslash escapes
  [[nodiscard]] bool is(TokenKind k, std::string_view t) const { return kind == k && text == t; }
  [[nodiscard]] bool is_punct(char c) const { return kind == TokenKind::kPunct && text.size() == 1 && text[0] == c; }
  [[nodiscard]] bool is_ident(std::string_view t) const { return kind == TokenKind::kIdent && text == t; }
};

// Thrown inside the parser only; parse_string turns it into a ParseError.
struct LexError {
  std::uint32_t line;
  std::uint32_t column;
  std::string message;
};

class Lexer {
 public:
  explicit Lexer(std::string_view source);
  Token next();  // throws LexError
  [[nodiscard]] std::uint32_t line() const { return line_; }
  [[nodiscard]] std::uint32_t column() const { return column_; }

 private:
  void advance();  // one byte, tracking line/col
  void skip_space_and_comments();
  std::string_view src_;
  std::size_t pos_ = 0;
  std::uint32_t line_ = 1;
  std::uint32_t column_ = 1;
};

// Unescapes \" and \\ (other backslashes kept as-is).
std::string unescape(std::string_view text);

}  // namespace anglegw::dbc::detail
