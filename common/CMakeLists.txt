# Header-only vocabulary shared by every library: the result type and the project version.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/anglegw/common/version.hpp @ONLY)
add_library(anglegw_common INTERFACE)
target_include_directories(anglegw_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                    ${CMAKE_CURRENT_BINARY_DIR}/generated)
