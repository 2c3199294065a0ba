# Header-only vocabulary shared by every library (result type); no code, no dependencies.
add_library(anglegw_common INTERFACE)
target_include_directories(anglegw_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
