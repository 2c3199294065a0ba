// Every command that reads a log, run as a process on logs as users have them: Vector ASC and
// BLF files (made by log2asc and python-can, tools nobody here wrote), plain candump captures,
// files of NUL bytes, NUL blocks and garbage lines inside a log, a line that never ends. A line
// that is not a record is an error naming file:line, exit 1, unless --skip-malformed counts it.

#include <sys/resource.h>
#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "test_files.hpp"

namespace anglegw::test {
namespace {

namespace fs = std::filesystem;

constexpr const char* kPython = "/usr/bin/python3";  // Debian's, with python3-can (not a pyenv shim)

struct CliRun {
  int code = -1;
  std::string out, err;
};

CliRun run(const std::string& args, const TempDir& dir) {
  CliRun r;
  const auto err = dir / "stderr.txt";
  r.code = run_cli(args + " 2> " + err.string(), &r.out);
  r.err = read_text(err);
  return r;
}

bool tool_present(const std::string& check) { return shell(check + " > /dev/null 2>&1") == 0; }

#define REQUIRE_TOOL(check, what)                                                                          \
  do {                                                                                                     \
    if (!tool_present(check)) GTEST_SKIP() << what << " is not installed: run vcan-scripts/install-deps.sh"; \
  } while (0)

// A bench log from the simulator (stepping bench: SENSOR_RAW and REF_ANGLE), as candump -l writes it.
fs::path bench_log(const TempDir& dir) {
  const auto path = dir / "bench.log";
  EXPECT_EQ(run_cli("simulate --bench stepping --positions 12 --duration 3.1 --output " + path.string() + " > /dev/null"), 0);
  return path;
}

std::size_t count_lines_with(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (std::size_t pos = text.find(needle); pos != std::string::npos; pos = text.find(needle, pos + 1)) ++n;
  return n;
}

TEST(LogFormatsCli, ReplayOfAnAscLogGivesWhatItsCandumpTwinGives) {
  REQUIRE_TOOL("command -v log2asc", "can-utils' log2asc");
  TempDir dir;
  const auto log = bench_log(dir);
  const auto asc = dir / "bench.asc";
  ASSERT_EQ(shell("log2asc -I " + log.string() + " -O " + asc.string() + " vcan0"), 0);
  const CliRun from_log = run("run --replay " + log.string() + " --output " + (dir / "a.log").string() + " --calib " +
                               (dir / "c.json").string() + " --log-level warn",
                           dir);
  ASSERT_EQ(from_log.code, 0) << from_log.err;
  const CliRun from_asc = run("run --replay " + asc.string() + " --output " + (dir / "b.log").string() + " --calib " +
                               (dir / "c.json").string() + " --log-level warn",
                           dir);
  ASSERT_EQ(from_asc.code, 0) << from_asc.err;
  const std::string expected = read_text(dir / "a.log");
  ASSERT_GT(count_lines_with(expected, " 0B0#"), 3000u) << "one ANGLE_OUT per SENSOR_RAW";
  EXPECT_EQ(read_text(dir / "b.log"), expected) << "the ASC file replays as its candump twin";
}

TEST(LogFormatsCli, ReplayOfABlfLogWrittenByPythonCanPublishesEveryAngle) {
  REQUIRE_TOOL(std::string(kPython) + " -c 'import can'", "python3-can");
  TempDir dir;
  const auto log = bench_log(dir);
  const auto blf = dir / "bench.blf";
  ASSERT_EQ(shell(std::string(kPython) + " -m can.logconvert " + log.string() + " " + blf.string() + " > /dev/null 2>&1"), 0);
  const CliRun from_log = run("run --replay " + log.string() + " --output " + (dir / "a.log").string() + " --calib " +
                               (dir / "c.json").string() + " --log-level warn",
                           dir);
  ASSERT_EQ(from_log.code, 0) << from_log.err;
  const CliRun from_blf = run("run --replay " + blf.string() + " --output " + (dir / "b.log").string() + " --calib " +
                               (dir / "c.json").string() + " --log-level warn",
                           dir);
  ASSERT_EQ(from_blf.code, 0) << from_blf.err;
  const std::string a = read_text(dir / "a.log"), b = read_text(dir / "b.log");
  ASSERT_GT(count_lines_with(a, " 0B0#"), 3000u);
  EXPECT_EQ(count_lines_with(b, " 0B0#"), count_lines_with(a, " 0B0#")) << "one ANGLE_OUT per SENSOR_RAW of the BLF file";
}

TEST(LogFormatsCli, APlainCandumpCaptureIsRefusedWithTheFlagThatRecordsALog) {
  TempDir dir;
  const auto path = dir / "capture.txt";
  write_text(path, "  vcan0  0A0   [8]  51 00 A3 27 54 00 C4 09\n  vcan0  0A0   [8]  24 01 A6 27 64 00 C4 09\n");
  const CliRun r = run("run --replay " + path.string() + " --output " + (dir / "o.log").string() + " --calib " +
                        (dir / "c.json").string(),
                    dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("capture.txt:1: this is candump's default format"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("candump -L"), std::string::npos) << r.err;
}

TEST(LogFormatsCli, AFileOfNulBytesIsNoLog) {
  TempDir dir;
  const auto path = dir / "zeros.log";
  write_text(path, std::string(65536, '\0'));
  for (const std::string& command :
       {"run --replay " + path.string() + " --output " + (dir / "o.log").string() + " --calib " + (dir / "c.json").string(),
        "dbc decode " + (source_dir() / "dbc/anglegw.dbc").string() + " " + path.string()}) {
    const CliRun r = run(command, dir);
    EXPECT_EQ(r.code, 1) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("zeros.log:1: not a candump, ASC or BLF log: it starts with NUL bytes"), std::string::npos)
        << command << "\n" << r.err;
  }
}

// The bench log with `insert` written in front of line `at` (1-based).
fs::path damaged(const TempDir& dir, const fs::path& log, std::size_t at, const std::string& insert) {
  std::ifstream in(log);
  const auto path = dir / "damaged.log";
  std::ofstream out(path, std::ios::binary);
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (n == at) out << insert;
    out << line << '\n';
  }
  return path;
}

TEST(LogFormatsCli, ANulBlockInFrontOfALineIsAnErrorNamingTheLine) {
  TempDir dir;
  const auto bad = damaged(dir, bench_log(dir), 500, std::string(4096, '\0'));
  const CliRun r = run("run --replay " + bad.string() + " --output " + (dir / "o.log").string() + " --calib " +
                        (dir / "c.json").string(),
                    dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("damaged.log:500:1: not a candump record"), std::string::npos) << r.err;
}

TEST(LogFormatsCli, AGarbageLineIsAnErrorInEveryCommandThatReadsALog) {
  TempDir dir;
  const auto bad = damaged(dir, bench_log(dir), 1200, "garbage line\n");
  const std::string dbc = (source_dir() / "dbc/anglegw.dbc").string();
  const std::vector<std::string> commands = {
      "run --replay " + bad.string() + " --output " + (dir / "o.log").string() + " --calib " + (dir / "c.json").string(),
      "dbc decode " + dbc + " " + bad.string(),
      "calibrate --log " + bad.string(),
      "report --log " + bad.string() + " --output " + (dir / "r.html").string(),
  };
  for (const auto& command : commands) {
    const CliRun r = run(command + " > /dev/null", dir);
    EXPECT_EQ(r.code, 1) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("damaged.log:1200:1: not a candump record"), std::string::npos) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("\"garbage line\""), std::string::npos) << command << "\n" << r.err;
  }
}

TEST(LogFormatsCli, SkipMalformedTurnsTheErrorIntoACountPrintedAtTheEnd) {
  TempDir dir;
  const auto bad = damaged(dir, bench_log(dir), 1200, "garbage line\n");
  const CliRun replay = run("run --replay " + bad.string() + " --output " + (dir / "o.log").string() + " --calib " +
                             (dir / "c.json").string() + " --skip-malformed",
                         dir);
  EXPECT_EQ(replay.code, 0) << replay.err;
  EXPECT_NE(replay.err.find("1 malformed record skipped"), std::string::npos) << replay.err;
  EXPECT_NE(replay.err.find("damaged.log:1200:1:"), std::string::npos) << replay.err;
  const CliRun decode = run("dbc decode --skip-malformed " + (source_dir() / "dbc/anglegw.dbc").string() + " " + bad.string() +
                             " > /dev/null",
                         dir);
  EXPECT_EQ(decode.code, 0) << decode.err;
  EXPECT_NE(decode.err.find("1 malformed record skipped"), std::string::npos) << decode.err;
  const CliRun calibrate = run("calibrate --json --skip-malformed --log " + bad.string(), dir);
  ASSERT_EQ(calibrate.code, 0) << calibrate.err;
  const auto j = nlohmann::json::parse(calibrate.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << calibrate.out;
  EXPECT_EQ(j.value("log_malformed_records", -1), 1) << calibrate.out;
}

// The peak resident memory of the children run so far (this test's own process tree).
long children_peak_rss_kib() {
  rusage usage{};
  ::getrusage(RUSAGE_CHILDREN, &usage);
  return usage.ru_maxrss;
}

TEST(LogFormatsCli, ALogWithoutLineBreaksHitsTheLineLimitNotMemory) {
  TempDir dir;
  const auto path = dir / "one-line.log";
  {
    std::ofstream out(path, std::ios::binary);
    out << "(1700000000.000000) vcan0 0A0#";
    const std::string block(1 << 20, 'A');
    for (int i = 0; i < 96; ++i) out << block;  // 96 MiB, no newline
  }
  const CliRun r = run("run --replay " + path.string() + " --output " + (dir / "o.log").string() + " --calib " +
                        (dir / "c.json").string(),
                    dir);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("one-line.log:1:1: line longer than 16384 bytes"), std::string::npos) << r.err;
  EXPECT_LT(children_peak_rss_kib(), 48 * 1024) << "the line was read into memory";
  fs::remove(path);
}

TEST(LogFormatsCli, AscCommentsAndEventsAreSkippedAndCountedNeverSilently) {
  TempDir dir;
  const auto path = dir / "events.asc";
  write_text(path,
             "date Tue Nov 14 22:13:20.000 2023\nbase hex  timestamps absolute\ninternal events logged\n"
             "// version 13.0.0\nBegin Triggerblock Tue Nov 14 22:13:20.000 2023\n"
             "   0.000000 Start of measurement\n"
             "   0.001000 1  0A0             Rx   d 8 51 00 A3 27 54 00 C4 09\n"
             "   0.002000 1  Statistic: D 0 R 0 XD 0 XR 0 E 0 O 0 B 0.00%\n"
             "End TriggerBlock\n");
  const CliRun r = run("run --replay " + path.string() + " --output " + (dir / "o.log").string() + " --calib " +
                        (dir / "c.json").string(),
                    dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("1 record, 3 comment and event lines skipped"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace anglegw::test
