# DBC parser, model, compiled signal codec, exporters (JSON dump, Markdown) and the shipped
# anglegw.dbc compiled in. Knows nothing of sockets or calibration.
file(GLOB ANGLEGW_DBC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# The shipped DBC is compiled in, so every command works with no file beside the binary.
set(ANGLEGW_EMBEDDED_DBC ${CMAKE_CURRENT_BINARY_DIR}/embedded_anglegw_dbc.cpp)
add_custom_command(OUTPUT ${ANGLEGW_EMBEDDED_DBC}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/anglegw.dbc -DOUTPUT=${ANGLEGW_EMBEDDED_DBC}
          -DNAMESPACE=anglegw::dbc -DFUNCTION=embedded_anglegw_dbc -P ${ANGLEGW_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/anglegw.dbc ${ANGLEGW_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding dbc/anglegw.dbc")
add_library(anglegw_dbc STATIC ${ANGLEGW_DBC_SOURCES} ${ANGLEGW_EMBEDDED_DBC})
target_include_directories(anglegw_dbc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_dbc PUBLIC anglegw_common PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
