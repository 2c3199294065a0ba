#include "anglegw/protocol/command_mac.hpp"

#include <openssl/core_names.h>
#include <openssl/evp.h>
#include <openssl/params.h>

namespace anglegw::protocol {

struct CommandAuthenticator::Context {
  EVP_MAC* mac = nullptr;
  EVP_MAC_CTX* ctx = nullptr;
  ~Context() {
    EVP_MAC_CTX_free(ctx);
    EVP_MAC_free(mac);
  }
};

namespace {
int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

std::optional<CommandKey> parse_command_key(std::string_view hex) noexcept {
  CommandKey key{};
  if (hex.size() != 2 * key.size()) return std::nullopt;
  for (std::size_t i = 0; i < key.size(); ++i) {
    const int high = hex_value(hex[2 * i]), low = hex_value(hex[2 * i + 1]);
    if (high < 0 || low < 0) return std::nullopt;
    key[i] = static_cast<std::uint8_t>(high * 16 + low);
  }
  return key;
}

CommandAuthenticator::CommandAuthenticator(std::unique_ptr<Context> context) noexcept : context_(std::move(context)) {}
CommandAuthenticator::CommandAuthenticator(CommandAuthenticator&&) noexcept = default;
CommandAuthenticator& CommandAuthenticator::operator=(CommandAuthenticator&&) noexcept = default;
CommandAuthenticator::~CommandAuthenticator() = default;

Result<CommandAuthenticator, Error> CommandAuthenticator::create(const CommandKey& key) {
  auto context = std::make_unique<Context>();
  context->mac = EVP_MAC_fetch(nullptr, "CMAC", nullptr);
  if (context->mac != nullptr) context->ctx = EVP_MAC_CTX_new(context->mac);
  if (context->ctx == nullptr) return unexpected(Error::io("libcrypto: no CMAC"));
  char cipher[] = "AES-128-CBC";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0), OSSL_PARAM_END};
  if (EVP_MAC_init(context->ctx, key.data(), key.size(), params) != 1) {
    return unexpected(Error::io("libcrypto: AES-128 CMAC does not initialise"));
  }
  return CommandAuthenticator(std::move(context));
}

std::optional<std::array<std::uint8_t, 16>> CommandAuthenticator::cmac(const std::uint8_t* data,
                                                                       std::size_t length) const noexcept {
  std::array<std::uint8_t, 16> out{};
  std::size_t written = 0;
  // A null key restarts the context with the key set in create(): no allocation.
  if (!context_ || EVP_MAC_init(context_->ctx, nullptr, 0, nullptr) != 1) return std::nullopt;
  if (EVP_MAC_update(context_->ctx, data, length) != 1) return std::nullopt;
  if (EVP_MAC_final(context_->ctx, out.data(), &written, out.size()) != 1 || written != out.size()) return std::nullopt;
  return out;
}

std::optional<std::uint32_t> CommandAuthenticator::mac(std::uint16_t data_id, std::uint8_t command,
                                                       std::uint8_t sequence, std::uint32_t freshness) const noexcept {
  const auto input = command_mac_input(data_id, command, sequence, freshness);
  const auto full = cmac(input.data(), input.size());
  if (!full) return std::nullopt;
  // Bytes 5..7 of CALIB_CMD are the CMAC's first three bytes in order: an Intel signal's value.
  return std::uint32_t{(*full)[0]} | (std::uint32_t{(*full)[1]} << 8) | (std::uint32_t{(*full)[2]} << 16);
}

}  // namespace anglegw::protocol
