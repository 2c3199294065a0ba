# The daemon pipeline, config and the one CLI `anglegw` with its subcommands.
file(GLOB ANGLEGW_GATEWAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The shipped DBC is compiled in, so `anglegw run` works with no files beside it.
set(ANGLEGW_EMBEDDED_DBC ${CMAKE_CURRENT_BINARY_DIR}/embedded_anglegw_dbc.cpp)
add_custom_command(OUTPUT ${ANGLEGW_EMBEDDED_DBC}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${ANGLEGW_SOURCE_DIR}/dbc/anglegw.dbc -DOUTPUT=${ANGLEGW_EMBEDDED_DBC}
          -DNAMESPACE=anglegw::gateway -DFUNCTION=embedded_anglegw_dbc -P ${ANGLEGW_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${ANGLEGW_SOURCE_DIR}/dbc/anglegw.dbc ${ANGLEGW_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding dbc/anglegw.dbc")
add_library(anglegw_gateway STATIC ${ANGLEGW_GATEWAY_SOURCES} ${ANGLEGW_EMBEDDED_DBC})
target_include_directories(anglegw_gateway PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(anglegw_gateway PUBLIC
  ANGLEGW_VERSION="${PROJECT_VERSION}"
  ANGLEGW_DEFAULT_DBC="${ANGLEGW_SOURCE_DIR}/dbc/anglegw.dbc")
target_link_libraries(anglegw_gateway PUBLIC anglegw_protocol anglegw_calib anglegw_dbc
  tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
anglegw_precompile(anglegw_gateway <nlohmann/json.hpp> <spdlog/spdlog.h>)
if(SYSTEMD_FOUND)
  target_link_libraries(anglegw_gateway PUBLIC PkgConfig::SYSTEMD)
  target_compile_definitions(anglegw_gateway PUBLIC ANGLEGW_HAVE_SYSTEMD=1)
endif()

file(GLOB ANGLEGW_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(anglegw ${ANGLEGW_CLI_SOURCES})
target_link_libraries(anglegw PRIVATE anglegw_gateway CLI11::CLI11)
anglegw_precompile(anglegw <CLI/CLI.hpp> <nlohmann/json.hpp> <spdlog/spdlog.h>)
set_target_properties(anglegw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
