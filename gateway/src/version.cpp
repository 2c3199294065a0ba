#include "anglegw/gateway/version.hpp"

namespace anglegw::gateway {

const char* version() { return ANGLEGW_VERSION; }

}  // namespace anglegw::gateway
