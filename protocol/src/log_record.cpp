#include "anglegw/protocol/log_record.hpp"

#include <algorithm>
#include <cstring>

namespace anglegw::protocol {

std::string_view LogRecord::interface_name() const {
  return {interface.data(), ::strnlen(interface.data(), kMaxInterfaceNameLength)};
}

void LogRecord::set_interface_name(std::string_view name) {
  interface.fill('\0');
  const std::size_t n = std::min(name.size(), kMaxInterfaceNameLength);
  std::copy_n(name.data(), n, interface.data());
}

}  // namespace anglegw::protocol
