#include "anglegw/dbc/database.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace anglegw::dbc {

const AttributeValue* find_attribute(const Attributes& attributes, std::string_view name) {
  for (const auto& a : attributes)
    if (a.name == name) return &a.value;
  return nullptr;
}

std::optional<std::int64_t> attribute_as_int(const AttributeValue& value) {
  if (const auto* i = std::get_if<std::int64_t>(&value)) return *i;
  if (const auto* d = std::get_if<double>(&value)) {
    if (!std::isfinite(*d) || std::fabs(*d) >= 9.2e18) return std::nullopt;
    return static_cast<std::int64_t>(*d);
  }
  return std::nullopt;
}

std::optional<double> attribute_as_double(const AttributeValue& value) {
  if (const auto* i = std::get_if<std::int64_t>(&value)) return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&value)) return *d;
  return std::nullopt;
}

bool Signal::integral_scaling() const {
  return std::isfinite(factor) && std::isfinite(offset) && std::floor(factor) == factor &&
         std::floor(offset) == offset && std::fabs(factor) < 9.2e18 && std::fabs(offset) < 9.2e18;
}

const std::string* Signal::choice_name(std::int64_t raw) const {
  auto it = std::lower_bound(choices.begin(), choices.end(), raw,
                             [](const Choice& c, std::int64_t v) { return c.value < v; });
  return it != choices.end() && it->value == raw ? &it->name : nullptr;
}

std::optional<std::int64_t> Signal::choice_value(std::string_view choice) const {
  for (const auto& c : choices)
    if (c.name == choice) return c.value;
  return std::nullopt;
}

std::uint32_t Signal::first_byte() const {
  if (byte_order == ByteOrder::kLittleEndian) return start_bit / 8;
  return start_bit / 8;
}

std::uint32_t Signal::last_byte() const {
  if (byte_order == ByteOrder::kLittleEndian) return (start_bit + length - 1) / 8;
  const std::uint32_t msb = (start_bit / 8) * 8 + 7 - start_bit % 8;  // big-endian linear position
  return (msb + length - 1) / 8;
}

bool Message::is_multiplexed() const {
  return std::any_of(signals.begin(), signals.end(), [](const Signal& s) { return s.is_multiplexer; });
}

std::int32_t Message::find_signal(std::string_view signal_name) const {
  for (std::size_t i = 0; i < signals.size(); ++i)
    if (signals[i].name == signal_name) return static_cast<std::int32_t>(i);
  return -1;
}

int Message::dlc() const { return length_to_dlc(length); }

namespace {
constexpr std::array<std::uint32_t, 16> kDlcLengths{0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
}

std::uint32_t dlc_to_length(std::uint32_t dlc) { return kDlcLengths[std::min<std::uint32_t>(dlc, 15)]; }

int length_to_dlc(std::uint32_t length) {
  for (std::size_t i = 0; i < kDlcLengths.size(); ++i)
    if (kDlcLengths[i] == length) return static_cast<int>(i);
  return -1;
}

const Message* Database::find_message(std::uint32_t id, bool extended) const {
  for (const auto& m : messages)
    if (m.id == id && m.extended == extended) return &m;
  return nullptr;
}

const Message* Database::find_message(std::string_view name) const {
  for (const auto& m : messages)
    if (m.name == name) return &m;
  return nullptr;
}

const Node* Database::find_node(std::string_view name) const {
  for (const auto& n : nodes)
    if (n.name == name) return &n;
  return nullptr;
}

const AttributeDefinition* Database::find_definition(std::string_view name, AttributeObject object) const {
  for (const auto& d : attribute_definitions)
    if (d.name == name && d.object == object) return &d;
  return nullptr;
}

namespace {
const AttributeValue* with_default(const Database& db, const Attributes& attributes, std::string_view name,
                                   AttributeObject object) {
  if (const AttributeValue* v = find_attribute(attributes, name)) return v;
  const AttributeDefinition* d = db.find_definition(name, object);
  return d && d->default_value ? &*d->default_value : nullptr;
}
}  // namespace

const AttributeValue* Database::attribute(const Message& message, std::string_view name) const {
  return with_default(*this, message.attributes, name, AttributeObject::kMessage);
}
const AttributeValue* Database::attribute(const Signal& signal, std::string_view name) const {
  return with_default(*this, signal.attributes, name, AttributeObject::kSignal);
}
const AttributeValue* Database::attribute(const Node& node, std::string_view name) const {
  return with_default(*this, node.attributes, name, AttributeObject::kNode);
}
const AttributeValue* Database::network_attribute(std::string_view name) const {
  return with_default(*this, attributes, name, AttributeObject::kNetwork);
}

std::size_t Database::signal_count() const {
  std::size_t n = 0;
  for (const auto& m : messages) n += m.signals.size();
  return n;
}

}  // namespace anglegw::dbc
