#include "anglegw/protocol/e2e.hpp"

#include <string>

#include "anglegw/protocol/crc.hpp"

namespace anglegw::protocol {

namespace {

std::uint8_t checksum_none(const E2eConfig& /*config*/, std::span<const std::uint8_t> /*payload*/) noexcept {
  return 0;
}

// The CRCs run over every byte except the checksum byte, in ascending order, then (optionally) a
// data id.
std::uint8_t checksum_crc8h2f(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  return crc8_skip_then_id(kCrc8H2f, payload, config.checksum.byte, config.append_data_id, config.data_id);
}

std::uint8_t checksum_autosar_p2(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  const std::uint8_t counter = config.counter.present() ? config.counter.read(payload) : 0;
  return crc8_skip_then_id(kCrc8H2f, payload, config.checksum.byte, true,
                           config.data_id_list[counter & 0x0Fu]);
}

std::uint8_t checksum_sae_j1850(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  return crc8_skip_then_id(kCrc8SaeJ1850, payload, config.checksum.byte, config.append_data_id,
                           config.data_id);
}

std::uint8_t checksum_xor(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  std::uint8_t x = config.append_data_id ? config.data_id : 0;
  for (std::size_t i = 0; i < payload.size(); ++i) {
    if (i != config.checksum.byte) {
      x = static_cast<std::uint8_t>(x ^ payload[i]);
    }
  }
  return x;
}

std::uint8_t checksum_hyundai_sas11(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  std::uint8_t x = 0;
  for (std::size_t i = 0; i < payload.size(); ++i) {
    std::uint8_t byte = payload[i];
    if (i == config.checksum.byte) {
      byte = static_cast<std::uint8_t>(byte & ~config.checksum.mask());
    }
    x = static_cast<std::uint8_t>(x ^ byte);
  }
  return static_cast<std::uint8_t>((x ^ (x >> 4)) & 0x0Fu);
}

// Indexed by E2eAlgorithm (kCustom is resolved from the config).
constexpr std::array<ChecksumFunction, kE2eAlgorithmCount> kChecksumTable{
    checksum_none,          checksum_crc8h2f, checksum_autosar_p2, checksum_sae_j1850, checksum_xor,
    checksum_hyundai_sas11, nullptr,
};

struct AlgorithmName {
  std::string_view name;
  E2eAlgorithm algorithm;
};
constexpr std::array<AlgorithmName, 11> kAlgorithmNames{{
    {"none", E2eAlgorithm::kNone},
    {"crc8h2f", E2eAlgorithm::kCrc8H2f},
    {"autosar_p2", E2eAlgorithm::kAutosarP2},
    {"crc8_sae_j1850", E2eAlgorithm::kCrc8SaeJ1850},
    {"xor", E2eAlgorithm::kXor},
    {"hyundai_sas11", E2eAlgorithm::kHyundaiSas11},
    {"custom", E2eAlgorithm::kCustom},
    // aliases, parse only
    {"crc8_h2f", E2eAlgorithm::kCrc8H2f},
    {"e2e_p2", E2eAlgorithm::kAutosarP2},
    {"profile2", E2eAlgorithm::kAutosarP2},
    {"j1850", E2eAlgorithm::kCrc8SaeJ1850},
}};

std::string describe(const ByteField& f) {
  return "byte " + std::to_string(f.byte) + " bits " + std::to_string(f.shift) + ".." +
         std::to_string(f.shift + f.width - 1);
}

}  // namespace

std::string_view to_string(E2eAlgorithm algorithm) noexcept {
  const auto index = static_cast<std::size_t>(algorithm);
  return index < kE2eAlgorithmCount ? kAlgorithmNames[index].name : std::string_view("?");
}

std::optional<E2eAlgorithm> parse_e2e_algorithm(std::string_view name) noexcept {
  for (const auto& entry : kAlgorithmNames) {
    if (entry.name == name) {
      return entry.algorithm;
    }
  }
  return std::nullopt;
}

std::string_view to_string(E2eStatus status) noexcept {
  switch (status) {
    case E2eStatus::kOk:
      return "ok";
    case E2eStatus::kInitial:
      return "initial";
    case E2eStatus::kLost:
      return "lost";
    case E2eStatus::kResync:
      return "resync";
    case E2eStatus::kRepeated:
      return "repeated";
    case E2eStatus::kCrcError:
      return "crc_error";
    case E2eStatus::kLengthError:
      return "length_error";
  }
  return "?";
}

Result<void, Error> validate(const E2eConfig& config) {
  const auto fail = [](std::string why) { return unexpected(Error::bad_data(std::move(why))); };
  if (static_cast<std::size_t>(config.algorithm) >= kE2eAlgorithmCount) {
    return fail("unknown E2E algorithm");
  }
  const auto check_field = [&](const ByteField& f, std::string_view what) -> std::string {
    if (!f.present()) {
      return {};
    }
    if (f.width > 8 || f.shift + f.width > 8) {
      return std::string(what) + " must lie within one byte";
    }
    if (f.byte >= kMaxFdLength) {
      return std::string(what) + " lies beyond 64 bytes";
    }
    if (config.length != 0 && f.byte >= config.length) {
      return std::string(what) + " (" + describe(f) + ") lies beyond the " + std::to_string(config.length) +
             "-byte payload";
    }
    return {};
  };
  if (auto why = check_field(config.counter, "counter"); !why.empty()) {
    return fail(why);
  }
  if (auto why = check_field(config.checksum, "checksum"); !why.empty()) {
    return fail(why);
  }

  switch (config.algorithm) {
    case E2eAlgorithm::kNone:
      break;
    case E2eAlgorithm::kCrc8H2f:
    case E2eAlgorithm::kAutosarP2:
    case E2eAlgorithm::kCrc8SaeJ1850:
    case E2eAlgorithm::kXor:
      if (config.checksum.width != 8 || config.checksum.shift != 0) {
        return fail(std::string(to_string(config.algorithm)) + " needs a byte-aligned 8-bit checksum, not " +
                    (config.checksum.present() ? describe(config.checksum) : std::string("none")));
      }
      break;
    case E2eAlgorithm::kHyundaiSas11:
      if (config.checksum.width != 4 || (config.checksum.shift != 0 && config.checksum.shift != 4)) {
        return fail("hyundai_sas11 needs a 4-bit checksum in one nibble");
      }
      break;
    case E2eAlgorithm::kCustom:
      if (config.custom == nullptr) {
        return fail("custom E2E algorithm without a function");
      }
      if (!config.checksum.present()) {
        return fail("custom E2E algorithm without a checksum field");
      }
      break;
  }
  if (config.algorithm == E2eAlgorithm::kAutosarP2 &&
      (!config.counter.present() || config.counter.width != 4)) {
    return fail("autosar_p2 needs a 4-bit counter to index the DataIDList");
  }
  if (config.counter.present() && config.checksum.present() && config.counter.byte == config.checksum.byte &&
      (config.counter.mask() & config.checksum.mask()) != 0) {
    return fail("counter and checksum overlap");
  }
  if (config.counter.present()) {
    if (config.max_delta < 1) {
      return fail("max_delta must be at least 1");
    }
    if (config.max_delta >= config.counter_modulus()) {
      return fail("max_delta " + std::to_string(config.max_delta) + " must be below the counter modulus " +
                  std::to_string(config.counter_modulus()));
    }
  }
  if (config.timeout_ns < 0) {
    return fail("timeout must not be negative");
  }
  return {};
}

ChecksumFunction checksum_function(const E2eConfig& config) noexcept {
  if (config.algorithm == E2eAlgorithm::kCustom) {
    return config.custom;
  }
  if (config.algorithm == E2eAlgorithm::kNone) {
    return nullptr;
  }
  const auto index = static_cast<std::size_t>(config.algorithm);
  return index < kE2eAlgorithmCount ? kChecksumTable[index] : nullptr;
}

std::uint8_t compute_checksum(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  const ChecksumFunction fn = checksum_function(config);
  if (fn == nullptr || !config.checksum.present() || payload.size() <= config.checksum.byte) {
    return 0;
  }
  const auto width_mask = static_cast<std::uint8_t>((1u << config.checksum.width) - 1u);
  return static_cast<std::uint8_t>(fn(config, payload) & width_mask);
}

bool checksum_ok(const E2eConfig& config, std::span<const std::uint8_t> payload) noexcept {
  if (checksum_function(config) == nullptr || !config.checksum.present()) {
    return true;
  }
  if (payload.size() <= config.checksum.byte) {
    return false;
  }
  return config.checksum.read(payload) == compute_checksum(config, payload);
}

void seal(const E2eConfig& config, std::span<std::uint8_t> payload, std::uint8_t counter) noexcept {
  if (config.counter.present() && payload.size() > config.counter.byte) {
    config.counter.write(payload, counter);
  }
  if (checksum_function(config) != nullptr && config.checksum.present() &&
      payload.size() > config.checksum.byte) {
    config.checksum.write(payload, compute_checksum(config, payload));
  }
}

E2eResult E2eChecker::check(std::span<const std::uint8_t> payload, std::int64_t timestamp_ns) noexcept {
  ++counters_.frames;
  E2eResult result;
  const bool length_ok = config_.length != 0
                             ? payload.size() == config_.length
                             : (!config_.counter.present() || payload.size() > config_.counter.byte) &&
                                   (!config_.checksum.present() || payload.size() > config_.checksum.byte);
  if (!length_ok) {
    ++counters_.length_error;
    result.status = E2eStatus::kLengthError;
    return result;
  }
  if (!checksum_ok(config_, payload)) {
    ++counters_.crc_error;
    result.status = E2eStatus::kCrcError;
    if (config_.counter.present()) {
      result.counter = config_.counter.read(payload);
    }
    return result;
  }
  if (!config_.counter.present()) {
    // Nothing to sequence: every frame with a good checksum is in order.
    result.status = has_last_ ? E2eStatus::kOk : E2eStatus::kInitial;
    ++(has_last_ ? counters_.ok : counters_.initial);
    has_last_ = true;
    last_timestamp_ns_ = timestamp_ns;
    return result;
  }

  const std::uint8_t counter = config_.counter.read(payload);
  result.counter = counter;
  if (!has_last_) {
    result.status = E2eStatus::kInitial;
    ++counters_.initial;
  } else if (config_.timeout_ns > 0 && timestamp_ns - last_timestamp_ns_ > config_.timeout_ns) {
    result.status = E2eStatus::kResync;
    ++counters_.resync;
    ++counters_.resync_timeout;
  } else {
    const unsigned modulus = config_.counter_modulus();
    const unsigned d = (counter + modulus - last_counter_) % modulus;
    if (d == 0) {
      ++counters_.repeated;
      result.status = E2eStatus::kRepeated;
      return result;  // rejected: history unchanged
    }
    if (d == 1) {
      result.status = E2eStatus::kOk;
      ++counters_.ok;
    } else if (d <= config_.max_delta) {
      result.status = E2eStatus::kLost;
      result.lost = static_cast<std::uint8_t>(d - 1);
      ++counters_.lost_events;
      counters_.lost_frames += d - 1;
    } else {
      result.status = E2eStatus::kResync;
      ++counters_.resync;
    }
  }
  has_last_ = true;
  last_counter_ = counter;
  last_timestamp_ns_ = timestamp_ns;
  return result;
}

std::uint8_t E2eSealer::seal(std::span<std::uint8_t> payload) noexcept {
  const unsigned modulus = config_.counter_modulus();
  const std::uint8_t counter = modulus != 0 ? static_cast<std::uint8_t>(next_ % modulus) : 0;
  protocol::seal(config_, payload, counter);
  next_ = modulus != 0 ? static_cast<std::uint8_t>((counter + 1u) % modulus) : 0;
  return counter;
}

}  // namespace anglegw::protocol
