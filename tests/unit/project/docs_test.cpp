// docs/protocol.md is generated from dbc/anglegw.dbc by `anglegw dbc doc`; this test regenerates it
// and compares, so the documentation never drifts from the DBC.

#include <gtest/gtest.h>

#include <string>

#include "test_files.hpp"

namespace {

TEST(Docs, ProtocolMarkdownIsGeneratedFromTheShippedDbc) {
  const auto cli = anglegw::test::cli_path();
  ASSERT_TRUE(std::filesystem::exists(cli)) << cli << " not built";
  std::string generated;
  ASSERT_EQ(anglegw::test::run_cli("dbc doc " + (anglegw::test::source_dir() / "dbc/anglegw.dbc").string(), &generated), 0);
  const std::string committed = anglegw::test::read_text(anglegw::test::source_dir() / "docs/protocol.md");
  EXPECT_EQ(generated, committed)
      << "docs/protocol.md is stale: regenerate it with `anglegw dbc doc dbc/anglegw.dbc > docs/protocol.md`";
}

}  // namespace
