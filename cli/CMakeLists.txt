# The `anglegw` executable: one cmd_<name>.cpp per subcommand (flags, printing, exit codes).
file(GLOB ANGLEGW_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_executable(anglegw ${ANGLEGW_CLI_SOURCES})
target_link_libraries(anglegw PRIVATE anglegw_gateway anglegw_sim anglegw_eol CLI11::CLI11)
anglegw_precompile(anglegw <CLI/CLI.hpp> <nlohmann/json.hpp> <spdlog/spdlog.h>)
set_target_properties(anglegw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
