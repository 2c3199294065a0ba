// Every command that reads a log, run as a process on logs as users have them: Vector ASC and
// BLF files (made by log2asc and python-can, tools nobody here wrote), plain candump captures,
// files of NUL bytes, NUL blocks and garbage lines inside a log, a line that never ends. A line
// that is not a record is an error naming file:line, exit 1, unless --skip-malformed counts it.

#include <sys/resource.h>
#include <sys/wait.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <random>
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

// `anglegw run --replay IN --output OUT` with an empty calibration store in `dir`.
CliRun replay(const std::string& in, const std::string& out, const TempDir& dir, const std::string& extra = "") {
  return run("run --replay " + in + " --output " + out + " --calib " + (dir / "c.json").string() + " " + extra, dir);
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
  const CliRun from_log = replay(log.string(), (dir / "a.log").string(), dir, "--log-level warn");
  ASSERT_EQ(from_log.code, 0) << from_log.err;
  const CliRun from_asc = replay(asc.string(), (dir / "b.log").string(), dir, "--log-level warn");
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
  const CliRun from_log = replay(log.string(), (dir / "a.log").string(), dir, "--log-level warn");
  ASSERT_EQ(from_log.code, 0) << from_log.err;
  const CliRun from_blf = replay(blf.string(), (dir / "b.log").string(), dir, "--log-level warn");
  ASSERT_EQ(from_blf.code, 0) << from_blf.err;
  const std::string a = read_text(dir / "a.log"), b = read_text(dir / "b.log");
  ASSERT_GT(count_lines_with(a, " 0B0#"), 3000u);
  EXPECT_EQ(count_lines_with(b, " 0B0#"), count_lines_with(a, " 0B0#")) << "one ANGLE_OUT per SENSOR_RAW of the BLF file";
}

TEST(LogFormatsCli, APlainCandumpCaptureIsRefusedWithTheFlagThatRecordsALog) {
  TempDir dir;
  const auto path = dir / "capture.txt";
  write_text(path, "  vcan0  0A0   [8]  51 00 A3 27 54 00 C4 09\n  vcan0  0A0   [8]  24 01 A6 27 64 00 C4 09\n");
  const CliRun r = replay(path.string(), (dir / "o.log").string(), dir);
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
  const CliRun r = replay(bad.string(), (dir / "o.log").string(), dir);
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
  const CliRun replayed = replay(bad.string(), (dir / "o.log").string(), dir, "--skip-malformed");
  EXPECT_EQ(replayed.code, 0) << replayed.err;
  EXPECT_NE(replayed.err.find("1 malformed record skipped"), std::string::npos) << replayed.err;
  EXPECT_NE(replayed.err.find("damaged.log:1200:1:"), std::string::npos) << replayed.err;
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
  const CliRun r = replay(path.string(), (dir / "o.log").string(), dir);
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
  const CliRun r = replay(path.string(), (dir / "o.log").string(), dir);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("1 record, 3 comment and event lines skipped"), std::string::npos) << r.err;
}

// A candump log of every frame kind with a direction on every line (so that no information is
// missing from ASC and BLF), two interfaces, whole microseconds.
std::string mixed_candump(std::uint64_t seed, std::size_t count) {
  std::printf("mixed candump log: seed %llu, %zu lines\n", static_cast<unsigned long long>(seed), count);
  std::mt19937_64 rng(seed);
  std::string text;
  std::uint64_t us = 1'700'000'000'000'000ull + rng() % 1'000'000;
  static constexpr char kHex[] = "0123456789ABCDEF";
  auto bytes = [&](std::size_t n) {
    std::string b;
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = static_cast<unsigned>(rng() & 0xFF);
      b += kHex[v >> 4];
      b += kHex[v & 0xF];
    }
    return b;
  };
  auto id_text = [&](bool extended) {
    char id[16];
    if (extended) std::snprintf(id, sizeof id, "%08X", static_cast<unsigned>(rng() & 0x1FFFFFFF));
    else std::snprintf(id, sizeof id, "%03X", static_cast<unsigned>(rng() & 0x7FF));
    return std::string(id);
  };
  constexpr std::size_t kFd[] = {0, 3, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::size_t i = 0; i < count; ++i) {
    us += 1 + rng() % 2000;
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "(%llu.%06llu) ", static_cast<unsigned long long>(us / 1'000'000),
                  static_cast<unsigned long long>(us % 1'000'000));
    const std::string iface = (rng() & 3) == 0 ? "vcan1 " : "vcan0 ";
    const char* dir = (rng() & 1) != 0 ? " T" : " R";
    std::string frame;
    switch (rng() % 5) {
      case 0: frame = id_text((rng() & 1) != 0) + "#" + bytes(rng() % 9); break;
      case 1: {
        const auto length = rng() % 9;  // candump writes a remote frame of length 0 as "#R"
        frame = id_text((rng() & 1) != 0) + "#R" + (length == 0 ? std::string() : std::to_string(length));
        break;
      }
      case 2: frame = id_text((rng() & 1) != 0) + "##" + std::to_string(rng() % 4) + bytes(kFd[rng() % std::size(kFd)]); break;
      case 3: frame = id_text((rng() & 1) != 0) + "#" + bytes(8); break;
      default: {
        char id[16];
        std::snprintf(id, sizeof id, "%08X", 0x20000000u | static_cast<unsigned>(rng() & 0x1FF) | 1u);
        frame = std::string(id) + "#" + bytes(8);
        dir = "";  // error frames carry no direction
      }
    }
    text += stamp + iface + frame + dir + "\n";
  }
  return text;
}

TEST(LogFormatsCli, ConvertRoundTripsEveryFrameKindExactly) {
  TempDir dir;
  const std::string original = mixed_candump(18, 4000);
  write_text(dir / "in.log", original);
  for (const char* ext : {"asc", "blf"}) {
    const auto middle = dir / (std::string("mid.") + ext);
    const CliRun there = run("convert " + (dir / "in.log").string() + " " + middle.string() + " --channel-map 1=vcan0,2=vcan1", dir);
    ASSERT_EQ(there.code, 0) << there.err;
    EXPECT_NE(there.out.find("(candump) -> " + middle.string() + " (" + ext + "): 4000 records"), std::string::npos) << there.out;
    const CliRun back = run("convert --json " + middle.string() + " " + (dir / "back.log").string() +
                                " --channel-map 1=vcan0,2=vcan1",
                            dir);
    ASSERT_EQ(back.code, 0) << back.err;
    const auto j = nlohmann::json::parse(back.out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << back.out;
    EXPECT_EQ(j.value("input_format", ""), ext);
    EXPECT_EQ(j.value("records", 0), 4000);
    EXPECT_EQ(j.value("skipped", -1), 0);
    EXPECT_TRUE(read_text(dir / "back.log") == original) << "candump -> " << ext << " -> candump, byte for byte: see "
                                                      << shell("diff " + (dir / "in.log").string() + " " +
                                                               (dir / "back.log").string() + " | head -5");
  }
  const CliRun same = run("convert " + (dir / "in.log").string() + " " + (dir / "in.log").string(), dir);
  EXPECT_EQ(same.code, 2) << same.err;
  EXPECT_EQ(read_text(dir / "in.log"), original) << "the input is never overwritten";
  ASSERT_EQ(shell("{ " + cli_path().string() + " convert " + (dir / "in.log").string() + " - --output-format blf 2> " +
                  (dir / "pipe.err").string() + "; echo $? > " + (dir / "pipe.rc").string() + "; } | cat > /dev/null"),
            0);
  EXPECT_EQ(read_text(dir / "pipe.rc"), "2\n") << "a usage error";
  EXPECT_NE(read_text(dir / "pipe.err").find("BLF needs a seekable file"), std::string::npos) << read_text(dir / "pipe.err");
}

TEST(LogFormatsCli, DbcDecodeAndCalibrateReadAscAndBlfAsTheyReadCandump) {
  TempDir dir;
  const auto log = bench_log(dir);
  const std::string dbc = (source_dir() / "dbc/anglegw.dbc").string();
  const CliRun decoded = run("dbc decode " + dbc + " " + log.string(), dir);
  ASSERT_EQ(decoded.code, 0) << decoded.err;
  const CliRun calibrated = run("calibrate --json --log " + log.string(), dir);
  ASSERT_EQ(calibrated.code, 0) << calibrated.err;
  for (const char* ext : {"asc", "blf"}) {
    const auto converted = dir / (std::string("bench.") + ext);
    ASSERT_EQ(run("convert " + log.string() + " " + converted.string(), dir).code, 0);
    const CliRun d = run("dbc decode --channel-map 1=vcan0 " + dbc + " " + converted.string(), dir);
    ASSERT_EQ(d.code, 0) << d.err;
    EXPECT_EQ(d.out, decoded.out) << ext;
    const CliRun c = run("calibrate --json --log " + converted.string(), dir);
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_EQ(c.out, calibrated.out) << ext;
    const CliRun stdin_decode = run("dbc decode --channel-map 1=vcan0 " + dbc + " < " + converted.string(), dir);
    EXPECT_EQ(stdin_decode.out, decoded.out) << ext << " on standard input";
  }
}

}  // namespace
}  // namespace anglegw::test
