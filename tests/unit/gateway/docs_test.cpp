// docs/protocol.md is generated from dbc/anglegw.dbc by `anglegw dbc doc`; this test regenerates it
// and compares, so the documentation never drifts from the DBC.

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "test_paths.hpp"

namespace {

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(Docs, ProtocolMarkdownIsGeneratedFromTheShippedDbc) {
  const auto cli = anglegw::test::cli_path();
  ASSERT_TRUE(std::filesystem::exists(cli)) << cli << " not built";
  const std::string command = cli.string() + " dbc doc " + (anglegw::test::source_dir() / "dbc/anglegw.dbc").string();
  std::FILE* pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string generated;
  char buffer[4096];
  std::size_t count = 0;
  while ((count = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) generated.append(buffer, count);
  ASSERT_EQ(::pclose(pipe), 0) << command;
  const std::string committed = read_file(anglegw::test::source_dir() / "docs/protocol.md");
  EXPECT_EQ(generated, committed)
      << "docs/protocol.md is stale: regenerate it with `anglegw dbc doc dbc/anglegw.dbc > docs/protocol.md`";
}

}  // namespace
