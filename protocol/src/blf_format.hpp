#pragma once
// Vector BLF layout the reader and the writer share (little-endian throughout).
//
//   file header  "LOGG", u32 header size (144), application and binlog versions (8 x u8),
//                u64 file size, u64 uncompressed size, u32 object count, u32 objects read,
//                SYSTEMTIME start, SYSTEMTIME last object (8 x u16 each, local time)
//   object       "LOBJ", u16 header size, u16 header version, u32 object size, u32 object type,
//                then (versions 1 and 3) u32 flags, u16, u16 object version, u64 timestamp or
//                (version 2) u32 flags, u8 timestamp status, u8, u16 object version, u64
//                timestamp, u64 original timestamp; flags 1: 10 µs units, 2: 1 ns units
//   LOG_CONTAINER "LOBJ" base header only, u16 compression (0 none, 2 zlib), 6 reserved, u32
//                uncompressed size, 4 reserved, then the data: a stream of objects that may run
//                over into the next container. After a container, (object size % 4) padding bytes.

#include <cstdint>
#include <cstring>

namespace anglegw::protocol::detail {

inline constexpr std::uint32_t kBlfFileHeaderSize = 144;
inline constexpr std::uint32_t kBlfMinFileHeaderSize = 72;  // up to the two SYSTEMTIMEs
inline constexpr std::uint32_t kBlfBaseHeaderSize = 16;
inline constexpr std::uint32_t kBlfObjectHeaderSize = 32;   // base + version 1
inline constexpr std::uint32_t kBlfContainerHeaderSize = 32;  // base + container fields

enum BlfObjectType : std::uint32_t {
  kBlfCanMessage = 1,
  kBlfCanError = 2,
  kBlfLogContainer = 10,
  kBlfCanErrorExt = 73,
  kBlfCanMessage2 = 86,
  kBlfCanFdMessage = 100,
  kBlfCanFdMessage64 = 101,
  kBlfCanFdError64 = 104,
};

inline constexpr std::uint16_t kBlfNoCompression = 0;
inline constexpr std::uint16_t kBlfZlib = 2;
inline constexpr std::uint32_t kBlfTimeTenMicros = 0x1;
inline constexpr std::uint32_t kBlfTimeOneNano = 0x2;

inline constexpr std::uint32_t kBlfExtendedId = 0x80000000u;
inline constexpr std::uint8_t kBlfCanFlagTx = 0x01;      // CAN_MESSAGE(2), CAN_FD_MESSAGE
inline constexpr std::uint8_t kBlfCanFlagRemote = 0x80;
inline constexpr std::uint8_t kBlfFdFlagEdl = 0x1;       // CAN_FD_MESSAGE's canfd flags
inline constexpr std::uint8_t kBlfFdFlagBrs = 0x2;
inline constexpr std::uint8_t kBlfFdFlagEsi = 0x4;
inline constexpr std::uint32_t kBlfFd64Remote = 0x0010;  // CAN_FD_MESSAGE_64's flags
inline constexpr std::uint32_t kBlfFd64Edl = 0x1000;
inline constexpr std::uint32_t kBlfFd64Brs = 0x2000;
inline constexpr std::uint32_t kBlfFd64Esi = 0x4000;

// Body sizes (after the object header).
inline constexpr std::uint32_t kBlfCanMessageBody = 16;      // channel, flags, dlc, id, data[8]
inline constexpr std::uint32_t kBlfCanFdMessageHead = 20;    // ... valid bytes, reserved; data[64] follows
inline constexpr std::uint32_t kBlfCanFd64Head = 40;         // ... crc; data follows
inline constexpr std::uint32_t kBlfCanErrorExtBody = 32;     // ..., id, flags ext, data[8]

[[nodiscard]] inline std::uint16_t load_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
[[nodiscard]] inline std::uint32_t load_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
[[nodiscard]] inline std::uint64_t load_u64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(load_u32(p)) | (static_cast<std::uint64_t>(load_u32(p + 4)) << 32);
}
inline void store_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void store_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void store_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
[[nodiscard]] inline bool is_object_signature(const std::uint8_t* p) { return std::memcmp(p, "LOBJ", 4) == 0; }

}  // namespace anglegw::protocol::detail
