// LogReader and LogWriter: one interface over the candump, ASC and BLF codecs.

#include "anglegw/protocol/log_io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <utility>

#include "log_codec.hpp"
#include "log_time.hpp"

namespace anglegw::protocol {

using detail::ByteInput;
using detail::ByteOutput;

std::string_view to_string(LogFormat format) {
  switch (format) {
    case LogFormat::kCandump: return "candump";
    case LogFormat::kAsc: return "asc";
    case LogFormat::kBlf: return "blf";
  }
  return "candump";
}

std::optional<LogFormat> parse_log_format(std::string_view name) {
  if (name == "candump") return LogFormat::kCandump;
  if (name == "asc") return LogFormat::kAsc;
  if (name == "blf") return LogFormat::kBlf;
  return std::nullopt;
}

std::optional<LogFormat> log_format_for_extension(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  if (dot == std::string_view::npos || path.find('/', dot) != std::string_view::npos) return std::nullopt;
  std::string ext(path.substr(dot + 1));
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "asc") return LogFormat::kAsc;
  if (ext == "blf") return LogFormat::kBlf;
  if (ext == "log") return LogFormat::kCandump;
  return std::nullopt;
}

// ---- ChannelMap -------------------------------------------------------------------------------

namespace {

bool valid_interface_name(std::string_view name) {
  if (name.empty() || name.size() > kMaxInterfaceNameLength) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u > 0x20 && u != 0x7F && c != '/' && c != ':' && c != ',' && c != '=';
  });
}

}  // namespace

Result<ChannelMap, Error> ChannelMap::parse(std::string_view text) {
  ChannelMap map;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string_view item = text.substr(pos, comma - pos);
    pos = comma + 1;
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos)
      return unexpected(Error::usage("channel map: \"" + std::string(item) + "\": expected CHANNEL=INTERFACE, e.g. 1=can0"));
    unsigned channel = 0;
    const std::string_view number = item.substr(0, eq);
    const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), channel);
    if (ec != std::errc() || end != number.data() + number.size() || channel < 1 || channel > 65535)
      return unexpected(Error::usage("channel map: \"" + std::string(item) + "\": channels are 1 to 65535"));
    const std::string_view name = item.substr(eq + 1);
    if (!valid_interface_name(name))
      return unexpected(Error::usage("channel map: \"" + std::string(item) + "\": interface names are 1 to 15 characters"));
    for (const Entry& e : map.entries_) {
      if (e.channel == channel || e.interface == name)
        return unexpected(Error::usage("channel map: \"" + std::string(item) + "\": channel or interface given twice"));
    }
    map.entries_.push_back({channel, std::string(name)});
  }
  return map;
}

void ChannelMap::name_interface(unsigned channel, LogRecord& record) const {
  for (const Entry& e : entries_) {
    if (e.channel == channel) {
      record.set_interface_name(e.interface);
      return;
    }
  }
  char name[16] = {'c', 'a', 'n'};
  if (channel == 0) {
    name[3] = 'X';
    record.set_interface_name(std::string_view(name, 4));
    return;
  }
  const auto [end, ec] = std::to_chars(name + 3, name + sizeof name, channel - 1);
  record.set_interface_name(std::string_view(name, static_cast<std::size_t>(end - name)));
}

unsigned ChannelMap::channel_of(std::string_view interface) const {
  for (const Entry& e : entries_)
    if (e.interface == interface) return e.channel;
  return 0;
}

namespace detail {

unsigned ChannelAssigner::channel(std::string_view interface) {
  if (last_ < seen_.size() && seen_[last_].interface == interface) return seen_[last_].channel;
  for (std::size_t i = 0; i < seen_.size(); ++i) {
    if (seen_[i].interface == interface) {
      last_ = i;
      return seen_[i].channel;
    }
  }
  unsigned channel = map_.channel_of(interface);
  if (channel == 0) {
    auto taken = [&](unsigned c) {
      return std::any_of(map_.entries().begin(), map_.entries().end(), [c](const auto& e) { return e.channel == c; });
    };
    while (taken(next_)) ++next_;
    channel = next_++;
  }
  seen_.push_back({std::string(interface), channel});
  last_ = seen_.size() - 1;
  return channel;
}

std::optional<Error> ReadState::malformed_record(std::string message) {
  if (!skip_malformed) return Error::bad_data(std::move(message));
  ++malformed;
  if (first_errors.size() < 10) first_errors.push_back(std::move(message));
  return std::nullopt;
}

Result<bool, Error> TextLines::next(std::string_view& line) {
  for (;;) {
    auto got = in_.next_line(line, kMaxLogLineLength);
    if (got) {
      if (*got) state_.line = ++number_;
      return got;
    }
    if (got.error().kind != ErrorKind::kBadData) return got;  // I/O
    ++number_;
    if (auto error = state_.malformed_record(location(1) + got.error().message)) return unexpected(*error);
    if (auto skipped = in_.skip_line(); !skipped) return unexpected(skipped.error());
  }
}

std::string TextLines::location(std::size_t column) const {
  return state_.name + ":" + std::to_string(number_) + ":" + std::to_string(column) + ": ";
}

Result<std::int64_t, Error> LogClock::offset(std::int64_t timestamp_ns, const std::string& name) {
  if (!started_) {
    start_ns_ = floor_to_millisecond(timestamp_ns);
    started_ = true;
  }
  std::int64_t offset_ns = 0;
  if (__builtin_sub_overflow(timestamp_ns, start_ns_, &offset_ns))
    return unexpected(Error::bad_data(name + ": a record too far in time from the log's start"));
  if (offset_ns < 0) {
    ++clamped_;
    return std::int64_t{0};
  }
  return offset_ns;
}

std::string escaped_excerpt(std::string_view text, std::size_t limit) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < limit; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F && c != '\\' && c != '"') {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xF]);
    }
  }
  if (text.size() > limit) out += "...";
  return out;
}

}  // namespace detail

// ---- LogReader --------------------------------------------------------------------------------

struct LogReader::Impl {
  ByteInput input;
  detail::ReadState state;
  LogFormat format = LogFormat::kCandump;
  std::unique_ptr<detail::Decoder> decoder;

  explicit Impl(ByteInput in) : input(std::move(in)) {}
};

namespace {

Result<std::unique_ptr<LogReader::Impl>, Error> start_reading(ByteInput input, const LogReadOptions& options) {
  auto impl = std::make_unique<LogReader::Impl>(std::move(input));
  impl->state.name = impl->input.name();
  impl->state.skip_malformed = options.skip_malformed;
  impl->state.channels = options.channels;
  if (options.format) {
    impl->format = *options.format;
  } else {
    constexpr std::size_t kHead = 64 * 1024;
    auto head = impl->input.peek(kHead);
    if (!head) return unexpected(head.error());
    auto format = detail::detect_log_format(*head, impl->state.name, head->size() < kHead);
    if (!format) return unexpected(format.error());
    impl->format = *format;
  }
  switch (impl->format) {
    case LogFormat::kCandump: impl->decoder = detail::make_candump_decoder(impl->input, impl->state); break;
    case LogFormat::kAsc: impl->decoder = detail::make_asc_decoder(impl->input, impl->state); break;
    case LogFormat::kBlf: impl->decoder = detail::make_blf_decoder(impl->input, impl->state); break;
  }
  return impl;
}

}  // namespace

LogReader::LogReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LogReader::LogReader(LogReader&&) noexcept = default;
LogReader& LogReader::operator=(LogReader&&) noexcept = default;
LogReader::~LogReader() = default;

Result<LogReader, Error> LogReader::open(const std::string& path, const LogReadOptions& options) {
  auto input = ByteInput::open(path);
  if (!input) return unexpected(input.error());
  auto impl = start_reading(std::move(input).value(), options);
  if (!impl) return unexpected(impl.error());
  return LogReader(std::move(impl).value());
}

Result<LogReader, Error> LogReader::from_bytes(std::string bytes, std::string name, const LogReadOptions& options) {
  auto impl = start_reading(ByteInput::from_bytes(std::move(bytes), std::move(name)), options);
  if (!impl) return unexpected(impl.error());
  return LogReader(std::move(impl).value());
}

Result<bool, Error> LogReader::next(LogRecord& out) {
  auto more = impl_->decoder->next(out);
  if (more && *more) ++impl_->state.records;
  return more;
}

LogFormat LogReader::format() const { return impl_->format; }
const std::string& LogReader::name() const { return impl_->state.name; }
std::size_t LogReader::records() const { return impl_->state.records; }
std::size_t LogReader::malformed() const { return impl_->state.malformed; }
std::size_t LogReader::skipped() const { return impl_->state.skipped; }
const std::vector<std::string>& LogReader::first_errors() const { return impl_->state.first_errors; }

std::string LogReader::location() const {
  const auto& s = impl_->state;
  if (s.line > 0) return s.name + ":" + std::to_string(s.line);
  return s.name + ": record " + std::to_string(s.records);
}

std::string LogReader::summary() const {
  const auto& s = impl_->state;
  std::string text = std::to_string(s.records) + (s.records == 1 ? " record" : " records");
  if (s.skipped > 0) {
    text += ", " + std::to_string(s.skipped);
    text += impl_->format == LogFormat::kBlf ? (s.skipped == 1 ? " object of another kind skipped" : " objects of other kinds skipped")
                                             : (s.skipped == 1 ? " comment or event line skipped" : " comment and event lines skipped");
  }
  if (s.malformed > 0)
    text += ", " + std::to_string(s.malformed) + (s.malformed == 1 ? " malformed record skipped" : " malformed records skipped");
  return text;
}

// ---- LogWriter --------------------------------------------------------------------------------

struct LogWriter::Impl {
  ByteOutput output;
  LogWriteOptions options;
  LogFormat format = LogFormat::kCandump;
  std::unique_ptr<detail::Encoder> encoder;
  std::size_t records = 0;
  bool closed = false;

  Impl(ByteOutput out, LogWriteOptions o) : output(std::move(out)), options(std::move(o)) {}
};

namespace {

Result<std::unique_ptr<LogWriter::Impl>, Error> start_writing(ByteOutput output, const LogWriteOptions& options,
                                                              LogFormat format) {
  auto impl = std::make_unique<LogWriter::Impl>(std::move(output), options);
  impl->format = format;
  switch (format) {
    case LogFormat::kCandump: impl->encoder = detail::make_candump_encoder(impl->output, options.candump_digits); break;
    case LogFormat::kAsc: impl->encoder = detail::make_asc_encoder(impl->output, impl->options.channels); break;
    case LogFormat::kBlf: {
      auto encoder = detail::make_blf_encoder(impl->output, impl->options.channels);
      if (!encoder) return unexpected(encoder.error());
      impl->encoder = std::move(encoder).value();
      break;
    }
  }
  return impl;
}

}  // namespace

LogWriter::LogWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LogWriter::LogWriter(LogWriter&&) noexcept = default;
LogWriter& LogWriter::operator=(LogWriter&&) noexcept = default;
LogWriter::~LogWriter() {
  if (impl_) (void)close();
}

Result<LogWriter, Error> LogWriter::open(const std::string& path, const LogWriteOptions& options) {
  const LogFormat format =
      options.format.value_or(path == "-" ? LogFormat::kCandump : log_format_for_extension(path).value_or(LogFormat::kCandump));
  auto output = ByteOutput::open(path);
  if (!output) return unexpected(output.error());
  if (format == LogFormat::kBlf && !output->seekable())
    return unexpected(Error::usage(output->name() + ": BLF needs a seekable file (its header, written last, holds the "
                                                    "file size and object count): write to a file, not a pipe"));
  auto impl = start_writing(std::move(output).value(), options, format);
  if (!impl) return unexpected(impl.error());
  return LogWriter(std::move(impl).value());
}

LogWriter LogWriter::to_memory(std::string& out, LogFormat format, const LogWriteOptions& options) {
  auto impl = start_writing(ByteOutput::to_memory(out), options, format);
  return LogWriter(std::move(impl).value());  // memory is always seekable: cannot fail
}

Result<void, Error> LogWriter::write(const Frame& frame, std::string_view interface, Direction direction) {
  if (impl_->closed) return unexpected(Error::io(impl_->output.name() + ": writer is closed"));
  auto written = impl_->encoder->write(frame, interface, direction);
  if (written) ++impl_->records;
  return written;
}

Result<void, Error> LogWriter::write(const LogRecord& record) {
  return write(record.frame, record.interface_name(), record.direction);
}

Result<void, Error> LogWriter::flush() {
  if (impl_->closed) return {};
  return impl_->encoder->flush();
}

Result<void, Error> LogWriter::close() {
  if (impl_->closed) return {};
  impl_->closed = true;
  auto finished = impl_->encoder->finish();
  auto closed = impl_->output.close();
  if (!finished) return finished;
  return closed;
}

LogFormat LogWriter::format() const { return impl_->format; }
const std::string& LogWriter::name() const { return impl_->output.name(); }
std::size_t LogWriter::records() const { return impl_->records; }
std::size_t LogWriter::clamped() const { return impl_->encoder->clamped(); }

}  // namespace anglegw::protocol
