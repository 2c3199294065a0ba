#pragma once
// End-to-end protection of CAN payloads: an alive counter and a checksum per message.
//
// Receiver side: one E2eChecker per protected input message. check() returns a status per
// frame and keeps counters by reason:
//   - wrong length                          -> kLengthError (rejected)
//   - wrong checksum                        -> kCrcError    (rejected)
//   - d = (counter - last accepted) mod 2^w:
//       d == 0                              -> kRepeated    (rejected)
//       1                                   -> kOk
//       2 .. max_delta                      -> kLost        (accepted; d - 1 frames lost)
//       > max_delta, or first after timeout -> kResync      (accepted, counted, flagged)
//   - first frame ever (or after reset())   -> kInitial     (accepted)
// A rejected frame does not change the counter state.
//
// Sender side: E2eSealer writes the next counter and then the checksum into an encoded payload.
//
// Checksum algorithms are selected per message (E2eConfig::algorithm) through a function table;
// E2eAlgorithm::kCustom plugs in any `ChecksumFunction`. All per-frame work is allocation-free.
//
//   kCrc8H2f      CRC-8H2F over every payload byte except the checksum byte, in ascending order,
//                 then the data id byte (the project default; anglegw.dbc's `DataID` attribute).
//   kAutosarP2    AUTOSAR E2E Profile 2: as kCrc8H2f, but the data id is data_id_list[counter]
//                 (VW MQB, e.g. LWI_01 whose list is 0x86 sixteen times).
//   kCrc8SaeJ1850 CRC-8 SAE-J1850 (0x1D, init 0xFF, final XOR 0xFF), same byte order and data id.
//   kXor          XOR of every payload byte except the checksum byte, XOR the data id.
//   kHyundaiSas11 4-bit checksum of Hyundai/Kia SAS11: XOR of every 4-bit nibble of the payload
//                 except the checksum nibble itself (the counter nibble included).
//   kNone         no checksum (a counter, if configured, is still checked).
// For the CRC and XOR algorithms, append_data_id = false leaves the data id out.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/frame.hpp"

namespace anglegw::protocol {

enum class E2eAlgorithm : std::uint8_t {
  kNone,
  kCrc8H2f,
  kAutosarP2,
  kCrc8SaeJ1850,
  kXor,
  kHyundaiSas11,
  kCustom,
};
inline constexpr std::size_t kE2eAlgorithmCount = 7;

// Config names: "none", "crc8h2f", "autosar_p2", "crc8_sae_j1850", "xor", "hyundai_sas11",
// "custom". parse also accepts "e2e_p2", "profile2", "j1850" and "crc8_h2f".
[[nodiscard]] std::string_view to_string(E2eAlgorithm algorithm) noexcept;
[[nodiscard]] std::optional<E2eAlgorithm> parse_e2e_algorithm(std::string_view name) noexcept;

// A field inside one payload byte: bits [shift, shift + width) of payload[byte], bit 0 = LSB.
// width 0 means "no such field".
struct ByteField {
  std::uint8_t byte = 0;
  std::uint8_t shift = 0;
  std::uint8_t width = 0;

  [[nodiscard]] constexpr bool present() const noexcept { return width != 0; }
  [[nodiscard]] constexpr std::uint8_t mask() const noexcept {
    return static_cast<std::uint8_t>(((1u << width) - 1u) << shift);
  }
  [[nodiscard]] constexpr std::uint8_t read(std::span<const std::uint8_t> payload) const noexcept {
    return static_cast<std::uint8_t>((payload[byte] & mask()) >> shift);
  }
  constexpr void write(std::span<std::uint8_t> payload, std::uint8_t value) const noexcept {
    payload[byte] = static_cast<std::uint8_t>((payload[byte] & ~mask()) | ((value << shift) & mask()));
  }
  friend constexpr bool operator==(const ByteField&, const ByteField&) = default;
};

struct E2eConfig;
// A checksum algorithm: the checksum of `payload` (whose checksum field is ignored), right-aligned
// in the field's width.
using ChecksumFunction = std::uint8_t (*)(const E2eConfig& config,
                                          std::span<const std::uint8_t> payload) noexcept;

inline constexpr std::int64_t kDefaultInputErrorHoldNs = 100'000'000;  // 100 ms

struct E2eConfig {
  E2eAlgorithm algorithm = E2eAlgorithm::kCrc8H2f;
  ByteField checksum{0, 0, 8};  // anglegw.dbc: CRC in byte 0
  ByteField counter{1, 0, 4};   // anglegw.dbc: COUNTER in the low nibble of byte 1; width 0: none
  std::uint8_t data_id = 0;
  std::array<std::uint8_t, 16> data_id_list{};  // kAutosarP2, indexed by the counter
  bool append_data_id = true;                   // kCrc8H2f, kCrc8SaeJ1850, kXor
  std::uint8_t length = 8;            // expected payload length; 0: any length that holds the fields
  std::uint8_t max_delta = 3;         // largest counter step accepted without resynchronising (>= 1)
  std::int64_t timeout_ns = 0;        // > 0: a frame this long after the last accepted one resyncs
  ChecksumFunction custom = nullptr;  // kCustom

  // The counter's modulus (16 for 4 bits); 0 without a counter.
  [[nodiscard]] constexpr unsigned counter_modulus() const noexcept {
    return counter.present() ? 1u << counter.width : 0u;
  }
};

// Start-up check of a configuration: fields inside the length, checksum width fits the
// algorithm (8 bits for the CRC and XOR ones, a nibble for kHyundaiSas11), counter 1-8 bits,
// no overlap of checksum and counter, max_delta within the counter's range, custom set when used.
[[nodiscard]] Result<void, Error> validate(const E2eConfig& config);

// The function-table entry of an algorithm (nullptr for kNone, config.custom for kCustom).
[[nodiscard]] ChecksumFunction checksum_function(const E2eConfig& config) noexcept;
// The checksum `payload` should carry under `config` (0 for kNone).
[[nodiscard]] std::uint8_t compute_checksum(const E2eConfig& config,
                                            std::span<const std::uint8_t> payload) noexcept;
// Writes `counter` (taken modulo the counter's range) and then the checksum into `payload`.
void seal(const E2eConfig& config, std::span<std::uint8_t> payload, std::uint8_t counter) noexcept;
// True when the payload's checksum field matches (always for kNone).
[[nodiscard]] bool checksum_ok(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept;

enum class E2eStatus : std::uint8_t {
  kOk,           // next counter value, checksum right
  kInitial,      // first frame since construction or reset(): accepted, no history
  kLost,         // accepted; E2eResult::lost frames were missing before it
  kResync,       // accepted after a counter jump > max_delta or a timeout
  kRepeated,     // rejected: same counter as the last accepted frame
  kCrcError,     // rejected: checksum mismatch
  kLengthError,  // rejected: payload length differs from the configured one
};
[[nodiscard]] std::string_view to_string(E2eStatus status) noexcept;
[[nodiscard]] constexpr bool is_accepted(E2eStatus status) noexcept {
  return status <= E2eStatus::kResync;
}
// Whether the gateway must raise INPUT_ERROR for this frame: any rejection, loss or resync.
[[nodiscard]] constexpr bool raises_input_error(E2eStatus status) noexcept {
  return status != E2eStatus::kOk && status != E2eStatus::kInitial;
}

struct E2eResult {
  E2eStatus status = E2eStatus::kOk;
  std::uint8_t counter = 0;  // the frame's counter value (0 without a counter)
  std::uint8_t lost = 0;     // kLost: frames missing before this one
  [[nodiscard]] constexpr bool accepted() const noexcept { return is_accepted(status); }
};

struct E2eCounters {
  std::uint64_t frames = 0;  // every frame checked
  std::uint64_t ok = 0;
  std::uint64_t initial = 0;
  std::uint64_t lost_events = 0;     // frames with status kLost
  std::uint64_t lost_frames = 0;     // sum of E2eResult::lost
  std::uint64_t resync = 0;          // all resynchronisations ...
  std::uint64_t resync_timeout = 0;  // ... of which after a timeout
  std::uint64_t repeated = 0;
  std::uint64_t crc_error = 0;
  std::uint64_t length_error = 0;
  [[nodiscard]] constexpr std::uint64_t accepted() const noexcept {
    return ok + initial + lost_events + resync;
  }
  [[nodiscard]] constexpr std::uint64_t rejected() const noexcept {
    return repeated + crc_error + length_error;
  }
};

class E2eChecker {
 public:
  E2eChecker() = default;
  explicit E2eChecker(const E2eConfig& config) noexcept : config_(config) {}

  // `timestamp_ns` only matters when config().timeout_ns > 0.
  E2eResult check(std::span<const std::uint8_t> payload, std::int64_t timestamp_ns = 0) noexcept;
  E2eResult check(const Frame& frame) noexcept { return check(frame.payload(), frame.timestamp_ns); }
  // A frame refused before the checks (its FD flag or length is not its message's): counted as a
  // length error, the counter history untouched.
  E2eResult reject_length() noexcept {
    ++counters_.frames;
    ++counters_.length_error;
    E2eResult result;
    result.status = E2eStatus::kLengthError;
    return result;
  }

  // Forget the counter history: the next accepted frame is kInitial. Counters are kept.
  void reset() noexcept { has_last_ = false; }
  // A checker built from a new configuration (a reload) continues `previous`: its counts, and its
  // counter history when both read the same counter field (else the next frame is kInitial).
  void adopt_history(const E2eChecker& previous) noexcept {
    counters_ = previous.counters_;
    const bool same_counter = previous.config_.counter == config_.counter;
    has_last_ = previous.has_last_ && same_counter;
    last_counter_ = previous.last_counter_;
    last_timestamp_ns_ = previous.last_timestamp_ns_;
  }
  void clear_counters() noexcept { counters_ = {}; }

  [[nodiscard]] const E2eCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const E2eConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::optional<std::uint8_t> last_counter() const noexcept {
    return has_last_ ? std::optional<std::uint8_t>(last_counter_) : std::nullopt;
  }

 private:
  E2eConfig config_{};
  E2eCounters counters_{};
  std::int64_t last_timestamp_ns_ = 0;
  std::uint8_t last_counter_ = 0;
  bool has_last_ = false;
};

class E2eSealer {
 public:
  E2eSealer() = default;
  explicit E2eSealer(const E2eConfig& config, std::uint8_t first_counter = 0) noexcept
      : config_(config), next_(first_counter) {}

  // Writes the next counter and the checksum into an encoded payload; returns the counter used.
  std::uint8_t seal(std::span<std::uint8_t> payload) noexcept;

  [[nodiscard]] std::uint8_t next_counter() const noexcept { return next_; }
  // For fault injection: skip or repeat counter values.
  void set_next_counter(std::uint8_t counter) noexcept { next_ = counter; }
  [[nodiscard]] const E2eConfig& config() const noexcept { return config_; }

 private:
  E2eConfig config_{};
  std::uint8_t next_ = 0;
};

// INPUT_ERROR hold: stays active for hold_ns after the last trigger (>= 100 ms by default).
class InputErrorHold {
 public:
  explicit InputErrorHold(std::int64_t hold_ns = kDefaultInputErrorHoldNs) noexcept : hold_ns_(hold_ns) {}

  void trigger(std::int64_t now_ns) noexcept {
    last_ns_ = now_ns;
    armed_ = true;
  }
  // Triggers when the status calls for INPUT_ERROR; returns active(now_ns).
  bool update(E2eStatus status, std::int64_t now_ns) noexcept {
    if (raises_input_error(status)) {
      trigger(now_ns);
    }
    return active(now_ns);
  }
  [[nodiscard]] bool active(std::int64_t now_ns) const noexcept {
    return armed_ && now_ns - last_ns_ < hold_ns_;
  }
  void clear() noexcept { armed_ = false; }
  [[nodiscard]] std::int64_t hold_ns() const noexcept { return hold_ns_; }
  void set_hold_ns(std::int64_t hold_ns) noexcept { hold_ns_ = hold_ns; }

 private:
  std::int64_t hold_ns_;
  std::int64_t last_ns_ = 0;
  bool armed_ = false;
};

}  // namespace anglegw::protocol
