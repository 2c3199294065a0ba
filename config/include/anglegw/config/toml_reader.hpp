#pragma once
// The one TOML reader of the project: every configuration file (the gateway's, the simulator's)
// is read through it, so every file follows the same rules:
//   - unknown keys and tables are errors (a typo never passes silently);
//   - every value has a type: numbers must be finite (no inf/nan), integers must be written as
//     TOML integers that fit, strings and booleans are what they say;
//   - a value outside its key's range is an error naming the key and the range;
//   - errors read "file:line:col: message" and the first one wins.
//
//   TomlReader reader(path_string);
//   auto root = reader.parse(text);                      // nullptr on a syntax error
//   reader.check_keys(*root, "gateway", {"dbc", ...});
//   reader.read(*root, "rate_hz", rate, Range::open_closed(0, 100000));
//   if (reader.error()) return unexpected(*reader.error());

#include <toml++/toml.h>

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace anglegw::config {

// The values a numeric key accepts: [min, max], either end open when asked, and 0 besides when
// 0 means "off" or "from the DBC" (a period: 0, or at least its shortest sensible value).
struct Range {
  double min = -std::numeric_limits<double>::max();
  double max = std::numeric_limits<double>::max();
  bool min_open = false;
  bool max_open = false;
  bool or_zero = false;

  [[nodiscard]] static constexpr Range any() { return {}; }
  [[nodiscard]] static constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  [[nodiscard]] static constexpr Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
  [[nodiscard]] static constexpr Range at_least(double lo) { return {lo, std::numeric_limits<double>::max()}; }
  [[nodiscard]] static constexpr Range zero_or(double lo, double hi) { return {lo, hi, false, false, true}; }
  [[nodiscard]] bool contains(double value) const noexcept {
    if (or_zero && value == 0) return true;
    return (min_open ? value > min : value >= min) && (max_open ? value < max : value <= max);
  }
  // "in [0, 100]", "in (0, 1e+06]", ">= 0", "finite", "0 or in [0.1, 60000]"
  [[nodiscard]] std::string describe() const;
};

class TomlReader {
 public:
  explicit TomlReader(std::string source_name) : name_(std::move(source_name)) {}

  // Parses `text`; on a syntax error records it and returns nullopt.
  [[nodiscard]] std::optional<toml::table> parse(std::string_view text);

  void fail(const toml::source_region& where, std::string_view message);
  void fail(const toml::node& node, std::string_view message) { fail(node.source(), message); }
  [[nodiscard]] const std::optional<std::string>& error() const noexcept { return error_; }
  [[nodiscard]] bool ok() const noexcept { return !error_.has_value(); }
  [[nodiscard]] const std::string& source_name() const noexcept { return name_; }

  // Every key of `table` must be one of `keys`; `section` names the table in the message.
  void check_keys(const toml::table& table, std::string_view section, std::initializer_list<std::string_view> keys);

  // A sub-table (nullptr when absent; an error when it is not a table).
  [[nodiscard]] const toml::table* table(const toml::table& parent, std::string_view key);
  // An array of tables ([[key]]); nullptr when absent, an error when it is something else.
  [[nodiscard]] const toml::array* array_of_tables(const toml::table& parent, std::string_view key);

  // Typed reads: a missing key leaves `out` unchanged; a wrong type or range is an error.
  void read(const toml::table& table, std::string_view key, std::string& out);
  void read(const toml::table& table, std::string_view key, bool& out);
  void read(const toml::table& table, std::string_view key, double& out, const Range& range = Range::any());
  void read(const toml::table& table, std::string_view key, int& out, const Range& range = Range::any());
  void read(const toml::table& table, std::string_view key, std::uint32_t& out);
  void read(const toml::table& table, std::string_view key, std::uint64_t& out);
  void read(const toml::table& table, std::string_view key, std::vector<double>& out,
            const Range& range = Range::any());
  // A table of strings ([sensor.roles]); entries are added to `out`.
  void read(const toml::table& table, std::string_view key, std::map<std::string, std::string>& out);

  // One of the named choices.
  template <typename Enum>
  void read_enum(const toml::table& table, std::string_view key, Enum& out,
                 std::initializer_list<std::pair<std::string_view, Enum>> choices) {
    const toml::node* node = table.get(key);
    if (node == nullptr) return;
    if (const auto text = node->value<std::string>()) {
      for (const auto& [name, value] : choices) {
        if (*text == name) {
          out = value;
          return;
        }
      }
    }
    std::string names;
    for (const auto& choice : choices) {
      if (!names.empty()) names += ", ";
      names += choice.first;
    }
    fail_key(*node, key, "must be one of " + names);
  }

  // "'key' what" at the node's position.
  void fail_key(const toml::node& node, std::string_view key, std::string_view what);

 private:
  // The value of an integer node that fits int64 (toml++ converts floats by an unchecked cast).
  [[nodiscard]] static std::optional<std::int64_t> integer_of(const toml::node& node);

  std::string name_;
  std::optional<std::string> error_;
};

}  // namespace anglegw::config
