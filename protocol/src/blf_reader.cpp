// Vector BLF reader, streaming: the file is read once, front to back, through the input buffer;
// each LOG_CONTAINER is inflated (Debian's zlib) a chunk at a time into a buffer that holds at
// most the object being decoded and one chunk beyond it. Objects may run from one container into
// the next. CAN_MESSAGE(2), CAN_FD_MESSAGE(_64), CAN_ERROR(_EXT) and CAN_FD_ERROR_64 become
// records; other objects are skipped and counted. Positions in messages: `file:offset` for the
// file's own bytes, `file:C+K` for byte K of the data of the container at file offset C.

#include <zlib.h>

#include <algorithm>
#include <cstring>

#include "blf_format.hpp"
#include "can_dlc.hpp"
#include "log_codec.hpp"
#include "log_time.hpp"

namespace anglegw::protocol::detail {
namespace {

constexpr std::size_t kChunk = 64 * 1024;
constexpr std::uint32_t kMaxObjectSize = 16u << 20;
constexpr std::uint32_t kCanErrBusError = 0x00000080;  // what a CAN_ERROR without details becomes

std::string hex_bytes(std::span<const std::uint8_t> bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < bytes.size() && i < 8; ++i) {
    if (i > 0) out.push_back(' ');
    out.push_back(kHex[bytes[i] >> 4]);
    out.push_back(kHex[bytes[i] & 0xF]);
  }
  return out;
}

enum class Outcome : std::uint8_t { kRecord, kNothing };

class BlfDecoder final : public Decoder {
 public:
  BlfDecoder(ByteInput& in, ReadState& state) : in_(in), state_(state) { inner_.resize(2 * kChunk); }
  ~BlfDecoder() override {
    if (zlib_ready_) inflateEnd(&zs_);
  }
  BlfDecoder(const BlfDecoder&) = delete;
  BlfDecoder& operator=(const BlfDecoder&) = delete;

  Result<bool, Error> next(LogRecord& out) override {
    if (!started_) {
      started_ = true;
      if (auto header = read_file_header(); !header) return unexpected(header.error());
    }
    while (!finished_) {
      auto object = next_object();
      if (!object) return unexpected(object.error());
      if (!*object) break;
      auto outcome = decode(out);
      ib_ += object_size_;
      stream_pos_ += object_size_;
      if (!outcome) return unexpected(outcome.error());
      if (*outcome == Outcome::kRecord) return true;
    }
    finished_ = true;
    return false;
  }

 private:
  // ---- locations and errors -------------------------------------------------------------------
  std::string at_file(std::uint64_t offset) const { return state_.name + ":" + std::to_string(offset) + ": "; }

  std::string at_stream(std::uint64_t pos) const {
    for (auto it = segments_.rbegin(); it != segments_.rend(); ++it) {
      if (it->stream_start <= pos) {
        if (!it->container) return at_file(it->file_offset + (pos - it->stream_start));
        return state_.name + ":" + std::to_string(it->file_offset) + "+" + std::to_string(pos - it->stream_start) + ": ";
      }
    }
    return at_file(0);
  }

  // A fault in the file's structure: nothing after it can be trusted. With skip_malformed it is
  // counted and ends the log; else it is the error.
  Result<bool, Error> broken(std::string message) {
    finished_ = true;
    if (auto error = state_.malformed_record(std::move(message))) return unexpected(*error);
    return false;
  }

  Result<Outcome, Error> bad(const std::string& message) {
    if (auto error = state_.malformed_record(at_stream(stream_pos_) + message)) return unexpected(*error);
    return Outcome::kNothing;
  }

  // ---- the file header --------------------------------------------------------------------------
  Result<void, Error> read_file_header() {
    auto head = in_.peek(8);
    if (!head) return unexpected(head.error());
    if (head->size() < 8 || std::memcmp(head->data(), "LOGG", 4) != 0)
      return unexpected(Error::bad_data(at_file(0) + "not a BLF file: it does not start with \"LOGG\""));
    const std::uint32_t size = load_u32(head->data() + 4);
    if (size < kBlfMinFileHeaderSize || size > (1u << 20))
      return unexpected(Error::bad_data(at_file(4) + "bad file header size " + std::to_string(size)));
    auto header = in_.peek(size);
    if (!header) return unexpected(header.error());
    if (header->size() < size)
      return unexpected(Error::bad_data(at_file(header->size()) + "truncated: the file ends inside its header"));
    const std::uint8_t* st = header->data() + 40;  // SYSTEMTIME of the measurement start
    LocalTime start{load_u16(st), load_u16(st + 2), load_u16(st + 6), load_u16(st + 8),
                    load_u16(st + 10), load_u16(st + 12), load_u16(st + 14), load_u16(st + 4)};
    if (start.year != 0 || start.month != 0) {
      const auto ns = from_local_time(start);
      if (!ns) {
        if (auto error = state_.malformed_record(at_file(40) + "bad measurement start time in the file header"))
          return unexpected(*error);
      } else {
        start_ns_ = *ns;
      }
    }
    in_.consume(size);
    return {};
  }

  // ---- the stream of objects inside and between containers ----------------------------------
  std::uint64_t stream_end() const { return stream_pos_ + (ie_ - ib_); }

  void make_room() {
    if (inner_.size() - ie_ >= kChunk) return;
    if (ib_ > 0) {
      std::memmove(inner_.data(), inner_.data() + ib_, ie_ - ib_);
      ie_ -= ib_;
      ib_ = 0;
    }
    if (inner_.size() - ie_ < kChunk) inner_.resize(ie_ + 2 * kChunk);
  }

  // At least `n` bytes of object data from ib_, or false at the end of the file.
  Result<bool, Error> ensure(std::size_t n) {
    while (ie_ - ib_ < n) {
      auto more = produce();
      if (!more) return unexpected(more.error());
      if (!*more) return false;
    }
    return true;
  }

  Result<bool, Error> produce() {
    for (;;) {
      if (in_container_) {
        auto produced = produce_from_container();
        if (!produced) return unexpected(produced.error());
        if (*produced) return true;
        continue;
      }
      auto more = next_top_level_object();
      if (!more || !*more) return more;
    }
  }

  // Progress on the current container's data (true); false when it has none left (and is checked).
  Result<bool, Error> produce_from_container() {
    make_room();
    const std::size_t room = inner_.size() - ie_;
    const bool input_left = container_left_ > 0;
    if (!input_left && (method_ == kBlfNoCompression || zlib_done_)) return end_container();
    std::span<const std::uint8_t> span;
    if (input_left) {
      auto peeked = in_.peek(static_cast<std::size_t>(std::min<std::uint64_t>(container_left_, kChunk)));
      if (!peeked) return unexpected(peeked.error());
      span = *peeked;
      if (span.empty())
        return broken_error(at_file(container_offset_) + "truncated: the file ends inside the log container at offset " +
                            std::to_string(container_offset_) + " (" + std::to_string(container_left_) +
                            " of its bytes missing)");
    }
    std::size_t used = 0;
    std::size_t made = 0;
    if (method_ == kBlfNoCompression) {
      made = used = std::min(span.size(), room);
      std::memcpy(inner_.data() + ie_, span.data(), made);
    } else {
      if (zlib_done_)
        return broken_error(at_file(container_offset_) + std::to_string(container_left_) +
                            " bytes after the end of the log container's zlib stream");
      zs_.next_in = const_cast<Bytef*>(span.data());
      zs_.avail_in = static_cast<uInt>(span.size());
      zs_.next_out = reinterpret_cast<Bytef*>(inner_.data() + ie_);
      zs_.avail_out = static_cast<uInt>(room);
      const int rc = inflate(&zs_, Z_NO_FLUSH);
      used = span.size() - zs_.avail_in;
      made = room - zs_.avail_out;
      if (rc == Z_STREAM_END) {
        zlib_done_ = true;
      } else if (rc == Z_BUF_ERROR && used == 0 && made == 0) {
        return broken_error(at_file(container_offset_) + "truncated zlib stream in the log container at offset " +
                            std::to_string(container_offset_));
      } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
        return broken_error(at_file(container_offset_) + "corrupt zlib stream in the log container (" +
                            (zs_.msg != nullptr ? std::string(zs_.msg) : "inflate error " + std::to_string(rc)) + ")");
      }
    }
    in_.consume(used);
    container_left_ -= used;
    produced_ += made;
    ie_ += made;
    if (produced_ > declared_)
      return broken_error(at_file(container_offset_) + "the log container holds more than the " +
                          std::to_string(declared_) + " bytes its header declares");
    return true;  // progress: bytes out, or input taken (the caller asks again)
  }

  // Returns false (nothing produced): the caller moves on to the next top-level object.
  Result<bool, Error> end_container() {
    if (method_ == kBlfZlib && !zlib_done_)
      return broken_error(at_file(container_offset_) + "truncated zlib stream in the log container at offset " +
                          std::to_string(container_offset_));
    if (produced_ != declared_)
      return broken_error(at_file(container_offset_) + "the log container holds " + std::to_string(produced_) +
                          " bytes, its header declares " + std::to_string(declared_));
    in_container_ = false;
    return false;
  }

  // broken() for use where the caller expects "produced nothing": a counted fault ends the file.
  Result<bool, Error> broken_error(std::string message) {
    auto result = broken(std::move(message));
    if (!result) return result;
    in_container_ = false;
    container_left_ = 0;
    at_end_ = true;
    return false;
  }

  // The next object at the top level of the file: a container (set up for produce()) or a plain
  // object (copied into the stream). False at the end of the file.
  Result<bool, Error> next_top_level_object() {
    if (at_end_) return false;
    auto head = in_.peek(kBlfBaseHeaderSize + 8);
    if (!head) return unexpected(head.error());
    if (head->empty()) return at_end_ = true, false;
    std::size_t skip = 0;
    while (skip + 4 <= head->size() && skip < 8 && !is_object_signature(head->data() + skip)) ++skip;
    if (skip + 4 > head->size() || skip == 8) {
      const bool padding = head->size() < 8 && std::all_of(head->begin(), head->end(), [](std::uint8_t b) { return b == 0; });
      if (padding) {
        in_.consume(head->size());
        return at_end_ = true, false;
      }
      return broken_error(at_file(in_.position()) + "expected a BLF object (\"LOBJ\"), found " + hex_bytes(*head));
    }
    in_.consume(skip);
    const std::uint64_t offset = in_.position();
    auto header = in_.peek(kBlfContainerHeaderSize);
    if (!header) return unexpected(header.error());
    if (header->size() < kBlfBaseHeaderSize)
      return broken_error(at_file(offset) + "truncated: the file ends inside an object header");
    const std::uint32_t object_size = load_u32(header->data() + 8);
    const std::uint32_t type = load_u32(header->data() + 12);
    if (type == kBlfLogContainer) {
      if (object_size < kBlfContainerHeaderSize || header->size() < kBlfContainerHeaderSize)
        return broken_error(at_file(offset) + "truncated or undersized log container (object size " +
                            std::to_string(object_size) + ")");
      method_ = load_u16(header->data() + 16);
      declared_ = load_u32(header->data() + 24);
      container_offset_ = offset;
      container_left_ = object_size - kBlfContainerHeaderSize;
      produced_ = 0;
      if (method_ == kBlfZlib) {
        const int rc = zlib_ready_ ? inflateReset(&zs_) : inflateInit(&zs_);
        if (rc != Z_OK) return unexpected(Error::io(state_.name + ": zlib: cannot start inflating"));
        zlib_ready_ = true;
        zlib_done_ = false;
      } else if (method_ != kBlfNoCompression) {
        return broken_error(at_file(offset + 16) + "unknown compression method " + std::to_string(method_) +
                            " (known: 0 none, 2 zlib)");
      }
      in_.consume(kBlfContainerHeaderSize);
      segments_.push_back({stream_end(), offset, true});
      in_container_ = true;
      return true;
    }
    // An object outside any container (some writers put metadata objects first).
    const std::uint16_t header_size = load_u16(header->data() + 4);
    if (object_size < kBlfBaseHeaderSize || header_size < kBlfBaseHeaderSize || header_size > object_size ||
        object_size > kMaxObjectSize)
      return broken_error(at_file(offset) + "bad object header (header size " + std::to_string(header_size) +
                          ", object size " + std::to_string(object_size) + ")");
    auto whole = in_.peek(object_size);
    if (!whole) return unexpected(whole.error());
    if (whole->size() < object_size)
      return broken_error(at_file(offset) + "truncated: the file ends inside an object of " +
                          std::to_string(object_size) + " bytes");
    segments_.push_back({stream_end(), offset, false});
    if (inner_.size() - ie_ < object_size) {
      make_room();
      if (inner_.size() - ie_ < object_size) inner_.resize(ie_ + object_size + kChunk);
    }
    std::memcpy(inner_.data() + ie_, whole->data(), object_size);
    ie_ += object_size;
    in_.consume(object_size);
    return true;
  }

  // The next whole object at ib_ (object_size_ set); false at the end.
  Result<bool, Error> next_object() {
    auto have = ensure(kBlfBaseHeaderSize);
    if (!have) return unexpected(have.error());
    if (finished_) return false;
    if (!*have) {
      const std::size_t left = ie_ - ib_;
      const auto* p = reinterpret_cast<const std::uint8_t*>(inner_.data() + ib_);
      if (left == 0 || std::all_of(p, p + left, [](std::uint8_t b) { return b == 0; })) return false;
      return broken(at_stream(stream_pos_) + "truncated: the log ends inside an object (" + std::to_string(left) +
                    " bytes of it)");
    }
    std::size_t skip = 0;
    for (; skip < 8; ++skip) {
      auto more = ensure(skip + kBlfBaseHeaderSize);
      if (!more) return unexpected(more.error());
      if (!*more || is_object_signature(reinterpret_cast<const std::uint8_t*>(inner_.data() + ib_ + skip))) break;
    }
    if (finished_) return false;
    const auto* at = reinterpret_cast<const std::uint8_t*>(inner_.data() + ib_ + skip);
    if (skip == 8 || ie_ - ib_ < skip + kBlfBaseHeaderSize || !is_object_signature(at))
      return broken(at_stream(stream_pos_) + "expected a BLF object (\"LOBJ\"), found " +
                    hex_bytes({reinterpret_cast<const std::uint8_t*>(inner_.data() + ib_), std::min<std::size_t>(8, ie_ - ib_)}));
    ib_ += skip;
    stream_pos_ += skip;
    const std::uint16_t header_size = load_u16(at + 4);
    const std::uint32_t object_size = load_u32(at + 8);
    if (object_size < kBlfBaseHeaderSize || header_size < kBlfBaseHeaderSize || header_size > object_size ||
        object_size > kMaxObjectSize)
      return broken(at_stream(stream_pos_) + "bad object header (header size " + std::to_string(header_size) +
                    ", object size " + std::to_string(object_size) + ")");
    auto whole = ensure(object_size);
    if (!whole) return unexpected(whole.error());
    if (finished_) return false;
    if (!*whole)
      return broken(at_stream(stream_pos_) + "truncated: the log ends inside an object of " +
                    std::to_string(object_size) + " bytes");
    object_size_ = object_size;
    while (segments_.size() > 1 && segments_[1].stream_start <= stream_pos_) segments_.erase(segments_.begin());
    return true;
  }

  // ---- objects to records -------------------------------------------------------------------------
  Result<Outcome, Error> decode(LogRecord& out) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(inner_.data() + ib_);
    const std::uint16_t header_size = load_u16(p + 4);
    const std::uint16_t version = load_u16(p + 6);
    const std::uint32_t type = load_u32(p + 12);
    switch (type) {
      case kBlfCanMessage:
      case kBlfCanMessage2:
      case kBlfCanFdMessage:
      case kBlfCanFdMessage64:
      case kBlfCanError:
      case kBlfCanErrorExt:
      case kBlfCanFdError64: break;
      case kBlfLogContainer: return bad("a log container inside a log container");
      default: ++state_.skipped; return Outcome::kNothing;
    }
    if (version < 1 || version > 3) return bad("object header version " + std::to_string(version) + " unknown (1 to 3 read)");
    if (header_size < kBlfObjectHeaderSize) return bad("object header of " + std::to_string(header_size) + " bytes");
    const std::uint32_t flags = load_u32(p + 16);
    const auto stamp = static_cast<std::int64_t>(load_u64(p + 24));
    const std::int64_t unit = (flags & kBlfTimeTenMicros) != 0 ? 10'000 : 1;
    std::int64_t offset_ns = 0;
    std::int64_t timestamp_ns = 0;
    if (__builtin_mul_overflow(stamp, unit, &offset_ns) || __builtin_add_overflow(start_ns_, offset_ns, &timestamp_ns))
      return bad("timestamp out of range");
    out = LogRecord{};
    out.frame.timestamp_ns = timestamp_ns;
    const std::uint8_t* body = p + header_size;
    const std::uint32_t body_size = object_size_ - header_size;
    switch (type) {
      case kBlfCanMessage:
      case kBlfCanMessage2: return can_message(body, body_size, out);
      case kBlfCanFdMessage: return can_fd_message(body, body_size, out);
      case kBlfCanFdMessage64: return can_fd_message64(body, body_size, header_size, out);
      default: return error_frame(type, body, body_size, out);
    }
  }

  static void set_id(std::uint32_t raw, Frame& f) {
    f.extended = (raw & kBlfExtendedId) != 0;
    f.id = raw & (f.extended ? kMaxExtendedId : 0x7FFFFFFFu);
  }

  Result<Outcome, Error> checked_id(Frame& f) {
    if (!f.extended && f.id > kMaxStandardId) return bad("standard id " + std::to_string(f.id) + " above 0x7FF");
    return Outcome::kRecord;
  }

  Result<Outcome, Error> can_message(const std::uint8_t* b, std::uint32_t size, LogRecord& out) {
    if (size < kBlfCanMessageBody) return bad("CAN message object too small (" + std::to_string(size) + " bytes)");
    Frame& f = out.frame;
    const std::uint8_t flags = b[2];
    const std::uint8_t dlc = b[3];
    if (dlc > 15) return bad("CAN message DLC " + std::to_string(dlc));
    set_id(load_u32(b + 4), f);
    f.length = dlc > 8 ? 8 : dlc;
    if ((flags & kBlfCanFlagRemote) != 0) f.flags |= kFlagRtr;
    else std::memcpy(f.data.data(), b + 8, f.length);
    out.direction = (flags & kBlfCanFlagTx) != 0 ? Direction::kTx : Direction::kRx;
    return finish(load_u16(b), out);
  }

  Result<Outcome, Error> can_fd_message(const std::uint8_t* b, std::uint32_t size, LogRecord& out) {
    if (size < kBlfCanFdMessageHead) return bad("CAN FD message object too small (" + std::to_string(size) + " bytes)");
    Frame& f = out.frame;
    const std::uint8_t flags = b[2];
    const std::uint8_t dlc = b[3];
    const std::uint8_t fd_flags = b[13];
    const std::uint8_t valid = b[14];
    if (dlc > 15 || valid > kMaxFdLength) return bad("CAN FD message DLC " + std::to_string(dlc) + ", " + std::to_string(valid) + " valid bytes");
    set_id(load_u32(b + 4), f);
    out.direction = (flags & kBlfCanFlagTx) != 0 ? Direction::kTx : Direction::kRx;
    if ((fd_flags & kBlfFdFlagEdl) != 0) {
      f.flags |= kFlagFd;
      if ((fd_flags & kBlfFdFlagBrs) != 0) f.flags |= kFlagBrs;
      if ((fd_flags & kBlfFdFlagEsi) != 0) f.flags |= kFlagEsi;
      f.length = valid;
    } else if ((flags & kBlfCanFlagRemote) != 0) {
      f.flags |= kFlagRtr;
      f.length = dlc > 8 ? 8 : dlc;
      return finish(load_u16(b), out);
    } else {
      f.length = dlc > 8 ? 8 : dlc;
    }
    if (size < kBlfCanFdMessageHead + f.length) return bad("CAN FD message object shorter than its data");
    std::memcpy(f.data.data(), b + kBlfCanFdMessageHead, f.length);
    return finish(load_u16(b), out);
  }

  Result<Outcome, Error> can_fd_message64(const std::uint8_t* b, std::uint32_t size, std::uint16_t header_size,
                                          LogRecord& out) {
    if (size < kBlfCanFd64Head) return bad("CAN FD message (64) object too small (" + std::to_string(size) + " bytes)");
    Frame& f = out.frame;
    const std::uint8_t dlc = b[1];
    const std::uint8_t valid = b[2];
    const std::uint32_t flags = load_u32(b + 12);
    const std::uint8_t dir = b[34];
    const std::uint8_t ext_offset = b[35];
    if (dlc > 15 || valid > kMaxFdLength) return bad("CAN FD message DLC " + std::to_string(dlc) + ", " + std::to_string(valid) + " valid bytes");
    if (dir == 2) {  // a transmit request, not a frame on the bus
      ++state_.skipped;
      return Outcome::kNothing;
    }
    set_id(load_u32(b + 4), f);
    out.direction = dir == 1 ? Direction::kTx : Direction::kRx;
    std::uint8_t length = valid;
    if ((flags & kBlfFd64Edl) != 0) {
      f.flags |= kFlagFd;
      if ((flags & kBlfFd64Brs) != 0) f.flags |= kFlagBrs;
      if ((flags & kBlfFd64Esi) != 0) f.flags |= kFlagEsi;
    } else if ((flags & kBlfFd64Remote) != 0) {
      f.flags |= kFlagRtr;
      f.length = dlc > 8 ? 8 : dlc;
      return finish(b[0], out);
    } else {
      length = std::min<std::uint8_t>(valid, 8);
    }
    // Bytes the object holds for the data: up to the extension data, else to its end; the rest
    // of `valid` reads as zeros, as CANoe and binlog read it (python-can #1905).
    const std::uint32_t end = ext_offset != 0 ? ext_offset : object_size_;
    if (end < header_size + kBlfCanFd64Head) return bad("CAN FD message (64) extension data offset inside its header");
    const std::uint32_t held = std::min<std::uint32_t>(length, end - header_size - kBlfCanFd64Head);
    std::memcpy(f.data.data(), b + kBlfCanFd64Head, held);
    f.length = length;
    (void)size;
    return finish(b[0], out);
  }

  Result<Outcome, Error> error_frame(std::uint32_t type, const std::uint8_t* b, std::uint32_t size, LogRecord& out) {
    Frame& f = out.frame;
    f.flags = kFlagError;
    f.length = 8;
    f.id = kCanErrBusError;
    unsigned channel = 0;
    if (type == kBlfCanErrorExt) {
      // The error class and data of a SocketCAN error frame, where python-can and anglegw put them.
      if (size < kBlfCanErrorExtBody) return bad("CAN error object too small (" + std::to_string(size) + " bytes)");
      channel = load_u16(b);
      f.id = load_u32(b + 16) & kMaxExtendedId;
      std::memcpy(f.data.data(), b + 24, 8);
    } else if (type == kBlfCanError) {
      if (size < 2) return bad("CAN error object too small");
      channel = load_u16(b);
    } else {
      if (size < 1) return bad("CAN FD error object too small");
      channel = b[0];
    }
    return finish(channel, out);
  }

  Result<Outcome, Error> finish(unsigned channel, LogRecord& out) {
    if (!out.frame.is_error()) {
      auto id = checked_id(out.frame);
      if (!id || *id != Outcome::kRecord) return id;
    }
    state_.channels.name_interface(channel, out);
    return Outcome::kRecord;
  }

  struct Segment {
    std::uint64_t stream_start;  // stream position of the segment's first byte
    std::uint64_t file_offset;   // its container's (or its own) offset in the file
    bool container;
  };

  ByteInput& in_;
  ReadState& state_;
  bool started_ = false;
  bool finished_ = false;
  bool at_end_ = false;  // no more top-level objects
  std::int64_t start_ns_ = 0;

  std::string inner_;  // [ib_, ie_): object data not yet decoded
  std::size_t ib_ = 0, ie_ = 0;
  std::uint64_t stream_pos_ = 0;  // stream position of inner_[ib_]
  std::uint32_t object_size_ = 0;
  std::vector<Segment> segments_;

  bool in_container_ = false;
  std::uint16_t method_ = 0;
  std::uint32_t declared_ = 0;
  std::uint64_t produced_ = 0;
  std::uint64_t container_left_ = 0;  // compressed bytes of the container still in the file
  std::uint64_t container_offset_ = 0;
  z_stream zs_{};
  bool zlib_ready_ = false;
  bool zlib_done_ = false;
};

}  // namespace

std::unique_ptr<Decoder> make_blf_decoder(ByteInput& in, ReadState& state) {
  return std::make_unique<BlfDecoder>(in, state);
}

}  // namespace anglegw::protocol::detail
