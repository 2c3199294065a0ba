#include "anglegw/config/toml_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace anglegw::config {

std::string Range::describe() const {
  if (or_zero) {
    Range rest = *this;
    rest.or_zero = false;
    return "0 or " + rest.describe();
  }
  const bool no_max = max == std::numeric_limits<double>::max();
  const bool no_min = min == -std::numeric_limits<double>::max();
  if (no_max && no_min) return "finite";
  if (no_max) return fmt::format("{} {}", min_open ? ">" : ">=", min);
  if (no_min) return fmt::format("{} {}", max_open ? "<" : "<=", max);
  return fmt::format("in {}{}, {}{}", min_open ? "(" : "[", min, max, max_open ? ")" : "]");
}

std::optional<toml::table> TomlReader::parse(std::string_view text) {
  try {
    return toml::parse(text, name_);
  } catch (const toml::parse_error& error) {
    fail(error.source(), error.description());
    return std::nullopt;
  }
}

void TomlReader::fail(const toml::source_region& where, std::string_view message) {
  if (error_) return;
  error_ = fmt::format("{}:{}:{}: {}", name_, where.begin.line, where.begin.column, message);
}

void TomlReader::fail_key(const toml::node& node, std::string_view key, std::string_view what) {
  fail(node, fmt::format("'{}' {}", key, what));
}

void TomlReader::check_keys(const toml::table& table, std::string_view section,
                            std::initializer_list<std::string_view> keys) {
  for (const auto& [key, node] : table) {
    (void)node;
    if (std::find(keys.begin(), keys.end(), key.str()) == keys.end()) {
      fail(key.source(), fmt::format("unknown key '{}' in [{}]", key.str(), section));
    }
  }
}

const toml::table* TomlReader::table(const toml::table& parent, std::string_view key) {
  const toml::node* node = parent.get(key);
  if (node == nullptr) return nullptr;
  if (const toml::table* sub = node->as_table()) return sub;
  fail_key(*node, key, "must be a table");
  return nullptr;
}

const toml::array* TomlReader::array_of_tables(const toml::table& parent, std::string_view key) {
  const toml::node* node = parent.get(key);
  if (node == nullptr) return nullptr;
  const toml::array* array = node->as_array();
  if (array != nullptr && array->is_array_of_tables()) return array;
  fail(*node, fmt::format("'{}' must be an array of tables: write [[{}]]", key, key));
  return nullptr;
}

std::optional<std::int64_t> TomlReader::integer_of(const toml::node& node) {
  if (const auto* integer = node.as_integer()) return integer->get();
  return std::nullopt;
}

void TomlReader::read(const toml::table& table, std::string_view key, std::string& out) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  if (const auto value = node->value<std::string>()) out = *value;
  else fail_key(*node, key, "must be a string");
}

void TomlReader::read(const toml::table& table, std::string_view key, bool& out) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  // as_boolean, not value<bool>: toml++ would take an integer (1) for a boolean.
  if (const auto* value = node->as_boolean()) out = value->get();
  else fail_key(*node, key, "must be true or false");
}

void TomlReader::read(const toml::table& table, std::string_view key, double& out, const Range& range) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const auto value = node->is_number() ? node->value<double>() : std::nullopt;
  if (!value || !std::isfinite(*value)) return fail_key(*node, key, "must be a finite number");
  if (!range.contains(*value)) return fail_key(*node, key, "must be " + range.describe());
  out = *value;
}

void TomlReader::read(const toml::table& table, std::string_view key, int& out, const Range& range) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const auto value = integer_of(*node);
  if (!value || *value < std::numeric_limits<int>::min() || *value > std::numeric_limits<int>::max())
    return fail_key(*node, key, "must be an integer");
  if (!range.contains(static_cast<double>(*value))) return fail_key(*node, key, "must be " + range.describe());
  out = static_cast<int>(*value);
}

void TomlReader::read(const toml::table& table, std::string_view key, std::uint32_t& out) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const auto value = integer_of(*node);
  if (!value || *value < 0 || *value > 0xFFFFFFFF) return fail_key(*node, key, "must be a non-negative integer");
  out = static_cast<std::uint32_t>(*value);
}

void TomlReader::read(const toml::table& table, std::string_view key, std::uint64_t& out) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const auto value = integer_of(*node);
  if (!value || *value < 0) return fail_key(*node, key, "must be a non-negative integer");
  out = static_cast<std::uint64_t>(*value);
}

void TomlReader::read(const toml::table& table, std::string_view key, std::vector<double>& out,
                      const Range& range) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const toml::array* array = node->as_array();
  if (array == nullptr) return fail_key(*node, key, "must be an array of numbers");
  std::vector<double> values;
  for (const toml::node& element : *array) {
    const auto value = element.is_number() ? element.value<double>() : std::nullopt;
    if (!value || !std::isfinite(*value)) return fail_key(element, key, "must be an array of finite numbers");
    if (!range.contains(*value)) return fail_key(element, key, "values must be " + range.describe());
    values.push_back(*value);
  }
  out = std::move(values);
}

void TomlReader::read(const toml::table& table, std::string_view key, std::map<std::string, std::string>& out) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return;
  const toml::table* sub = node->as_table();
  if (sub == nullptr) return fail_key(*node, key, "must be a table");
  for (const auto& [name, value] : *sub) {
    if (const auto text = value.value<std::string>()) out[std::string(name.str())] = *text;
    else fail(value, fmt::format("'{}.{}' must be a string", key, name.str()));
  }
}

}  // namespace anglegw::config
