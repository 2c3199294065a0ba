# EOL tools: bench-log pairing, EOL calibration, the calibration report and its SVG plots.
# Uses dbc, protocol, calib and config; never the daemon.
file(GLOB ANGLEGW_EOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_eol STATIC ${ANGLEGW_EOL_SOURCES})
target_include_directories(anglegw_eol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_eol PUBLIC anglegw_config anglegw_calib anglegw_protocol
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
anglegw_precompile(anglegw_eol <nlohmann/json.hpp>)
