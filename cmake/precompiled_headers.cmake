# Precompiled headers for the heavy third-party and standard headers: a cold build parses gtest,
# nlohmann-json, CLI11 and spdlog once per target instead of once per file. On in the CI presets
# (time-bound), off by default so everyday builds keep every file's includes honest.
option(ANGLEGW_PCH "Precompile heavy headers per target" OFF)

set(ANGLEGW_PCH_STD <algorithm> <array> <chrono> <cmath> <cstdint> <cstdio> <filesystem> <fstream>
    <functional> <map> <memory> <optional> <span> <sstream> <string> <string_view> <vector>)

function(anglegw_precompile target)
  if(ANGLEGW_PCH)
    target_precompile_headers(${target} PRIVATE ${ANGLEGW_PCH_STD} ${ARGN})
  endif()
endfunction()
