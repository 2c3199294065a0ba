// anglegw.Database, Message and Signal (read-only views of the model), decode and encode of one
// frame. Physical values are the codec's, so they equal cantools' to the last bit.

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/embedded.hpp"
#include "anglegw/dbc/parser.hpp"
#include "bindings.hpp"
#include "database.hpp"

namespace anglegw::python {
namespace {

using dbc::Message;
using dbc::MessageCodec;
using dbc::Signal;

struct MessageView {
  SharedDbc dbc;
  std::size_t index = 0;
  [[nodiscard]] const Message& message() const { return dbc->database.messages[index]; }
  [[nodiscard]] const MessageCodec& codec() const { return dbc->codec.messages()[index]; }
};

struct SignalView {
  SharedDbc dbc;
  std::size_t message = 0, index = 0;
  [[nodiscard]] const Message& owner() const { return dbc->database.messages[message]; }
  [[nodiscard]] const Signal& signal() const { return owner().signals[index]; }
};

std::size_t message_index(const SharedDbc& dbc, const Message* message) {
  return static_cast<std::size_t>(message - dbc->database.messages.data());
}

DatabaseHandle adopt(dbc::Database database, std::string name) {
  return {SharedDbc(dbc::adopt_dbc(std::move(database), std::move(name)))};
}

DatabaseHandle load(const py::object& path, bool strict) {
  dbc::ParseOptions options;
  options.strict = strict;
  const std::string name = path.is_none() ? std::string() : path_string(path);
  Result<dbc::Database, dbc::ParseError> parsed = [&] {
    py::gil_scoped_release released;
    return name.empty() ? dbc::parse_string(dbc::embedded_anglegw_dbc(), options, dbc::kEmbeddedDbcName)
                        : dbc::load_file(name, options);
  }();
  if (!parsed) raise(dbc::to_error(parsed.error()));
  return adopt(std::move(parsed.value()), name.empty() ? std::string(dbc::kEmbeddedDbcName) : name);
}

DatabaseHandle from_string(const std::string& text, bool strict, const std::string& name) {
  dbc::ParseOptions options;
  options.strict = strict;
  auto parsed = dbc::parse_string(text, options, name);
  if (!parsed) raise(dbc::to_error(parsed.error()));
  return adopt(std::move(parsed.value()), name);
}

const Message& find_message(const DatabaseHandle& db, const py::object& key, std::optional<bool> extended) {
  const Message* found = nullptr;
  if (py::isinstance<py::str>(key)) {
    found = db.dbc->database.find_message(key.cast<std::string>());
    if (found == nullptr) raise(Error::usage("no message '" + key.cast<std::string>() + "' in " + db.dbc->name));
    return *found;
  }
  const auto id = key.cast<std::uint32_t>();
  if (extended) {
    found = db.dbc->database.find_message(id, *extended);
  } else {
    found = db.dbc->database.find_message(id, id > 0x7FF);
    if (found == nullptr) found = db.dbc->database.find_message(id, id <= 0x7FF);
  }
  if (found == nullptr) raise(Error::usage("no message with id " + std::to_string(id) + " in " + db.dbc->name));
  return *found;
}

// A decoded value as Python: int when the physical value is an exact integer, else float.
py::object value_object(const dbc::Value& value) {
  switch (value.kind) {
    case dbc::Value::Kind::kInt: return py::int_(value.i);
    case dbc::Value::Kind::kUint: return py::int_(value.u);
    case dbc::Value::Kind::kDouble: return py::float_(value.d);
  }
  return py::none();
}

py::dict decode(const DatabaseHandle& db, const py::object& key, const py::bytes& data, std::optional<bool> extended,
                bool decode_choices) {
  const Message& message = find_message(db, key, extended);
  const MessageCodec& codec = db.dbc->codec.messages()[message_index(db.dbc, &message)];
  const std::string bytes = data;
  std::vector<dbc::DecodedSignal> out(codec.signal_count());
  codec.decode({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, out);
  py::dict result;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!out[i].present) continue;
    const Signal& signal = message.signals[i];
    const std::string* choice = nullptr;
    if (decode_choices && out[i].raw.is_integer()) {
      choice = signal.choice_name(out[i].raw.kind == dbc::Value::Kind::kInt ? out[i].raw.i
                                                                             : static_cast<std::int64_t>(out[i].raw.u));
    }
    result[py::str(signal.name)] = choice != nullptr ? py::object(py::str(*choice)) : value_object(out[i].physical);
  }
  return result;
}

dbc::EncodeValue encode_value(const Signal& signal, const py::handle& value) {
  if (py::isinstance<py::str>(value)) {
    const auto raw = signal.choice_value(value.cast<std::string>());
    if (!raw) raise(Error::usage("signal " + signal.name + ": no choice '" + value.cast<std::string>() + "'"));
    return dbc::EncodeValue::raw(dbc::Value::from_int(*raw));
  }
  if (py::isinstance<py::bool_>(value) || py::isinstance<py::int_>(value)) {
    const auto number = value.cast<py::int_>();
    if (number < py::int_(0)) return dbc::EncodeValue::physical(dbc::Value::from_int(number.cast<std::int64_t>()));
    return dbc::EncodeValue::physical(dbc::Value::from_uint(number.cast<std::uint64_t>()));
  }
  return dbc::EncodeValue::physical(value.cast<double>());
}

py::bytes encode(const DatabaseHandle& db, const py::object& key, const py::dict& signals, bool strict,
                 std::optional<bool> extended) {
  const Message& message = find_message(db, key, extended);
  const MessageCodec& codec = db.dbc->codec.messages()[message_index(db.dbc, &message)];
  std::vector<dbc::EncodeValue> in(codec.signal_count());
  for (const auto& [name, value] : signals) {
    const std::string signal_name = py::str(name);
    const std::int32_t index = message.find_signal(signal_name);
    if (index < 0) raise(Error::usage(message.name + ": no signal '" + signal_name + "'"));
    in[static_cast<std::size_t>(index)] = encode_value(message.signals[static_cast<std::size_t>(index)], value);
  }
  dbc::EncodeOptions options;
  if (!strict) {
    options.range = dbc::RangePolicy::kClamp;
    options.missing = dbc::MissingPolicy::kStartValue;
  }
  std::vector<std::uint8_t> payload(message.length);
  const auto result = codec.encode(in, payload, options);
  if (!result.ok()) {
    std::string what = message.name + ": " + std::string(dbc::to_string(result.status));
    if (result.signal >= 0) what += " (signal " + message.signals[static_cast<std::size_t>(result.signal)].name + ")";
    raise(Error::bad_data(what));
  }
  return py::bytes(reinterpret_cast<const char*>(payload.data()), payload.size());
}

py::tuple message_views(const DatabaseHandle& db) {
  py::tuple views(db.dbc->database.messages.size());
  for (std::size_t i = 0; i < db.dbc->database.messages.size(); ++i) views[i] = py::cast(MessageView{db.dbc, i});
  return views;
}

py::tuple signal_views(const MessageView& view) {
  const auto& signals = view.message().signals;
  py::tuple out(signals.size());
  for (std::size_t i = 0; i < signals.size(); ++i) out[i] = py::cast(SignalView{view.dbc, view.index, i});
  return out;
}

py::dict choices_of(const Signal& signal) {
  py::dict out;
  for (const auto& choice : signal.choices) out[py::int_(choice.value)] = py::str(choice.name);
  return out;
}

py::object optional_double(bool has, double value) { return has ? py::object(py::float_(value)) : py::none(); }

void bind_signal(py::module_& m) {
  py::class_<SignalView>(m, "Signal", "One signal of a DBC message (read-only).")
      .def_property_readonly("name", [](const SignalView& s) { return s.signal().name; })
      .def_property_readonly("start_bit", [](const SignalView& s) { return s.signal().start_bit; })
      .def_property_readonly("length", [](const SignalView& s) { return s.signal().length; }, "Bits, 1..64.")
      .def_property_readonly("byte_order", [](const SignalView& s) {
        return s.signal().byte_order == dbc::ByteOrder::kLittleEndian ? "little_endian" : "big_endian";
      })
      .def_property_readonly("is_signed", [](const SignalView& s) { return s.signal().is_signed; })
      .def_property_readonly("is_float", [](const SignalView& s) { return s.signal().is_float(); })
      .def_property_readonly("factor", [](const SignalView& s) { return s.signal().factor; })
      .def_property_readonly("offset", [](const SignalView& s) { return s.signal().offset; })
      .def_property_readonly("minimum", [](const SignalView& s) {
        return optional_double(s.signal().has_range(), s.signal().minimum);
      }, "Physical minimum, None when the DBC declares no range ([0|0]).")
      .def_property_readonly("maximum", [](const SignalView& s) {
        return optional_double(s.signal().has_range(), s.signal().maximum);
      })
      .def_property_readonly("unit", [](const SignalView& s) { return s.signal().unit; })
      .def_property_readonly("comment", [](const SignalView& s) { return s.signal().comment; })
      .def_property_readonly("receivers", [](const SignalView& s) { return s.signal().receivers; })
      .def_property_readonly("choices", [](const SignalView& s) { return choices_of(s.signal()); },
                             "Raw value -> name (VAL_).")
      .def_property_readonly("is_multiplexer", [](const SignalView& s) { return s.signal().is_multiplexer; })
      .def_property_readonly("multiplexer", [](const SignalView& s) -> py::object {
        const auto mux = s.signal().multiplexer;
        if (mux < 0) return py::none();
        return py::str(s.owner().signals[static_cast<std::size_t>(mux)].name);
      }, "Name of the multiplexor that selects this signal, None when always present.")
      .def_property_readonly("multiplexer_ids", [](const SignalView& s) {
        std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
        for (const auto& r : s.signal().multiplexer_values) ranges.emplace_back(r.low, r.high);
        return ranges;
      }, "Inclusive (low, high) ranges of the multiplexor's raw values that select this signal.")
      .def("__repr__", [](const SignalView& s) { return "<anglegw.Signal " + s.owner().name + "." + s.signal().name + ">"; });
}

void bind_message(py::module_& m) {
  py::class_<MessageView>(m, "Message", "One DBC message (read-only).")
      .def_property_readonly("name", [](const MessageView& v) { return v.message().name; })
      .def_property_readonly("frame_id", [](const MessageView& v) { return v.message().id; },
                             "11- or 29-bit identifier, without the extended flag.")
      .def_property_readonly("is_extended_frame", [](const MessageView& v) { return v.message().extended; })
      .def_property_readonly("length", [](const MessageView& v) { return v.message().length; }, "Payload bytes.")
      .def_property_readonly("is_fd", [](const MessageView& v) { return v.message().is_fd; })
      .def_property_readonly("cycle_time_ms", [](const MessageView& v) { return v.message().cycle_time_ms; })
      .def_property_readonly("senders", [](const MessageView& v) { return v.message().senders; })
      .def_property_readonly("comment", [](const MessageView& v) { return v.message().comment; })
      .def_property_readonly("is_multiplexed", [](const MessageView& v) { return v.message().is_multiplexed(); })
      .def_property_readonly("signals", &signal_views, "The signals in DBC order.")
      .def("signal", [](const MessageView& v, const std::string& name) {
        const std::int32_t i = v.message().find_signal(name);
        if (i < 0) raise(Error::usage(v.message().name + ": no signal '" + name + "'"));
        return SignalView{v.dbc, v.index, static_cast<std::size_t>(i)};
      }, py::arg("name"), "The signal called `name` (UsageError when there is none).")
      .def("__repr__", [](const MessageView& v) {
        return "<anglegw.Message " + v.message().name + " id " + std::to_string(v.message().id) + ">";
      });
}

}  // namespace

void bind_dbc(py::module_& m) {
  bind_signal(m);
  bind_message(m);
  py::class_<DatabaseHandle> database(m, "Database", R"(A DBC file loaded with its compiled codec.

Database.load(path) reads a file (None: the anglegw.dbc built into the package); from_string(text)
parses text. A file that does not parse raises BadDataError with `file:line:col: message`, one that
cannot be read IoError. Messages and signals are read-only views.)");
  database.def_static("load", &load, py::arg("path") = py::none(), py::arg("strict") = false,
                  "Loads a DBC file (None: the shipped anglegw.dbc). strict: overlapping signals and "
                  "duplicate names are errors, not warnings.")
      .def_static("from_string", &from_string, py::arg("text"), py::arg("strict") = false,
                  py::arg("name") = "<string>", "Parses DBC text; `name` is used in error messages.")
      .def_property_readonly("name", [](const DatabaseHandle& db) { return db.dbc->name; })
      .def_property_readonly("messages", &message_views, "The messages in DBC order.")
      .def_property_readonly("warnings", [](const DatabaseHandle& db) {
        std::vector<std::string> out;
        for (const auto& w : db.dbc->database.warnings) out.push_back(w.to_string());
        return out;
      }, "The parser's warnings, `file:line:col: message`.")
      .def("message", [](const DatabaseHandle& db, const py::object& key, std::optional<bool> extended) {
        const Message& found = find_message(db, key, extended);
        return MessageView{db.dbc, message_index(db.dbc, &found)};
      }, py::arg("key"), py::arg("extended") = py::none(), "The message by name or frame id.")
      .def("decode", &decode, py::arg("frame_id"), py::arg("data"), py::arg("extended") = py::none(),
           py::arg("decode_choices") = false,
           "Decodes one payload -> {signal: value} (int when the physical value is an exact integer, else "
           "float; choice names with decode_choices). Signals outside the active multiplexer branch or "
           "beyond a short payload are left out. frame_id may also be the message's name.")
      .def("encode", &encode, py::arg("message"), py::arg("signals"), py::arg("strict") = true,
           py::arg("extended") = py::none(),
           "Encodes {signal: physical value or choice name} -> bytes. strict: a missing signal or a "
           "value out of range is a BadDataError; else start values fill in and values are clamped.")
      .def("__repr__", [](const DatabaseHandle& db) {
        return "<anglegw.Database " + db.dbc->name + ", " + std::to_string(db.dbc->database.messages.size()) +
               " messages>";
      });
  bind_decode_log(database);
}

}  // namespace anglegw::python
