#pragma once

namespace anglegw::gateway {

// The project version, as in CMakeLists.txt.
const char* version();

}  // namespace anglegw::gateway
