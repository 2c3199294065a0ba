#pragma once
// Where tests find the project's files, the shared corpus and the built CLI.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace anglegw::test {

inline std::filesystem::path source_dir() { return ANGLEGW_TEST_SOURCE_DIR; }
inline std::filesystem::path cli_path() { return ANGLEGW_TEST_CLI; }
inline std::filesystem::path shared_dir() { return ANGLEGW_TEST_SHARED_DIR; }
inline bool shared_available() { return std::filesystem::is_directory(shared_dir() / "dbc-corpus"); }

}  // namespace anglegw::test

// Skips the current test, with a message, when ../shared is not beside the project.
#define ANGLEGW_REQUIRE_SHARED()                                                           \
  do {                                                                                     \
    if (!::anglegw::test::shared_available())                                              \
      GTEST_SKIP() << "../shared/dbc-corpus not found at " << ::anglegw::test::shared_dir() \
                   << ": shared corpus tests skipped";                                     \
  } while (0)
