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

# One unit-test binary per room (tests/unit/<room>/ mirrors the source rooms); tests named after
# the component they test. `project` holds the checks of the whole tree (docs, layout).
set(ANGLEGW_TEST_ROOMS dbc protocol calib config sim eol gateway cli project)
set(ANGLEGW_ROOM_LIBRARY_dbc anglegw_dbc)
set(ANGLEGW_ROOM_LIBRARY_protocol anglegw_protocol)
set(ANGLEGW_ROOM_LIBRARY_calib anglegw_calib)
set(ANGLEGW_ROOM_LIBRARY_config anglegw_config)
set(ANGLEGW_ROOM_LIBRARY_sim anglegw_sim)
set(ANGLEGW_ROOM_LIBRARY_eol anglegw_eol anglegw_sim)
set(ANGLEGW_ROOM_LIBRARY_gateway anglegw_gateway anglegw_sim)
set(ANGLEGW_ROOM_LIBRARY_cli anglegw_dbc)
set(ANGLEGW_ROOM_LIBRARY_project anglegw_common)
# Sanitizer builds are test builds, not the product (layout_test's binary check knows it).
if(ANGLEGW_SANITIZE)
  set(ANGLEGW_SANITIZED_BUILD 1)
else()
  set(ANGLEGW_SANITIZED_BUILD 0)
endif()
foreach(room ${ANGLEGW_TEST_ROOMS})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${room}/*.cpp)
  if(sources)
    add_executable(unit_${room} ${sources})
    target_link_libraries(unit_${room} PRIVATE ${ANGLEGW_ROOM_LIBRARY_${room}} anglegw_test_support
      nlohmann_json::nlohmann_json)
    anglegw_precompile(unit_${room} <gtest/gtest.h> <nlohmann/json.hpp>)
    target_compile_definitions(unit_${room} PRIVATE ANGLEGW_SANITIZED_BUILD=${ANGLEGW_SANITIZED_BUILD})
    # Tests that run the CLI as a process need it built.
    add_dependencies(unit_${room} anglegw)
    gtest_discover_tests(unit_${room} DISCOVERY_MODE PRE_TEST
      PROPERTIES LABELS unit TIMEOUT 300 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endforeach()

# vcan integration tests: real sockets, run natively or inside User-Mode Linux (vcan-scripts/vcan-run.sh).
file(GLOB vcan_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vcan/*.cpp)
if(vcan_sources)
  add_executable(vcan_tests ${vcan_sources})
  target_link_libraries(vcan_tests PRIVATE anglegw_gateway anglegw_sim anglegw_test_support)
  add_dependencies(vcan_tests anglegw)
  anglegw_precompile(vcan_tests <gtest/gtest.h> <nlohmann/json.hpp>)
  gtest_discover_tests(vcan_tests DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS vcan TIMEOUT 600 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()

# The Debian package from this build: contents, lintian, dpkg -i, use, purge (label `package`).
add_test(NAME package.DebianPackage COMMAND bash ${ANGLEGW_SOURCE_DIR}/packaging/test-package.sh ${CMAKE_BINARY_DIR})
set_tests_properties(package.DebianPackage PROPERTIES LABELS package TIMEOUT 600 RUN_SERIAL TRUE)
