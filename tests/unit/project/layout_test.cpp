// The map of rooms is true: every room's sources include only the rooms it may use (dependencies
// one way: sim and eol never include the daemon), docs/architecture.md lists exactly the rooms
// that exist, and the built binary refers to no path of the source tree (an installed anglegw
// works with the tree deleted).

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "test_files.hpp"

namespace anglegw::test {
namespace {

namespace fs = std::filesystem;

// room -> the rooms its sources may include (besides its own).
const std::map<std::string, std::set<std::string>>& allowed_includes() {
  static const std::map<std::string, std::set<std::string>> rules{
      {"common", {}},
      {"dbc", {"common"}},
      {"protocol", {"common", "dbc"}},
      {"calib", {"common"}},
      {"config", {"common", "dbc", "protocol"}},
      {"sim", {"common", "dbc", "protocol", "calib", "config"}},
      {"eol", {"common", "dbc", "protocol", "calib", "config"}},
      {"gateway", {"common", "dbc", "protocol", "calib", "config"}},
      {"cli", {"common", "dbc", "protocol", "calib", "config", "sim", "eol", "gateway"}},
      // The Python package binds the rooms' public headers; no room includes it.
      {"python", {"common", "dbc", "protocol", "calib", "config", "eol", "gateway"}},
  };
  return rules;
}

std::vector<fs::path> sources_of(const fs::path& room) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(room)) {
    const auto ext = entry.path().extension();
    if (entry.is_regular_file() && (ext == ".cpp" || ext == ".hpp" || ext == ".in")) files.push_back(entry.path());
  }
  return files;
}

TEST(Layout, EveryRoomIncludesOnlyTheRoomsItMayUse) {
  const std::regex include(R"(#\s*include\s*[<"]anglegw/([a-z_]+)/)");
  std::size_t checked = 0;
  for (const auto& [room, allowed] : allowed_includes()) {
    const fs::path folder = source_dir() / room;
    ASSERT_TRUE(fs::is_directory(folder)) << room;
    for (const fs::path& file : sources_of(folder)) {
      const std::string text = read_text(file);
      for (auto it = std::sregex_iterator(text.begin(), text.end(), include); it != std::sregex_iterator(); ++it) {
        const std::string used = (*it)[1];
        EXPECT_TRUE(used == room || allowed.contains(used))
            << fs::relative(file, source_dir()).string() << " (room " << room << ") includes anglegw/" << used;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100u);
}

TEST(Layout, ArchitectureDocListsExactlyTheRooms) {
  const std::string doc = read_text(source_dir() / "docs/architecture.md");
  const std::regex row(R"(\n\| `([a-z_]+)/` \|)");
  std::set<std::string> listed;
  for (auto it = std::sregex_iterator(doc.begin(), doc.end(), row); it != std::sregex_iterator(); ++it) listed.insert((*it)[1]);
  std::set<std::string> rooms;
  for (const auto& [room, allowed] : allowed_includes()) rooms.insert(room);
  for (const char* folder : {"tests", "bench", "fuzz", "packaging", "vcan-scripts", "docs", "configs"}) {
    listed.erase(folder);
  }
  EXPECT_EQ(listed, rooms) << "docs/architecture.md's table of rooms";
}

// Sanitizer builds record each module's source path for their reports, by design; the product is
// built without them (release, ci), and only there is the check meaningful.
#if !ANGLEGW_SANITIZED_BUILD
TEST(Layout, TheBinaryRefersToNoSourcePath) {
  TempDir dir;
  // Debug information names the sources by design; what the program itself holds must not.
  ASSERT_EQ(shell("strip --strip-debug -o " + (dir / "anglegw").string() + " " + cli_path().string()), 0);
  const std::string binary = read_text(dir / "anglegw");
  ASSERT_GT(binary.size(), 100000u);
  const std::string source = fs::canonical(source_dir()).string();
  EXPECT_EQ(binary.find(source), std::string::npos) << "the binary holds " << source;
  // And it works from a folder of its own with no source tree around.
  std::string out;
  ASSERT_EQ(shell("cd " + dir.path().string() + " && ./anglegw simulate --bench stepping --positions 12 --duration 3.1 --output b.log"
                  " > /dev/null && ./anglegw calibrate --log b.log --json",
                  &out),
            0);
  EXPECT_NE(out.find("\"offset_x\""), std::string::npos) << out;
}
#endif

}  // namespace
}  // namespace anglegw::test
