# The sensor-ECU and EOL-bench simulator. Uses dbc, protocol, calib and config; never the daemon.
file(GLOB ANGLEGW_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_sim STATIC ${ANGLEGW_SIM_SOURCES})
target_include_directories(anglegw_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_sim PUBLIC anglegw_config anglegw_calib anglegw_protocol anglegw_dbc
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
