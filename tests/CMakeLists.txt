include(GoogleTest)

# Paths the tests read: the project's own files, the shared corpus (optional), the built CLI.
add_library(anglegw_test_support INTERFACE)
target_include_directories(anglegw_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(anglegw_test_support INTERFACE
  ANGLEGW_TEST_SOURCE_DIR="${ANGLEGW_SOURCE_DIR}"
  ANGLEGW_TEST_SHARED_DIR="${ANGLEGW_SHARED_DIR}"
  ANGLEGW_TEST_CLI="${CMAKE_BINARY_DIR}/bin/anglegw")
target_link_libraries(anglegw_test_support INTERFACE GTest::gtest_main GTest::gmock)
# The tests' own code needs no -O2 (the libraries under test keep the preset's flags): -O1 saves a
# fifth of their compile time in the time-bound CI presets. Last on the command line, so it wins.
target_compile_options(anglegw_test_support INTERFACE $<$<CONFIG:Release>:-O1>)

# One unit-test binary per library folder; tests named after the component they test.
foreach(component dbc protocol calib gateway)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${component}/*.cpp)
  if(sources)
    add_executable(unit_${component} ${sources})
    target_link_libraries(unit_${component} PRIVATE anglegw_${component} anglegw_test_support
      nlohmann_json::nlohmann_json)
    anglegw_precompile(unit_${component} <gtest/gtest.h> <nlohmann/json.hpp>)
    if(component STREQUAL "gateway")
      add_dependencies(unit_${component} anglegw)
    endif()
    gtest_discover_tests(unit_${component} DISCOVERY_MODE PRE_TEST
      PROPERTIES LABELS unit TIMEOUT 300 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endforeach()

# vcan integration tests: real sockets, run natively or inside User-Mode Linux (vcan-scripts/vcan-run.sh).
file(GLOB vcan_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vcan/*.cpp)
if(vcan_sources)
  add_executable(vcan_tests ${vcan_sources})
  target_link_libraries(vcan_tests PRIVATE anglegw_gateway anglegw_test_support)
  add_dependencies(vcan_tests anglegw)
  anglegw_precompile(vcan_tests <gtest/gtest.h> <nlohmann/json.hpp>)
  gtest_discover_tests(vcan_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS vcan TIMEOUT 600 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()
