# The daemon: pipeline, gateway, live loop, replay, store writer, turn tracker, rate estimator.
file(GLOB ANGLEGW_GATEWAY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_gateway STATIC ${ANGLEGW_GATEWAY_SOURCES})
target_include_directories(anglegw_gateway PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_gateway PUBLIC anglegw_config anglegw_protocol anglegw_calib anglegw_dbc
  nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
anglegw_precompile(anglegw_gateway <nlohmann/json.hpp> <spdlog/spdlog.h>)
if(SYSTEMD_FOUND)
  target_link_libraries(anglegw_gateway PUBLIC PkgConfig::SYSTEMD)
  target_compile_definitions(anglegw_gateway PUBLIC ANGLEGW_HAVE_SYSTEMD=1)
endif()
