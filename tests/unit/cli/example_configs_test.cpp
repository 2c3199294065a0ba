// Every shipped example configuration runs from any directory (issue 16): paths in a config file
// resolve against that file's folder, and the DBCs the examples name ship in the repository.
// Each runs here from a fresh temporary directory, which has no ../shared beside it.
// Seen: `cd "$(mktemp -d)" && anglegw run --config <repo>/configs/roles-vw-lwi01.toml --replay …`
// → "../shared/dbc-corpus/opendbc/vw_mqb.dbc: cannot open", exit 1.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::test {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> tomls_in(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().extension() == ".toml") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// `anglegw ARGS` run with the current directory `dir`; exit code, output and errors in `out`.
int run_in(const fs::path& dir, const std::string& args, std::string* out) {
  return shell("cd '" + dir.string() + "' && '" + cli_path().string() + "' " + args + " 2>&1", out);
}

TEST(ExampleConfigs, EveryGatewayConfigReplaysFromAnyDirectory) {
  TempDir dir;
  ASSERT_FALSE(fs::exists(dir.path().parent_path() / "shared" / "dbc-corpus")) << "the test needs a place without ../shared";
  std::string out;
  ASSERT_EQ(run_in(dir.path(), "simulate --output in.log --duration 0.5", &out), 0) << out;
  const auto configs = tomls_in(source_dir() / "configs");
  ASSERT_GE(configs.size(), 4u);
  for (const fs::path& config : configs) {
    SCOPED_TRACE(config.string());
    // The store in the temporary folder: a replay reads it (none there) and writes nothing.
    const int code = run_in(dir.path(), "run --config '" + config.string() + "' --calib store.json --replay in.log --output out.log", &out);
    EXPECT_EQ(code, 0) << out;
    EXPECT_NE(out.find("in.log: 500 records"), std::string::npos) << "every record replayed\n" << out;
    // Uncalibrated (no store), an OEM frame without a validity bit is withheld until the online
    // estimate: the output may be empty, but it is there.
    EXPECT_TRUE(fs::exists(dir.path() / "out.log")) << out;
  }
}

TEST(ExampleConfigs, EverySimulatorModelRunsFromAnyDirectory) {
  TempDir dir;
  for (const fs::path& model : tomls_in(source_dir() / "sim" / "configs")) {
    SCOPED_TRACE(model.string());
    std::string out;
    EXPECT_EQ(run_in(dir.path(), "simulate --config '" + model.string() + "' --output sim.log --duration 0.2", &out), 0) << out;
  }
}

// The rule itself: a relative path in a file is the file's folder's; on the command line, the
// current directory's.
TEST(ExampleConfigs, RelativePathsInAFileResolveAgainstItsFolder) {
  TempDir dir;
  fs::create_directories(dir.path() / "etc" / "dbcs");
  fs::copy_file(source_dir() / "dbc" / "anglegw.dbc", dir.path() / "etc" / "dbcs" / "mine.dbc");
  write_text(dir.path() / "etc" / "gw.toml", "[gateway]\ndbc = \"dbcs/mine.dbc\"\ncalib = \"state/calib.json\"\n");
  fs::create_directories(dir.path() / "etc" / "state");
  std::string out;
  ASSERT_EQ(run_in(dir.path(), "simulate --output in.log --duration 0.2", &out), 0) << out;
  EXPECT_EQ(run_in(dir.path(), "run --config etc/gw.toml --replay in.log --output out.log", &out), 0) << out;
  // The store path from the file is etc/state/calib.json: a directory there is refused, naming it.
  fs::create_directories(dir.path() / "etc" / "state" / "calib.json");
  EXPECT_EQ(run_in(dir.path(), "run --config etc/gw.toml --replay in.log --output out.log", &out), 3) << out;
  EXPECT_NE(out.find("etc/state/calib.json"), std::string::npos) << out;
  // On the command line the current directory's: --dbc dbcs/mine.dbc does not exist here.
  EXPECT_EQ(run_in(dir.path(), "run --config etc/gw.toml --dbc dbcs/mine.dbc --calib x.json --replay in.log --output out.log", &out), 3) << out;
}

}  // namespace
}  // namespace anglegw::test
