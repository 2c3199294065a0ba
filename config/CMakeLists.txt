# The one TOML reader (typed keys, finite ranges, file:line:col errors), the gateway's config
# model and the signal binding built from it. Knows no sockets and no daemon.
file(GLOB ANGLEGW_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_config STATIC ${ANGLEGW_CONFIG_SOURCES})
target_include_directories(anglegw_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_config PUBLIC anglegw_protocol anglegw_dbc anglegw_common tomlplusplus::tomlplusplus
  PRIVATE fmt::fmt)
