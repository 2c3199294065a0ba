// ASC and BLF against the tools CAN users already have, none of them written here: Debian's
// python3-can 4.1 (ASCReader/ASCWriter, BLFReader/BLFWriter, can.logconvert) and can-utils 2020.11
// (log2asc, asc2log). Files anglegw writes read identically in them; files they write read in
// anglegw as they read them. Their known quirks are compared around, never copied:
//   - python-can 4.1 reads a CANFD line of data length 0 as a remote frame;
//   - its ASC and BLF writers start the log at the first message's time rounded to the
//     millisecond, and its readers return that plus the offsets: compared with what its reader
//     returns for the same file;
//   - Vector's ErrorFrame line carries no error class: asc2log and python-can read it as a bare
//     error (asc2log: CAN_ERR_BUSERROR, 8 zero bytes);
//   - log2asc drops the first record's sub-second part from the date; asc2log reads what is in the
//     file: compared with asc2log's reading of the same file;
//   - asc2log leaves tm_isdst of the date it parses uninitialised (get_date()'s `struct tm tms;`,
//     still so upstream): from run to run its dates come out right or one hour off. Compared
//     around: one shift for the whole file, 0 or one hour, and every gap exact.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "anglegw/protocol/log_io.hpp"
#include "mixed_log.hpp"
#include "test_files.hpp"

namespace anglegw::protocol {
namespace {

using nlohmann::json;
using test::MixedLogOptions;
using test::mixed_records;
namespace fs = std::filesystem;

constexpr const char* kPython = "/usr/bin/python3";  // Debian's, with python3-can (not a pyenv shim)

// Reads a log with python-can into JSON lines, or writes JSON lines into a log with it.
constexpr const char* kPythonTool = R"PY(
import json, sys, can
mode, path = sys.argv[1], sys.argv[2]
if mode == "read":
    reader = can.ASCReader(path, relative_timestamp=False) if path.endswith(".asc") else can.BLFReader(path)
    for m in reader:
        print(json.dumps({"t": repr(m.timestamp), "id": m.arbitration_id, "ext": m.is_extended_id,
                          "rtr": m.is_remote_frame, "fd": m.is_fd, "brs": m.bitrate_switch,
                          "esi": m.error_state_indicator, "err": m.is_error_frame, "rx": m.is_rx,
                          "ch": m.channel, "dlc": m.dlc, "data": bytes(m.data).hex()}))
else:
    writer = can.ASCWriter(path) if path.endswith(".asc") else can.BLFWriter(path)
    for line in sys.stdin:
        j = json.loads(line)
        writer.on_message_received(can.Message(
            timestamp=float(j["t"]), arbitration_id=j["id"], is_extended_id=j["ext"], is_remote_frame=j["rtr"],
            is_fd=j["fd"], bitrate_switch=j["brs"], error_state_indicator=j["esi"], is_error_frame=j["err"],
            is_rx=j["rx"], channel=j["ch"], dlc=j["dlc"], data=bytes.fromhex(j["data"])))
    writer.stop()
)PY";

struct Tools {
  bool python = false, can_utils = false;
};

const Tools& tools() {
  static const Tools t = [] {
    Tools found;
    found.python = test::shell(std::string(kPython) + " -c 'import can' > /dev/null 2>&1") == 0;
    found.can_utils = test::shell("command -v log2asc > /dev/null && command -v asc2log > /dev/null") == 0;
    return found;
  }();
  return t;
}

#define REQUIRE_PYTHON_CAN() \
  if (!tools().python) GTEST_SKIP() << "python3-can is not installed (" << kPython << "): run vcan-scripts/install-deps.sh"
#define REQUIRE_CAN_UTILS() \
  if (!tools().can_utils) GTEST_SKIP() << "can-utils (log2asc, asc2log) is not installed: run vcan-scripts/install-deps.sh"

// The process (and every tool it runs) in time zone `zone` for one test.
class InteropTest : public ::testing::Test {
 protected:
  void in_zone(const char* zone) {
    ::setenv("TZ", zone, 1);
    ::tzset();
  }
  void SetUp() override {
    const char* tz = std::getenv("TZ");
    had_tz_ = tz != nullptr;
    if (had_tz_) old_tz_ = tz;
    in_zone("UTC");
  }
  void TearDown() override {
    if (had_tz_) ::setenv("TZ", old_tz_.c_str(), 1);
    else ::unsetenv("TZ");
    ::tzset();
  }
  test::TempDir dir_;

 private:
  bool had_tz_ = false;
  std::string old_tz_;
};


std::string hex(const Frame& f) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  if (f.is_rtr()) return s;
  for (std::size_t i = 0; i < f.length; ++i) s += {kHex[f.data[i] >> 4], kHex[f.data[i] & 0xF]};
  return s;
}

std::string describe(const LogRecord& r) {
  std::array<char, kMaxCandumpLineLength> text{};
  return std::string(text.data(), format_candump_line(r, text, FractionDigits::k9));
}

void write_log(const fs::path& path, const std::vector<LogRecord>& records, const std::string& map = "") {
  LogWriteOptions options;
  options.channels = ChannelMap::parse(map).value();
  auto writer = LogWriter::open(path.string(), options);
  ASSERT_TRUE(writer) << writer.error().message;
  for (const auto& r : records) ASSERT_TRUE(writer->write(r));
  ASSERT_TRUE(writer->close());
}

std::vector<LogRecord> read_log(const fs::path& path, const std::string& map = "") {
  LogReadOptions options;
  options.channels = ChannelMap::parse(map).value();
  auto reader = LogReader::open(path.string(), options);
  EXPECT_TRUE(reader) << (reader ? "" : reader.error().message);
  std::vector<LogRecord> records;
  if (!reader) return records;
  LogRecord r;
  for (;;) {
    auto more = reader->next(r);
    EXPECT_TRUE(more) << (more ? "" : more.error().message);
    if (!more || !*more) break;
    records.push_back(r);
  }
  return records;
}

std::vector<json> python_read(const fs::path& log, const fs::path& dir) {
  test::write_text(dir / "tool.py", kPythonTool);
  std::string out;
  EXPECT_EQ(test::shell(std::string(kPython) + " " + (dir / "tool.py").string() + " read " + log.string() + " 2>&1", &out), 0)
      << out;
  std::vector<json> messages;
  std::size_t pos = 0;
  for (std::size_t end; (end = out.find('\n', pos)) != std::string::npos; pos = end + 1) {
    auto j = json::parse(out.substr(pos, end - pos), nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << out.substr(pos, end - pos);
    if (!j.is_discarded()) messages.push_back(j);
  }
  return messages;
}

json to_python(const LogRecord& r, int channel) {
  const Frame& f = r.frame;
  char t[40];
  std::snprintf(t, sizeof t, "%lld.%06lld", static_cast<long long>(f.timestamp_ns / 1'000'000'000),
                static_cast<long long>(f.timestamp_ns % 1'000'000'000 / 1000));
  return {{"t", t},          {"id", f.id},          {"ext", f.extended},
          {"rtr", f.is_rtr()}, {"fd", f.is_fd()},   {"brs", (f.flags & kFlagBrs) != 0},
          {"esi", (f.flags & kFlagEsi) != 0}, {"err", f.is_error()}, {"rx", r.direction != Direction::kTx},
          {"ch", channel},   {"dlc", f.length},     {"data", hex(f)}};
}

void python_write(const fs::path& log, const std::vector<LogRecord>& records, const fs::path& dir) {
  test::write_text(dir / "tool.py", kPythonTool);
  std::string lines;
  for (const auto& r : records) lines += to_python(r, r.interface_name() == "vcan1" ? 1 : 0).dump() + "\n";
  test::write_text(dir / "in.jsonl", lines);
  std::string out;
  ASSERT_EQ(test::shell(std::string(kPython) + " " + (dir / "tool.py").string() + " write " + log.string() + " < " +
                            (dir / "in.jsonl").string() + " 2>&1",
                        &out),
            0)
      << out;
}

// python-can's timestamps are float seconds (about 0.2 µs apart at today's epoch): compared to 1 µs.
std::int64_t python_ns(const json& m) { return std::llround(std::stod(m["t"].get<std::string>()) * 1e6) * 1000; }

// A record as python-can returned it, against ours. `classic_error`: python's error frames carry
// no detail (ASC); `fd_zero_is_remote`: python-can 4.1 reads an FD line of length 0 as remote.
void expect_same(const LogRecord& ours, const json& theirs, const std::string& what, bool error_detail,
                 bool fd_zero_is_remote) {
  const Frame& f = ours.frame;
  SCOPED_TRACE(what + ": " + describe(ours) + " vs " + theirs.dump());
  EXPECT_LT(std::llabs(python_ns(theirs) - f.timestamp_ns), 1000) << "to 1 µs";
  EXPECT_EQ(theirs["err"].get<bool>(), f.is_error());
  if (f.is_error()) {
    if (error_detail) {
      EXPECT_EQ(theirs["id"].get<std::uint32_t>(), f.id);
      EXPECT_EQ(theirs["data"].get<std::string>(), hex(f));
    }
    return;
  }
  EXPECT_EQ(theirs["id"].get<std::uint32_t>(), f.id);
  EXPECT_EQ(theirs["ext"].get<bool>(), f.extended);
  EXPECT_EQ(theirs["fd"].get<bool>(), f.is_fd());
  EXPECT_EQ(theirs["brs"].get<bool>(), (f.flags & kFlagBrs) != 0);
  EXPECT_EQ(theirs["esi"].get<bool>(), (f.flags & kFlagEsi) != 0);
  EXPECT_EQ(theirs["rx"].get<bool>(), ours.direction != Direction::kTx);
  EXPECT_EQ(theirs["ch"].get<int>(), ours.interface_name() == "vcan1" ? 1 : 0);
  if (fd_zero_is_remote && f.is_fd() && f.length == 0) {
    EXPECT_TRUE(theirs["rtr"].get<bool>()) << "python-can 4.1's reading of a CANFD line without data";
    return;
  }
  EXPECT_EQ(theirs["rtr"].get<bool>(), f.is_rtr());
  EXPECT_EQ(theirs["dlc"].get<unsigned>(), f.length);
  EXPECT_EQ(theirs["data"].get<std::string>(), hex(f));
}

// ---- python-can ------------------------------------------------------------------------------

TEST_F(InteropTest, PythonCanReadsOurAscAsWeWroteIt) {
  REQUIRE_PYTHON_CAN();
  const auto records = mixed_records(41, 3000);
  write_log(dir_ / "ours.asc", records, "1=vcan0,2=vcan1");
  const auto theirs = python_read(dir_ / "ours.asc", dir_.path());
  ASSERT_EQ(theirs.size(), records.size());
  for (std::size_t i = 0; i < records.size(); ++i)
    expect_same(records[i], theirs[i], "record " + std::to_string(i), false, true);
}

TEST_F(InteropTest, PythonCanReadsOurBlfAsWeWroteItInAnyTimeZone) {
  REQUIRE_PYTHON_CAN();
  for (const char* zone : {"UTC", "Europe/Berlin", "America/New_York"}) {
    in_zone(zone);
    const auto records = mixed_records(42, 6000);
    write_log(dir_ / "ours.blf", records, "1=vcan0,2=vcan1");
    const auto theirs = python_read(dir_ / "ours.blf", dir_.path());
    ASSERT_EQ(theirs.size(), records.size()) << zone;
    for (std::size_t i = 0; i < records.size(); ++i)
      expect_same(records[i], theirs[i], std::string(zone) + " record " + std::to_string(i), true, false);
  }
}

TEST_F(InteropTest, WeReadPythonCansAscAsItDoes) {
  REQUIRE_PYTHON_CAN();
  const auto records = mixed_records(43, 3000);
  python_write(dir_ / "theirs.asc", records, dir_.path());
  const auto expected = python_read(dir_ / "theirs.asc", dir_.path());
  const auto ours = read_log(dir_ / "theirs.asc", "1=vcan0,2=vcan1");
  ASSERT_EQ(ours.size(), expected.size());
  ASSERT_EQ(ours.size(), records.size());
  for (std::size_t i = 0; i < ours.size(); ++i) {
    expect_same(ours[i], expected[i], "record " + std::to_string(i), false, true);
    if (!records[i].frame.is_error()) {
      EXPECT_EQ(ours[i].frame.id, records[i].frame.id);
      EXPECT_EQ(hex(ours[i].frame), hex(records[i].frame)) << "record " << i;
    }
  }
}

TEST_F(InteropTest, WeReadPythonCansBlfAsItDoesInAnyTimeZone) {
  REQUIRE_PYTHON_CAN();
  for (const char* zone : {"UTC", "Europe/Berlin"}) {
    in_zone(zone);
    const auto records = mixed_records(44, 6000);
    python_write(dir_ / "theirs.blf", records, dir_.path());  // CAN_MESSAGE, CAN_FD_MESSAGE, CAN_ERROR_EXT
    const auto expected = python_read(dir_ / "theirs.blf", dir_.path());
    const auto ours = read_log(dir_ / "theirs.blf", "1=vcan0,2=vcan1");
    ASSERT_EQ(ours.size(), expected.size()) << zone;
    ASSERT_EQ(ours.size(), records.size()) << zone;
    for (std::size_t i = 0; i < ours.size(); ++i) {
      expect_same(ours[i], expected[i], std::string(zone) + " record " + std::to_string(i), true, false);
      EXPECT_EQ(hex(ours[i].frame), hex(records[i].frame)) << "record " << i;
    }
  }
}

TEST_F(InteropTest, PythonLogconvertOfOurAscIsABlfWeReadTheSame) {
  REQUIRE_PYTHON_CAN();
  const auto records = mixed_records(45, 3000, {.error_frames = false});
  write_log(dir_ / "ours.asc", records);
  std::string out;
  ASSERT_EQ(test::shell(std::string(kPython) + " -m can.logconvert " + (dir_ / "ours.asc").string() + " " +
                            (dir_ / "converted.blf").string() + " 2>&1",
                        &out),
            0)
      << out;
  const auto back = read_log(dir_ / "converted.blf");
  ASSERT_EQ(back.size(), records.size());
  // logconvert reads ASC with relative timestamps: the log starts at 0, every gap is kept.
  for (std::size_t i = 0; i < records.size(); ++i) {
    SCOPED_TRACE("record " + std::to_string(i) + ": " + describe(records[i]) + " vs " + describe(back[i]));
    const Frame& a = records[i].frame;
    const Frame& b = back[i].frame;
    const std::int64_t gap_b = b.timestamp_ns - back[0].frame.timestamp_ns;
    const std::int64_t gap_a = a.timestamp_ns - records[0].frame.timestamp_ns;
    EXPECT_LT(std::llabs(gap_b - gap_a), 1000) << "to 1 µs (python-can truncates float seconds to ns)";
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.extended, a.extended);
    if (a.is_fd() && a.length == 0) continue;  // python-can 4.1 reads it as remote
    EXPECT_EQ(b.flags, a.flags);
    EXPECT_EQ(b.length, a.length);
    EXPECT_EQ(hex(b), hex(a));
    EXPECT_EQ(back[i].direction, records[i].direction);
  }
}

// ---- can-utils -------------------------------------------------------------------------------

// A candump file as asc2log writes it, read back, its timestamps moved by asc2log's date error
// (see the top): that error must be 0 or one hour, the same for every record.
std::vector<LogRecord> asc2log(const fs::path& asc, const fs::path& dir, std::int64_t true_start_ns) {
  const auto out = dir / "asc2log.log";
  std::string err;
  EXPECT_EQ(test::shell("asc2log -I " + asc.string() + " -O " + out.string() + " 2>&1", &err), 0) << err;
  EXPECT_EQ(err, "") << "asc2log warned (a locale missing?)";
  auto records = read_log(out);
  if (records.empty()) return records;
  const std::int64_t shift = records[0].frame.timestamp_ns - true_start_ns;
  constexpr std::int64_t kHour = 3'600'000'000'000;
  EXPECT_TRUE(shift == 0 || shift == kHour || shift == -kHour) << "asc2log's date is off by " << shift << " ns";
  if (shift == 0 || shift == kHour || shift == -kHour)
    for (auto& r : records) r.frame.timestamp_ns -= shift;
  return records;
}

TEST_F(InteropTest, Asc2logReadsOurAscAsWeWroteIt) {
  REQUIRE_CAN_UTILS();
  const auto records = mixed_records(46, 5000);
  write_log(dir_ / "ours.asc", records);
  const auto theirs = asc2log(dir_ / "ours.asc", dir_.path(), records[0].frame.timestamp_ns);
  ASSERT_EQ(theirs.size(), records.size());
  // Channels by first appearance, named can{N-1} by asc2log.
  const std::string first = std::string(records[0].interface_name());
  for (std::size_t i = 0; i < records.size(); ++i) {
    const LogRecord& a = records[i];
    const LogRecord& b = theirs[i];
    SCOPED_TRACE("record " + std::to_string(i) + ": " + describe(a) + " vs asc2log's " + describe(b));
    EXPECT_EQ(b.frame.timestamp_ns, a.frame.timestamp_ns);
    EXPECT_EQ(b.interface_name(), a.interface_name() == first ? "can0" : "can1");
    if (a.frame.is_error()) {
      EXPECT_TRUE(b.frame.is_error());
      EXPECT_EQ(b.frame.id, 0x80u) << "asc2log's reading of an ErrorFrame line";
      continue;
    }
    EXPECT_EQ(b.frame.id, a.frame.id);
    EXPECT_EQ(b.frame.extended, a.frame.extended);
    EXPECT_EQ(b.frame.flags, a.frame.flags);
    EXPECT_EQ(b.frame.length, a.frame.length);
    EXPECT_EQ(hex(b.frame), hex(a.frame));
    EXPECT_EQ(b.direction, a.direction);
  }
}

TEST_F(InteropTest, WeReadLog2ascAsAsc2logReadsIt) {
  REQUIRE_CAN_UTILS();
  auto records = mixed_records(47, 5000);
  write_log(dir_ / "in.log", records);
  std::string err;
  ASSERT_EQ(test::shell("log2asc -I " + (dir_ / "in.log").string() + " -O " + (dir_ / "theirs.asc").string() +
                            " vcan0 vcan1 2>&1",
                        &err),
            0)
      << err;
  const auto ours = read_log(dir_ / "theirs.asc");
  ASSERT_FALSE(ours.empty());
  const auto expected = asc2log(dir_ / "theirs.asc", dir_.path(), ours[0].frame.timestamp_ns);
  ASSERT_EQ(ours.size(), records.size());
  ASSERT_EQ(ours.size(), expected.size());
  for (std::size_t i = 0; i < ours.size(); ++i) {
    SCOPED_TRACE("record " + std::to_string(i) + ": ours " + describe(ours[i]) + " vs asc2log's " + describe(expected[i]));
    EXPECT_EQ(describe(ours[i]), describe(expected[i]));
    // log2asc dates the log by the first record's whole second: the gaps are exact.
    EXPECT_EQ(ours[i].frame.timestamp_ns - ours[0].frame.timestamp_ns,
              records[i].frame.timestamp_ns - records[0].frame.timestamp_ns);
  }
}

}  // namespace
}  // namespace anglegw::protocol
