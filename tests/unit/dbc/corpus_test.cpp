// Every DBC of ../shared/dbc-corpus loads (except the intended issue_199* failures), with the
// message and signal counts cantools reports (golden/files.jsonl).

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <map>

#include "anglegw/dbc/parser.hpp"
#include "test_paths.hpp"

namespace {

using namespace anglegw::dbc;

std::filesystem::path corpus() { return anglegw::test::shared_dir() / "dbc-corpus"; }

std::vector<std::filesystem::path> corpus_files() {
  std::vector<std::filesystem::path> out;
  for (const char* dir : {"cantools", "opendbc"})
    for (const auto& e : std::filesystem::directory_iterator(corpus() / dir)) {
      auto ext = e.path().extension().string();
      for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (ext == ".dbc") out.push_back(e.path());
    }
  std::sort(out.begin(), out.end());
  return out;
}

bool intended_failure(const std::filesystem::path& p) { return p.filename().string().rfind("issue_199", 0) == 0; }

TEST(DbcCorpus, EveryFileLoadsExceptIssue199) {
  ANGLEGW_REQUIRE_SHARED();
  const auto files = corpus_files();
  ASSERT_GE(files.size(), 89u);
  std::map<std::string, nlohmann::json> facts;
  std::ifstream in(corpus() / "golden" / "files.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line);
    facts[j["file"].get<std::string>()] = j;
  }
  std::size_t loaded = 0;
  for (const auto& path : files) {
    auto db = load_file(path);
    const std::string name = path.filename().string();
    if (intended_failure(path)) {
      ASSERT_FALSE(db.has_value()) << name << " must fail";
      const std::string err = db.error().to_string();
      EXPECT_NE(err.find(name), std::string::npos) << err;
      EXPECT_NE(err.find("frame id"), std::string::npos) << err;
      EXPECT_NE(err.find("DriverDoorStatus"), std::string::npos) << err;
      EXPECT_GT(db.error().line, 0u);
      std::printf("  %s fails as intended: %s\n", name.c_str(), err.c_str());
      continue;
    }
    ASSERT_TRUE(db.has_value()) << db.error().to_string();
    ++loaded;
    auto it = facts.find(name);
    if (it != facts.end()) {
      EXPECT_EQ(db->messages.size(), it->second["messages"].get<std::size_t>()) << name;
      EXPECT_EQ(db->signal_count(), it->second["signals"].get<std::size_t>()) << name;
      // Strict mode agrees with cantools' strict mode.
      auto strict = load_file(path, {.strict = true});
      EXPECT_EQ(strict.has_value(), it->second["loads_strict"].get<bool>())
          << name << (strict ? std::string(" loads strictly") : " fails strictly: " + strict.error().to_string());
    }
  }
  std::printf("corpus: %zu of %zu files load\n", loaded, files.size());
  EXPECT_EQ(loaded, files.size() - 2);
}

TEST(DbcCorpus, LenientIdsLoadsIssue199AsExtended) {
  ANGLEGW_REQUIRE_SHARED();
  auto db = load_file(corpus() / "cantools" / "issue_199.dbc", {.lenient_ids = true});
  ASSERT_TRUE(db.has_value()) << db.error().to_string();
  const Message* m = db->find_message("DriverDoorStatus");
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->extended);
  EXPECT_EQ(m->id, 0x10630000u);
  bool warned = false;
  for (const auto& w : db->warnings) warned |= w.message.find("loaded as an extended id") != std::string::npos;
  EXPECT_TRUE(warned);
  // Extended ids over 29 bits stay errors.
  EXPECT_FALSE(load_file(corpus() / "cantools" / "issue_199_extended.dbc", {.lenient_ids = true}).has_value());
}

}  // namespace
