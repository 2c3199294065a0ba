# DBC parser, model and compiled signal codec. Knows nothing of sockets or calibration.
file(GLOB ANGLEGW_DBC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_dbc STATIC ${ANGLEGW_DBC_SOURCES})
target_include_directories(anglegw_dbc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_dbc PUBLIC anglegw_common)
