#pragma once
// An independent BLF generator for tests: objects packed field by field from the layout python-can,
// vector_blf and Wireshark document (not through anglegw's writer), in containers of any size,
// zlib-compressed or not, with object header versions 1, 2 and 3 and 10 µs or 1 ns timestamps.
// It makes the files anglegw's writer never writes: CAN_MESSAGE2, CAN_FD_MESSAGE, CAN_ERROR,
// unknown objects, objects outside containers, objects split across containers, damaged files.

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace anglegw::test {

// The file header's SYSTEMTIME of the measurement start.
struct BlfStart {
  int year = 2023, month = 11, weekday = 2, day = 14, hour = 22, minute = 13, second = 20, millisecond = 0;
};

class BlfBuilder {
 public:

  // One object into the stream that goes into containers. `version` 1, 2 or 3; `ten_us` picks the
  // 10 µs timestamp unit (else 1 ns).
  void object(std::uint32_t type, const std::string& body, std::uint64_t stamp, int version = 1, bool ten_us = false,
              std::string* into = nullptr) {
    std::string o;
    const std::uint16_t header = version == 2 ? 40 : 32;
    o += "LOBJ";
    u16(o, header);
    u16(o, static_cast<std::uint16_t>(version));
    u32(o, static_cast<std::uint32_t>(header + body.size()));
    u32(o, type);
    u32(o, ten_us ? 1 : 2);
    if (version == 2) {
      o += '\0';
      o += '\0';
      u16(o, 0);
      u64(o, stamp);
      u64(o, 0);
    } else {
      u16(o, version == 3 ? static_cast<std::uint16_t>(body.size()) : 0);
      u16(o, 0);
      u64(o, stamp);
    }
    o += body;
    (into != nullptr ? *into : stream_) += o;
  }

  // Body of CAN_MESSAGE / CAN_MESSAGE2 (the latter with its 8-byte trailer).
  static std::string can_message(std::uint16_t channel, std::uint8_t flags, std::uint8_t dlc, std::uint32_t id,
                                 const std::vector<std::uint8_t>& data, bool message2 = false) {
    std::string b;
    u16(b, channel);
    b += static_cast<char>(flags);
    b += static_cast<char>(dlc);
    u32(b, id);
    bytes(b, data, 8);
    if (message2) b += std::string(8, '\0');
    return b;
  }

  // Body of CAN_FD_MESSAGE (64 data bytes always, then 4 reserved).
  static std::string can_fd_message(std::uint16_t channel, std::uint8_t flags, std::uint8_t dlc, std::uint32_t id,
                                    std::uint8_t fd_flags, const std::vector<std::uint8_t>& data) {
    std::string b;
    u16(b, channel);
    b += static_cast<char>(flags);
    b += static_cast<char>(dlc);
    u32(b, id);
    u32(b, 0);
    b += '\0';
    b += static_cast<char>(fd_flags);
    b += static_cast<char>(data.size());
    b += '\0';
    u32(b, 0);
    bytes(b, data, 64);
    u32(b, 0);
    return b;
  }

  // Body of CAN_FD_MESSAGE_64 (`held` data bytes stored, default all).
  static std::string can_fd_message64(std::uint8_t channel, std::uint8_t dlc, std::uint32_t id, std::uint32_t flags,
                                      std::uint8_t dir, const std::vector<std::uint8_t>& data, int held = -1) {
    std::string b;
    b += static_cast<char>(channel);
    b += static_cast<char>(dlc);
    b += static_cast<char>(data.size());
    b += '\0';
    u32(b, id);
    u32(b, 0);
    u32(b, flags);
    for (int i = 0; i < 4; ++i) u32(b, 0);
    u16(b, 0);
    b += static_cast<char>(dir);
    b += '\0';
    u32(b, 0);
    bytes(b, data, held < 0 ? data.size() : static_cast<std::size_t>(held));
    return b;
  }

  static std::string can_error_ext(std::uint16_t channel, std::uint32_t id, const std::vector<std::uint8_t>& data) {
    std::string b;
    u16(b, channel);
    u16(b, 0);
    u32(b, 0);
    b += '\0';
    b += '\0';
    b += static_cast<char>(8);
    b += '\0';
    u32(b, 0);
    u32(b, id);
    u16(b, 0);
    u16(b, 0);
    bytes(b, data, 8);
    return b;
  }

  // The file: header, the objects given to top_level() first, then the stream in containers of
  // `container_data` bytes (objects split where a container ends), zlib or stored.
  std::string file(std::size_t container_data = 128 * 1024, bool zlib = true, BlfStart start = BlfStart{}) const {
    std::string out;
    out += "LOGG";
    u32(out, 144);
    out += std::string("\x05\x00\x00\x00\x02\x06\x08\x01", 8);
    u64(out, 0);
    u64(out, 0);
    u32(out, 0);
    u32(out, 0);
    for (int v : {start.year, start.month, start.weekday, start.day, start.hour, start.minute, start.second, start.millisecond})
      u16(out, static_cast<std::uint16_t>(v));
    for (int i = 0; i < 8; ++i) u16(out, 0);
    out.resize(144, '\0');
    out += top_;
    for (std::size_t pos = 0; pos < stream_.size(); pos += container_data) {
      const std::string chunk = stream_.substr(pos, container_data);
      std::string payload = chunk;
      if (zlib) {
        uLongf length = compressBound(static_cast<uLong>(chunk.size()));
        payload.assign(length, '\0');
        compress2(reinterpret_cast<Bytef*>(payload.data()), &length, reinterpret_cast<const Bytef*>(chunk.data()),
                  static_cast<uLong>(chunk.size()), 6);
        payload.resize(length);
      }
      const auto size = static_cast<std::uint32_t>(32 + payload.size());
      out += "LOBJ";
      u16(out, 16);
      u16(out, 1);
      u32(out, size);
      u32(out, 10);
      u16(out, zlib ? 2 : 0);
      out += std::string(6, '\0');
      u32(out, static_cast<std::uint32_t>(chunk.size()));
      u32(out, 0);
      out += payload;
      out += std::string(size % 4, '\0');
    }
    return out;
  }

  // An object placed before the containers, outside any.
  void top_level(std::uint32_t type, const std::string& body, std::uint64_t stamp) { object(type, body, stamp, 1, false, &top_); }
  // Raw bytes into the stream (padding, junk).
  void raw(const std::string& bytes) { stream_ += bytes; }

  static void u16(std::string& s, std::uint16_t v) {
    s += static_cast<char>(v & 0xFF);
    s += static_cast<char>(v >> 8);
  }
  static void u32(std::string& s, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
  }
  static void u64(std::string& s, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
  }

 private:
  static void bytes(std::string& s, const std::vector<std::uint8_t>& data, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) s += static_cast<char>(i < data.size() ? data[i] : 0);
  }

  std::string stream_;
  std::string top_;
};

}  // namespace anglegw::test
