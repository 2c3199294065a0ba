// Every numeric flag of every command has a type and a finite range (issue 14: `--duration`,
// `--stats` and others took NaN, infinities and 1e300 into float-to-integer casts). The flags are
// walked from each command's own --help, so a new flag without a range fails here: NaN, infinity
// and ±1e300 are each a usage error (exit 2) whose message names the flag.

#include <gtest/gtest.h>

#include <regex>
#include <set>
#include <string>
#include <vector>

#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::test {
namespace {

const char* const kCommands[] = {"run", "calibrate", "report", "simulate", "monitor", "convert",
                                 "dbc check", "dbc dump", "dbc decode", "dbc encode", "dbc doc"};

// The flags whose value --help gives as a number (FLOAT, INT, UINT).
std::set<std::string> numeric_flags(const std::string& command) {
  std::string help;
  EXPECT_EQ(run_cli(command + " --help 2>&1", &help), 0) << command;
  const std::regex option(R"((--[a-z][a-z0-9-]*)\s+(FLOAT|INT|UINT)\b)");
  std::set<std::string> flags;
  for (auto it = std::sregex_iterator(help.begin(), help.end(), option); it != std::sregex_iterator(); ++it)
    flags.insert((*it)[1].str());
  return flags;
}

TEST(FlagRanges, EveryNumericFlagRefusesNanInfinityAndHugeValuesNamingTheFlag) {
  TempDir dir;
  std::size_t walked = 0;
  for (const char* command : kCommands) {
    for (const std::string& flag : numeric_flags(command)) {
      ++walked;
      for (const char* value : {"nan", "inf", "-inf", "1e300", "-1e300"}) {
        std::string errors;
        const int code = run_cli(std::string(command) + " " + flag + " " + value + " 2>&1 >/dev/null", &errors);
        EXPECT_EQ(code, 2) << command << " " << flag << " " << value << ": " << errors;
        EXPECT_NE(errors.find(flag), std::string::npos) << command << " " << flag << " " << value
                                                        << ": the message names the flag: " << errors;
      }
    }
  }
  EXPECT_GE(walked, 30u) << "the walk found the numeric flags in --help";
}

// The ranges' ends are values, not typos: --stats takes 0 and a day, not a second more.
TEST(FlagRanges, RunStatsAndDurationTakeTheirRangesEnds) {
  std::string errors;
  EXPECT_EQ(run_cli("run --stats 86401 --replay /nonexistent 2>&1 >/dev/null", &errors), 2) << errors;
  EXPECT_NE(errors.find("--stats"), std::string::npos) << errors;
  EXPECT_EQ(run_cli("run --duration -1 2>&1 >/dev/null", &errors), 2) << errors;
  EXPECT_NE(errors.find("--duration"), std::string::npos) << errors;
  // In range: the flag passes and the run fails later on the missing log (I/O, exit 3).
  EXPECT_EQ(run_cli("run --stats 86400 --replay /nonexistent/in.log --no-persist 2>&1 >/dev/null", &errors), 3)
      << errors;
}

}  // namespace
}  // namespace anglegw::test
