# SocketCAN transport, log I/O (candump, ASC, BLF with Debian's zlib), E2E protection, command
# authentication (AES-CMAC with OpenSSL's libcrypto) and message roles. Uses dbc/, not calib/.
file(GLOB ANGLEGW_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_protocol STATIC ${ANGLEGW_PROTOCOL_SOURCES})
target_include_directories(anglegw_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_protocol PUBLIC anglegw_dbc anglegw_common PRIVATE ZLIB::ZLIB OpenSSL::Crypto)
