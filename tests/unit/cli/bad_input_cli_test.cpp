// Issue 14, "nothing silently wrong", through the built `anglegw`: DBCs whose values cannot
// work (a factor of infinity or 0, a 9-byte classic message, a role's signal that does not fit),
// binary files quoted in messages, and paths that are no regular file (a directory, a FIFO,
// /dev/zero) as DBC, configuration and log: each gets a clear message and its exit code, none
// hangs (every command runs under `timeout`, whose 124 would fail the test).

#include <sys/stat.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::test {
namespace {

namespace fs = std::filesystem;

struct Output {
  std::string text;  // stdout and stderr
  int code = -1;
};

Output run(const std::string& args) {
  Output o;
  o.code = shell("timeout 20 " + cli_path().string() + " " + args + " 2>&1", &o.text);
  return o;
}

// The shipped DBC with `from` replaced by `to` (once).
fs::path edited_dbc(const TempDir& dir, const std::string& name, const std::string& from, const std::string& to) {
  std::string text = read_text(source_dir() / "dbc" / "anglegw.dbc");
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  const fs::path path = dir.path() / name;
  write_text(path, text);
  return path;
}

constexpr const char* kXRaw = " SG_ X_RAW : 16|16@1- (1,0) [-32768|32767] \"counts\" GATEWAY";

// Seen: a factor of 1e400 was accepted with no warning and `dbc encode … S=5` wrote zeros (exit 0);
// a factor of 0 was accepted. cantools accepts both: a warning, an error with --strict; encoding
// a physical value through them is refused; the gateway refuses a role bound to such a signal.
TEST(BadDbc, AnInfiniteOrZeroFactorIsAWarningAnErrorWhenStrictAndNeverEncodes) {
  TempDir dir;
  for (const std::string factor : {"1e400", "0"}) {
    const fs::path dbc = edited_dbc(dir, "factor.dbc", kXRaw,
                                    " SG_ X_RAW : 16|16@1- (" + factor + ",0) [-32768|32767] \"counts\" GATEWAY");
    const Output check = run("dbc check " + dbc.string());
    EXPECT_EQ(check.code, 0) << check.text;
    EXPECT_NE(check.text.find("factor.dbc:43:"), std::string::npos) << check.text;
    EXPECT_NE(check.text.find("no physical value can be encoded"), std::string::npos) << check.text;
    const Output strict = run("dbc check --strict " + dbc.string());
    EXPECT_EQ(strict.code, 1) << strict.text;
    const std::string values = " SENSOR_RAW CRC=0 COUNTER=0 SENSOR_STATUS=0 X_RAW=5 Y_RAW=0 TEMPERATURE=0";
    const Output shipped = run("dbc encode " + (source_dir() / "dbc" / "anglegw.dbc").string() + values);
    EXPECT_EQ(shipped.code, 0) << shipped.text;
    const Output encode = run("dbc encode " + dbc.string() + values);
    EXPECT_NE(encode.code, 0) << "factor " << factor << ": no zeros written for X_RAW=5\n" << encode.text;
    const Output gateway = run("run --dbc " + dbc.string() + " --replay /dev/null --output - --no-persist --calib " +
                               (dir.path() / "calib.json").string());
    EXPECT_EQ(gateway.code, 1) << gateway.text;
    EXPECT_NE(gateway.text.find("X_RAW"), std::string::npos) << gateway.text;
  }
}

// Seen: a 9-byte classic message passed `check` but `encode` refused it.
TEST(BadDbc, AClassicMessageLongerThan8BytesIsAWarningAnErrorWhenStrict) {
  TempDir dir;
  const fs::path dbc = edited_dbc(dir, "nine.dbc", "BO_ 192 REF_ANGLE: 6 REFERENCE", "BO_ 192 REF_ANGLE: 9 REFERENCE");
  const Output check = run("dbc check " + dbc.string());
  EXPECT_EQ(check.code, 0) << check.text;
  EXPECT_NE(check.text.find("REF_ANGLE is 9 bytes long but classic CAN"), std::string::npos) << check.text;
  EXPECT_EQ(run("dbc check --strict " + dbc.string()).code, 1);
}

// Seen: a SENSOR_RAW of length 0 (every signal "does not fit", logged at info level) ran and
// published valid angles. A role's signal that does not fit its message never runs.
TEST(BadDbc, ARoleWhoseSignalDoesNotFitItsMessageNeverRuns) {
  TempDir dir;
  const fs::path dbc = edited_dbc(dir, "empty.dbc", "BO_ 160 SENSOR_RAW: 8 SENSOR_ECU", "BO_ 160 SENSOR_RAW: 0 SENSOR_ECU");
  const Output gateway = run("run --dbc " + dbc.string() + " --replay /dev/null --output - --no-persist --calib " +
                             (dir.path() / "calib.json").string());
  EXPECT_EQ(gateway.code, 1) << gateway.text;
  EXPECT_NE(gateway.text.find("does not fit in message 'SENSOR_RAW'"), std::string::npos) << gateway.text;
}

// Seen: an error about a binary file echoed its raw bytes to the terminal. Messages quote what
// they found with control bytes and bytes that are not UTF-8 escaped (\xNN).
TEST(BadDbc, MessagesAboutABinaryFilePrintEscapedBytes) {
  TempDir dir;
  const fs::path dbc = dir.path() / "binary.dbc";
  write_text(dbc, "VERSION \"\"\nBO_ 1 AB: 8 X\n SG_ S : 0|8@1+ (1,0) [0|1] \"\" X\nBA_ \"\x01\x1b[31m\xff\" BO_ 1 2;\n");
  const Output check = run("dbc check " + dbc.string());
  EXPECT_EQ(check.code, 0) << check.text;
  for (const char raw : {'\x01', '\x1b', '\xff'})
    EXPECT_EQ(check.text.find(raw), std::string::npos) << "raw byte 0x" << std::hex << (static_cast<int>(raw) & 0xFF)
                                                        << " in: " << check.text;
  EXPECT_NE(check.text.find("binary.dbc:4:1: attribute \"\\x01\\x1b[31m\\xff\""), std::string::npos) << check.text;
}

// Seen: a directory given as the DBC said "file too large (9223372036854775807 bytes)".
TEST(BadDbc, ADirectoryAsTheDbcSaysSo) {
  TempDir dir;
  const Output check = run("dbc check " + dir.path().string());
  EXPECT_EQ(check.code, 3) << check.text;
  EXPECT_NE(check.text.find(dir.path().string() + ": is a directory, not a file"), std::string::npos) << check.text;
}

// Seen: a directory as the DBC said "file too large (9223372036854775807 bytes)"; a store or log
// that is a FIFO hung; /dev/zero was read until memory ran out. Every DBC, configuration and log
// path that is not a regular file (logs: or '-') is refused at once, saying what it is (exit 3).
TEST(OddPaths, DirectoriesFifosAndDevicesAreRefusedAtOnceSayingWhatTheyAre) {
  TempDir dir;
  const fs::path fifo = dir.path() / "fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string calib = " --no-persist --calib " + (dir.path() / "calib.json").string();
  struct Case {
    fs::path path;
    const char* what;
  };
  const Case cases[] = {{dir.path(), "is a directory"}, {fifo, "is a FIFO"}, {"/dev/zero", "is a device"}};
  for (const Case& c : cases) {
    const std::string p = c.path.string();
    for (const std::string& args :
         {"dbc check " + p, "dbc decode " + p + " /dev/null", "run --dbc " + p + " --replay /dev/null --output -" + calib,
          "run --config " + p + " --replay /dev/null --output -" + calib, "run --replay " + p + " --output -" + calib,
          "convert " + p + " " + (dir.path() / "out.log").string(),
          "dbc decode " + (source_dir() / "dbc" / "anglegw.dbc").string() + " " + p}) {
      const Output o = run(args);
      EXPECT_EQ(o.code, 3) << args << "\n" << o.text;
      EXPECT_NE(o.text.find(p + ": " + c.what), std::string::npos) << args << "\n" << o.text;
    }
  }
  // Standard input stays a log: '-' reads it, whatever it is.
  EXPECT_EQ(shell("printf '' | timeout 20 " + cli_path().string() + " run --replay - --output /dev/null" + calib +
                  " 2>/dev/null"),
            0);
}

// Seen: `run --replay … --output - | head -1` was killed by SIGPIPE (exit 141). A reader of
// standard output that goes away is a normal stop (exit 0, nothing more printed); any other
// failed write to standard output (/dev/full) is an I/O error, exit 3.
TEST(ClosedStdout, AReaderThatGoesAwayIsANormalStopAndAFailedWriteIsExit3) {
  TempDir dir;
  const fs::path log = dir.path() / "in.log", rc = dir.path() / "rc", first = dir.path() / "first.txt",
                 err = dir.path() / "err.txt";
  ASSERT_EQ(run("simulate --duration 5 --output " + log.string()).code, 0);
  const std::string dbc = (source_dir() / "dbc" / "anglegw.dbc").string();
  const std::string calib = " --no-persist --calib " + (dir.path() / "calib.json").string();
  for (const std::string& args : {"run --replay " + log.string() + " --output -" + calib,
                                  std::string("simulate --duration 5 --output -"), "dbc decode " + dbc + " " + log.string(),
                                  "convert " + log.string() + " -"}) {
    const std::string command = "{ timeout 20 " + cli_path().string() + " " + args + " 2> " + err.string() +
                                "; echo $? > " + rc.string() + "; } | head -1 > " + first.string();
    ASSERT_EQ(shell(command), 0) << command;
    EXPECT_EQ(read_text(rc), "0\n") << args << "\n" << read_text(err);
    for (const char* message : {"Broken pipe", "write failed", "reader went away", "[error]"})
      EXPECT_EQ(read_text(err).find(message), std::string::npos) << args << ": nothing more printed\n" << read_text(err);
    const std::string line = read_text(first);
    EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << args << ": " << line;
    std::string errors;
    const int code = shell("timeout 20 " + cli_path().string() + " " + args + " 2>&1 > /dev/full", &errors);
    EXPECT_EQ(code, 3) << args << " > /dev/full\n" << errors;
    EXPECT_NE(errors.find("No space left on device"), std::string::npos) << args << "\n" << errors;
  }
}

}  // namespace
}  // namespace anglegw::test
