// Database.decode_log: every frame of a log (a file, streamed, or read_log's columns) decoded into
// one numpy column per signal of each message asked for; no Python object per frame.
//
// Columns are float64 physical values, NaN where a frame does not carry the signal (another
// multiplexer branch, a short frame), except integer signals wider than 53 bits, whose exact values
// a double cannot hold: int64 (signed) or uint64 columns, 0 where absent. Each message also gets
// "timestamp_ns" (int64) and "decode_flags" (uint8: 1 short frame, 2 unknown multiplexer value,
// 4 long frame). Error and remote frames are not decoded.

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "bindings.hpp"
#include "database.hpp"
#include "log_columns.hpp"

namespace anglegw::python {
namespace {

enum class ColumnKind : std::uint8_t { kDouble, kInt64, kUint64 };

ColumnKind column_kind(const dbc::Signal& signal) {
  if (signal.is_float() || !signal.integral_scaling() || signal.length <= 53) return ColumnKind::kDouble;
  return signal.is_signed || signal.factor < 0 || signal.offset < 0 ? ColumnKind::kInt64 : ColumnKind::kUint64;
}

struct MessageColumns {
  const dbc::MessageCodec* codec = nullptr;
  std::vector<std::int64_t> timestamp_ns;
  std::vector<std::uint8_t> flags;
  std::vector<ColumnKind> kinds;
  std::vector<std::vector<double>> doubles;       // per signal (kDouble), else empty
  std::vector<std::vector<std::uint64_t>> words;  // per signal (kInt64/kUint64: the bits), else empty
};

class LogDecoder {
 public:
  LogDecoder(const SharedDbc& dbc, const std::vector<std::string>& names) : dbc_(dbc) {
    const auto messages = dbc->codec.messages();
    slot_of_.assign(messages.size(), -1);
    if (names.empty()) {
      for (std::size_t i = 0; i < messages.size(); ++i) add(i);
    } else {
      for (const auto& name : names) {
        const dbc::MessageCodec* found = dbc->codec.find(name);
        if (found == nullptr) raise(Error::usage("no message '" + name + "' in " + dbc->name));
        add(static_cast<std::size_t>(found - messages.data()));
      }
    }
    std::size_t widest = 0;
    for (const auto& c : columns_) widest = std::max(widest, c.codec->signal_count());
    scratch_.resize(widest);
  }

  // Decodes one frame when it belongs to a message asked for. No allocation beyond the columns' growth.
  void add(std::int64_t timestamp_ns, std::uint32_t id, bool extended, std::uint8_t flags,
           std::span<const std::uint8_t> payload) {
    if ((flags & (protocol::kFlagError | protocol::kFlagRtr)) != 0) return;
    const dbc::MessageCodec* codec = dbc_->codec.find(id, extended);
    if (codec == nullptr) return;
    const std::int32_t slot = slot_of_[static_cast<std::size_t>(codec - dbc_->codec.messages().data())];
    if (slot < 0) return;
    MessageColumns& c = columns_[static_cast<std::size_t>(slot)];
    const std::span<dbc::DecodedSignal> out(scratch_.data(), codec->signal_count());
    const dbc::DecodeResult result = codec->decode(payload, out);
    c.timestamp_ns.push_back(timestamp_ns);
    c.flags.push_back(result.flags);
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (c.kinds[i] == ColumnKind::kDouble) {
        c.doubles[i].push_back(out[i].present ? out[i].physical.as_double() : std::numeric_limits<double>::quiet_NaN());
      } else {
        c.words[i].push_back(out[i].present ? out[i].physical.u : 0);
      }
    }
  }

  // Columns of their final size before decoding these frames: no regrowth in the decoding pass.
  void reserve(const std::uint32_t* ids, const bool* extended, std::size_t n) {
    std::vector<std::size_t> frames(columns_.size());
    for (std::size_t i = 0; i < n; ++i) {
      const dbc::MessageCodec* codec = dbc_->codec.find(ids[i], extended[i]);
      if (codec == nullptr) continue;
      const std::int32_t slot = slot_of_[static_cast<std::size_t>(codec - dbc_->codec.messages().data())];
      if (slot >= 0) ++frames[static_cast<std::size_t>(slot)];
    }
    for (std::size_t slot = 0; slot < columns_.size(); ++slot) {
      MessageColumns& c = columns_[slot];
      c.timestamp_ns.reserve(c.timestamp_ns.size() + frames[slot]);
      c.flags.reserve(c.flags.size() + frames[slot]);
      for (std::size_t i = 0; i < c.kinds.size(); ++i) {
        if (c.kinds[i] == ColumnKind::kDouble) c.doubles[i].reserve(c.doubles[i].size() + frames[slot]);
        else c.words[i].reserve(c.words[i].size() + frames[slot]);
      }
    }
  }

  // {message name: {"timestamp_ns": ..., "decode_flags": ..., signal: column, ...}}, moving the columns.
  py::dict take() {
    py::dict out;
    for (auto& c : columns_) {
      py::dict table;
      const auto& signals = c.codec->message().signals;
      table["timestamp_ns"] = to_numpy(std::move(c.timestamp_ns));
      table["decode_flags"] = to_numpy(std::move(c.flags));
      for (std::size_t i = 0; i < signals.size(); ++i) {
        py::object column;
        if (c.kinds[i] == ColumnKind::kDouble) column = to_numpy(std::move(c.doubles[i]));
        else column = to_numpy(std::move(c.words[i])).attr("view")(c.kinds[i] == ColumnKind::kInt64 ? "int64" : "uint64");
        table[py::str(signals[i].name)] = column;
      }
      out[py::str(c.codec->message().name)] = table;
    }
    return out;
  }

 private:
  void add(std::size_t index) {
    if (slot_of_[index] >= 0) return;
    slot_of_[index] = static_cast<std::int32_t>(columns_.size());
    MessageColumns c;
    c.codec = &dbc_->codec.messages()[index];
    for (const auto& signal : c.codec->message().signals) c.kinds.push_back(column_kind(signal));
    c.doubles.resize(c.kinds.size());
    c.words.resize(c.kinds.size());
    columns_.push_back(std::move(c));
  }

  SharedDbc dbc_;
  std::vector<std::int32_t> slot_of_;  // message index -> columns_ index, -1 when not asked for
  std::vector<MessageColumns> columns_;
  std::vector<dbc::DecodedSignal> scratch_;
};

py::dict decode_file(const DatabaseHandle& db, const py::object& path, const std::vector<std::string>& messages,
                     std::optional<std::string> format, bool skip_malformed, std::optional<std::string> channels) {
  LogDecoder decoder(db.dbc, messages);
  const protocol::LogReadOptions options = read_options(format, skip_malformed, channels);
  const std::string name = path_string(path);
  std::optional<Error> failed;
  {
    py::gil_scoped_release released;
    auto reader = protocol::LogReader::open(name, options);
    if (!reader) {
      failed = reader.error();
    } else {
      failed = read_each(reader.value(), [&](const protocol::LogRecord& record) {
        const protocol::Frame& f = record.frame;
        decoder.add(f.timestamp_ns, f.id, f.extended, f.flags, f.payload());
      });
    }
  }
  if (failed) raise(*failed);
  return decoder.take();
}

template <typename T>
using Column = py::array_t<T, py::array::c_style | py::array::forcecast>;

py::dict decode_arrays(const DatabaseHandle& db, const Column<std::int64_t>& timestamp_ns, const Column<std::uint32_t>& id,
                       const Column<bool>& extended, const Column<std::uint8_t>& flags, const Column<std::uint8_t>& length,
                       const Column<std::uint8_t>& data, const std::vector<std::string>& messages) {
  const py::ssize_t n = id.shape(0);
  if (timestamp_ns.shape(0) != n || extended.shape(0) != n || flags.shape(0) != n || length.shape(0) != n ||
      data.ndim() != 2 || data.shape(0) != n)
    raise(Error::usage("decode_log: the columns differ in length (or data is not N×width)"));
  const auto width = static_cast<std::size_t>(data.shape(1));
  LogDecoder decoder(db.dbc, messages);
  const std::int64_t* t = timestamp_ns.data();
  const std::uint32_t* ids = id.data();
  const bool* ext = extended.data();
  const std::uint8_t* fl = flags.data();
  const std::uint8_t* len = length.data();
  const std::uint8_t* bytes = data.data();
  bool too_long = false;
  {
    py::gil_scoped_release released;
    decoder.reserve(ids, ext, static_cast<std::size_t>(n));
    for (py::ssize_t i = 0; i < n; ++i) {
      const std::size_t length_i = len[i];
      if (length_i > width) {
        too_long = true;
        break;
      }
      decoder.add(t[i], ids[i], ext[i], fl[i], {bytes + static_cast<std::size_t>(i) * width, length_i});
    }
  }
  if (too_long) raise(Error::bad_data("decode_log: a frame's length exceeds the data columns"));
  return decoder.take();
}

}  // namespace

void bind_decode_log(py::class_<DatabaseHandle>& database) {
  database.def("_decode_file", &decode_file, py::arg("path"), py::arg("messages"), py::arg("format"),
               py::arg("skip_malformed"), py::arg("channels"));
  database.def("_decode_arrays", &decode_arrays, py::arg("timestamp_ns"), py::arg("id"), py::arg("extended"),
               py::arg("flags"), py::arg("length"), py::arg("data"), py::arg("messages"));
}

}  // namespace anglegw::python
