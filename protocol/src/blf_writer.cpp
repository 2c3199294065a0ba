// Vector BLF writer. What made python-can's files unreadable or wrong in Vector tools is avoided:
// channel 0 is never written (python-can #279); the header's start time is the first record's
// time truncated to the millisecond and every object's offset is taken from that truncated time
// (python-can #1921: offsets from the exact time shifted every frame); SYSTEMTIME is local time,
// as CANoe writes and shows it (python-can #1992); file size, uncompressed size and object count
// are written into the header at the end. Objects: CAN_MESSAGE (classic, remote), CAN_FD_MESSAGE_64
// (FD, as CANoe writes it), CAN_ERROR_EXT (error frames: the SocketCAN class in the id, its data,
// as python-can stores them); version 1 headers, 1 ns timestamps; zlib containers of 128 KiB of
// data, objects running over from one to the next as in Vector's files.

#include <zlib.h>

#include <array>
#include <chrono>
#include <cstring>

#include "blf_format.hpp"
#include "can_dlc.hpp"
#include "log_codec.hpp"
#include "log_time.hpp"

namespace anglegw::protocol::detail {
namespace {

constexpr std::size_t kContainerData = 128 * 1024;
constexpr int kCompressionLevel = Z_BEST_SPEED;  // level 6 takes twice the time for 4 % less (docs/performance.md)
constexpr std::size_t kMaxObjectBytes = kBlfObjectHeaderSize + kBlfCanFd64Head + kMaxFdLength;

void store_systemtime(std::uint8_t* p, std::int64_t epoch_ns) {
  const LocalTime t = to_local_time(epoch_ns);
  const int fields[8] = {t.year, t.month, t.weekday, t.day, t.hour, t.minute, t.second, t.millisecond};
  for (int i = 0; i < 8; ++i) store_u16(p + 2 * i, static_cast<std::uint16_t>(fields[i]));
}

class BlfEncoder final : public Encoder {
 public:
  BlfEncoder(ByteOutput& out, const ChannelMap& channels) : out_(out), channels_(channels) {
    data_.resize(kContainerData);
    compressed_.resize(compressBound(kContainerData));
  }

  Result<void, Error> start() {
    const std::array<std::uint8_t, kBlfFileHeaderSize> placeholder{};
    return out_.write(std::string_view(reinterpret_cast<const char*>(placeholder.data()), placeholder.size()));
  }

  Result<void, Error> write(const Frame& f, std::string_view interface, Direction direction) override {
    auto offset = clock_.offset(f.timestamp_ns, out_.name());
    if (!offset) return unexpected(offset.error());
    const std::int64_t offset_ns = *offset;
    last_ns_ = std::max(last_ns_, f.timestamp_ns);
    const unsigned channel = channels_.channel(interface);
    std::array<std::uint8_t, kMaxObjectBytes> object{};
    std::uint32_t size = 0;
    if (f.is_error()) {
      size = kBlfObjectHeaderSize + kBlfCanErrorExtBody;
      std::uint8_t* b = object.data() + kBlfObjectHeaderSize;
      store_u16(b, static_cast<std::uint16_t>(channel));
      b[10] = 8;  // dlc
      store_u32(b + 16, f.id & kMaxExtendedId);
      std::memcpy(b + 24, f.data.data(), 8);
      header(object.data(), kBlfCanErrorExt, size, offset_ns);
    } else if (f.is_fd()) {
      if (channel > 255)
        return unexpected(Error::bad_data(out_.name() + ": channel " + std::to_string(channel) +
                                          " of interface " + std::string(interface) +
                                          ": BLF's CAN FD objects hold channels up to 255"));
      const std::uint8_t length = f.length > kMaxFdLength ? kMaxFdLength : f.length;
      // The data padded to 4 bytes inside the object: every object stays aligned.
      size = kBlfObjectHeaderSize + kBlfCanFd64Head + ((length + 3u) & ~3u);
      std::uint8_t* b = object.data() + kBlfObjectHeaderSize;
      b[0] = static_cast<std::uint8_t>(channel);
      b[1] = fd_dlc_for_length(length);
      b[2] = length;
      store_u32(b + 4, raw_id(f));
      std::uint32_t flags = kBlfFd64Edl;
      if ((f.flags & kFlagBrs) != 0) flags |= kBlfFd64Brs;
      if ((f.flags & kFlagEsi) != 0) flags |= kBlfFd64Esi;
      store_u32(b + 12, flags);
      b[34] = direction == Direction::kTx ? 1 : 0;
      std::memcpy(b + kBlfCanFd64Head, f.data.data(), length);
      header(object.data(), kBlfCanFdMessage64, size, offset_ns);
    } else {
      size = kBlfObjectHeaderSize + kBlfCanMessageBody;
      std::uint8_t* b = object.data() + kBlfObjectHeaderSize;
      const std::uint8_t length = f.length > kMaxClassicLength ? kMaxClassicLength : f.length;
      store_u16(b, static_cast<std::uint16_t>(channel));
      b[2] = static_cast<std::uint8_t>((direction == Direction::kTx ? kBlfCanFlagTx : 0) |
                                       (f.is_rtr() ? kBlfCanFlagRemote : 0));
      b[3] = length;
      store_u32(b + 4, raw_id(f));
      if (!f.is_rtr()) std::memcpy(b + 8, f.data.data(), length);
      header(object.data(), kBlfCanMessage, size, offset_ns);
    }
    ++objects_;
    return append(object.data(), size);
  }

  Result<void, Error> flush() override { return {}; }

  Result<void, Error> finish() override {
    if (used_ > 0) {
      if (auto written = emit_container(); !written) return written;
    }
    std::int64_t start_ns = clock_.start_ns();
    if (!clock_.started()) {  // an empty log, dated now
      const auto now = std::chrono::system_clock::now().time_since_epoch();
      start_ns = last_ns_ = floor_to_millisecond(std::chrono::duration_cast<std::chrono::nanoseconds>(now).count());
    }
    std::array<std::uint8_t, kBlfFileHeaderSize> h{};
    std::memcpy(h.data(), "LOGG", 4);
    store_u32(h.data() + 4, kBlfFileHeaderSize);
    // Application 5 and binlog API 2.6.8.1, as python-can writes them (its files open in CANoe).
    const std::uint8_t versions[8] = {5, 0, 0, 0, 2, 6, 8, 1};
    std::memcpy(h.data() + 8, versions, 8);
    store_u64(h.data() + 16, out_.position());
    store_u64(h.data() + 24, uncompressed_total_);
    store_u32(h.data() + 32, static_cast<std::uint32_t>(objects_));
    store_systemtime(h.data() + 40, start_ns);
    store_systemtime(h.data() + 56, floor_to_millisecond(last_ns_));
    return out_.write_at(0, std::string_view(reinterpret_cast<const char*>(h.data()), h.size()));
  }

  std::size_t clamped() const override { return clock_.clamped(); }

 private:
  static std::uint32_t raw_id(const Frame& f) {
    return f.extended ? (f.id & kMaxExtendedId) | kBlfExtendedId : f.id & kMaxStandardId;
  }

  void header(std::uint8_t* p, std::uint32_t type, std::uint32_t size, std::int64_t offset_ns) const {
    std::memcpy(p, "LOBJ", 4);
    store_u16(p + 4, static_cast<std::uint16_t>(kBlfObjectHeaderSize));
    store_u16(p + 6, 1);
    store_u32(p + 8, size);
    store_u32(p + 12, type);
    store_u32(p + 16, kBlfTimeOneNano);
    store_u64(p + 24, static_cast<std::uint64_t>(offset_ns));
  }

  // Into the open container; a full one is compressed and written, the rest of the object goes
  // into the next.
  Result<void, Error> append(const std::uint8_t* p, std::size_t n) {
    while (n > 0) {
      const std::size_t take = std::min(n, kContainerData - used_);
      std::memcpy(data_.data() + used_, p, take);
      used_ += take;
      p += take;
      n -= take;
      if (used_ == kContainerData) {
        if (auto written = emit_container(); !written) return written;
      }
    }
    return {};
  }

  Result<void, Error> emit_container() {
    uLongf length = static_cast<uLongf>(compressed_.size());
    if (compress2(compressed_.data(), &length, data_.data(), static_cast<uLong>(used_), kCompressionLevel) != Z_OK)
      return unexpected(Error::io(out_.name() + ": zlib: compression failed"));
    const auto object_size = static_cast<std::uint32_t>(kBlfContainerHeaderSize + length);
    std::array<std::uint8_t, kBlfContainerHeaderSize + 3> h{};
    std::memcpy(h.data(), "LOBJ", 4);
    store_u16(h.data() + 4, static_cast<std::uint16_t>(kBlfBaseHeaderSize));
    store_u16(h.data() + 6, 1);
    store_u32(h.data() + 8, object_size);
    store_u32(h.data() + 12, kBlfLogContainer);
    store_u16(h.data() + 16, kBlfZlib);
    store_u32(h.data() + 24, static_cast<std::uint32_t>(used_));
    if (auto w = out_.write(std::string_view(reinterpret_cast<const char*>(h.data()), kBlfContainerHeaderSize)); !w) return w;
    if (auto w = out_.write(std::string_view(reinterpret_cast<const char*>(compressed_.data()), length)); !w) return w;
    // Vector's padding after a container: (object size % 4) bytes, as CANoe and python-can read it.
    if (auto w = out_.write(std::string_view(reinterpret_cast<const char*>(h.data() + kBlfContainerHeaderSize),
                                             object_size % 4));
        !w)
      return w;
    uncompressed_total_ += kBlfContainerHeaderSize + used_;
    used_ = 0;
    return {};
  }

  ByteOutput& out_;
  ChannelAssigner channels_;
  std::vector<std::uint8_t> data_;        // the open container's data
  std::size_t used_ = 0;
  std::vector<std::uint8_t> compressed_;
  std::uint64_t objects_ = 0;
  std::uint64_t uncompressed_total_ = kBlfFileHeaderSize;
  LogClock clock_;
  std::int64_t last_ns_ = 0;
};

}  // namespace

Result<std::unique_ptr<Encoder>, Error> make_blf_encoder(ByteOutput& out, const ChannelMap& channels) {
  auto encoder = std::make_unique<BlfEncoder>(out, channels);
  if (auto started = encoder->start(); !started) return unexpected(started.error());
  return std::unique_ptr<Encoder>(std::move(encoder));
}

}  // namespace anglegw::protocol::detail
