// The README's exit-code table, walked: every cell of every command's row is run against the
// built `anglegw` (tests/support/exit_code_cases.hpp lists the invocations), and the table and
// the cases must name the same cells. Cases that need an interface run in the vcan tests.

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <utility>

#include "exit_code_cases.hpp"
#include "exit_code_walker.hpp"
#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::test {
namespace {

// (command, code) of every README cell that is not "—".
std::set<std::pair<std::string, int>> readme_cells() {
  std::istringstream readme(read_text(source_dir() / "README.md"));
  std::set<std::pair<std::string, int>> cells;
  std::string line;
  bool in_section = false;
  const std::regex row(R"(^\| `([a-z ]+)` \|(.*)\|\s*$)");
  while (std::getline(readme, line)) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## Exit codes";
    std::smatch match;
    if (!in_section || !std::regex_match(line, match, row)) continue;
    std::istringstream rest(match[2].str());
    std::string cell;
    int code = 0;
    while (std::getline(rest, cell, '|')) {
      const auto first = cell.find_first_not_of(' ');
      if (first != std::string::npos && cell.substr(first, 3) != "\xE2\x80\x94") cells.insert({match[1].str(), code});
      ++code;
    }
    EXPECT_EQ(code, 4) << "README exit-code row with other than 4 code columns: " << line;
  }
  return cells;
}

TEST(ExitCodes, TheCasesCoverExactlyTheReadmeTable) {
  const auto cells = readme_cells();
  ASSERT_GE(cells.size(), 30u) << "the README's '## Exit codes' table was not found";
  std::set<std::pair<std::string, int>> covered;
  for (const auto& c : exit_code_cases()) covered.insert({std::string(c.command), c.code});
  for (const auto& cell : cells) EXPECT_TRUE(covered.count(cell)) << cell.first << " exit " << cell.second << ": no case";
  for (const auto& cell : covered) {
    EXPECT_TRUE(cells.count(cell)) << cell.first << " exit " << cell.second << ": not in the README's table";
  }
}

class ExitCodeCaseTest : public ::testing::TestWithParam<std::size_t> {
 protected:
  static void SetUpTestSuite() { files_ = new ExitCodeFiles(); }
  static void TearDownTestSuite() {
    delete files_;
    files_ = nullptr;
  }
  static ExitCodeFiles* files_;
};
ExitCodeFiles* ExitCodeCaseTest::files_ = nullptr;

TEST_P(ExitCodeCaseTest, ExitsAsTheReadmeSays) {
  ASSERT_TRUE(files_->ready()) << files_->problem();
  const ExitCodeCase& c = exit_code_cases()[GetParam()];
  expect_exit_code(c, *files_, GetParam());
}

std::vector<std::size_t> host_cases() {
  std::vector<std::size_t> indices;
  for (std::size_t i = 0; i < exit_code_cases().size(); ++i)
    if (!exit_code_cases()[i].vcan) indices.push_back(i);
  return indices;
}

INSTANTIATE_TEST_SUITE_P(Readme, ExitCodeCaseTest, ::testing::ValuesIn(host_cases()),
                         [](const ::testing::TestParamInfo<std::size_t>& param) { return case_name(param.param); });

}  // namespace
}  // namespace anglegw::test
