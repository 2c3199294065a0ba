# Calibration engine: pure math on Eigen. Knows nothing of CAN or DBC.
file(GLOB ANGLEGW_CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(anglegw_calib STATIC ${ANGLEGW_CALIB_SOURCES})
target_include_directories(anglegw_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(anglegw_calib PUBLIC anglegw_common Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
