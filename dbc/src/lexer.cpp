#include "lexer.hpp"

#include <cctype>

namespace anglegw::dbc::detail {
namespace {

bool is_ident_start(unsigned char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_' || c >= 0x80;
}
bool is_ident_char(unsigned char c) { return is_ident_start(c) || (c >= '0' && c <= '9'); }
bool is_digit(unsigned char c) { return c >= '0' && c <= '9'; }

}  // namespace

Lexer::Lexer(std::string_view source) : src_(source) {
  if (src_.size() >= 3 && static_cast<unsigned char>(src_[0]) == 0xEF &&
      static_cast<unsigned char>(src_[1]) == 0xBB && static_cast<unsigned char>(src_[2]) == 0xBF)
    pos_ = 3;
}

void Lexer::advance() {
  const char c = src_[pos_++];
  if (c == '\n') {
    ++line_;
    column_ = 1;
  } else if (c == '\r') {
    if (pos_ < src_.size() && src_[pos_] == '\n') ++pos_;
    ++line_;
    column_ = 1;
  } else {
    ++column_;
  }
}

void Lexer::skip_space_and_comments() {
  while (pos_ < src_.size()) {
    const auto c = static_cast<unsigned char>(src_[pos_]);
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' || c == 0) {
      advance();
    } else if (c == '/' && pos_ + 1 < src_.size() && src_[pos_ + 1] == '/') {
      while (pos_ < src_.size() && src_[pos_] != '\n' && src_[pos_] != '\r') advance();
    } else {
      return;
    }
  }
}

Token Lexer::next() {
  skip_space_and_comments();
  Token t;
  t.line = line_;
  t.column = column_;
  if (pos_ >= src_.size()) return t;
  const std::size_t start = pos_;
  const auto c = static_cast<unsigned char>(src_[pos_]);
  auto peek = [&](std::size_t k) -> unsigned char {
    return pos_ + k < src_.size() ? static_cast<unsigned char>(src_[pos_ + k]) : 0;
  };
  if (is_ident_start(c)) {
    while (pos_ < src_.size() && is_ident_char(static_cast<unsigned char>(src_[pos_]))) advance();
    t.kind = TokenKind::kIdent;
    t.text = src_.substr(start, pos_ - start);
    return t;
  }
  const bool signed_number = (c == '-' || c == '+') && (is_digit(peek(1)) || (peek(1) == '.' && is_digit(peek(2))));
  if (is_digit(c) || signed_number || (c == '.' && is_digit(peek(1)))) {
    if (signed_number) advance();
    if (peek(0) == '0' && (peek(1) == 'x' || peek(1) == 'X')) {
      advance();
      advance();
      while (std::isxdigit(peek(0))) advance();
    } else {
      while (is_digit(peek(0))) advance();
      if (peek(0) == '.') {
        advance();
        while (is_digit(peek(0))) advance();
      }
      if ((peek(0) == 'e' || peek(0) == 'E') &&
          (is_digit(peek(1)) || ((peek(1) == '+' || peek(1) == '-') && is_digit(peek(2))))) {
        advance();
        if (peek(0) == '+' || peek(0) == '-') advance();
        while (is_digit(peek(0))) advance();
      }
    }
    if (is_ident_start(peek(0)))
      throw LexError{t.line, t.column,
                     "bad number '" + std::string(src_.substr(start, pos_ - start + 1)) + "'"};
    t.kind = TokenKind::kNumber;
    t.text = src_.substr(start, pos_ - start);
    return t;
  }
  if (c == '"') {
    advance();
    const std::size_t body = pos_;
    while (true) {
      if (pos_ >= src_.size()) throw LexError{t.line, t.column, "unterminated string"};
      const char d = src_[pos_];
      if (d == '\\' && pos_ + 1 < src_.size()) {
        t.escaped = true;
        advance();
        advance();
        continue;
      }
      if (d == '"') break;
      advance();
    }
    t.kind = TokenKind::kString;
    t.text = src_.substr(body, pos_ - body);
    advance();
    return t;
  }
  advance();
  t.kind = TokenKind::kPunct;
  t.text = src_.substr(start, 1);
  return t;
}

std::string unescape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\\' && i + 1 < text.size() && (text[i + 1] == '"' || text[i + 1] == '\\')) {
      out.push_back(text[++i]);
    } else {
      out.push_back(text[i]);
    }
  }
  return out;
}

}  // namespace anglegw::dbc::detail
