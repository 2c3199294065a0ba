// LogReader and LogWriter: format recognition, Vector ASC and BLF read and written (every frame
// kind, header, channel, time and damage case), exact round trips through each format.

#include "anglegw/protocol/log_io.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "blf_builder.hpp"
#include "mixed_log.hpp"

namespace anglegw::protocol {
namespace {

using test::BlfBuilder;
using test::MixedLogOptions;
using test::mixed_records;

struct ReadAll {
  std::vector<LogRecord> records;
  std::string error;  // empty when the whole log was read
  LogFormat format = LogFormat::kCandump;
  std::size_t skipped = 0, malformed = 0;
  std::vector<std::string> first_errors;
};

ReadAll read_all(const std::string& bytes, const std::string& name, LogReadOptions options = {}) {
  ReadAll out;
  auto reader = LogReader::from_bytes(bytes, name, options);
  if (!reader) {
    out.error = reader.error().message;
    return out;
  }
  out.format = reader->format();
  LogRecord r;
  for (;;) {
    auto more = reader->next(r);
    if (!more) {
      out.error = more.error().message;
      break;
    }
    if (!*more) break;
    out.records.push_back(r);
  }
  out.skipped = reader->skipped();
  out.malformed = reader->malformed();
  out.first_errors = reader->first_errors();
  return out;
}

LogReadOptions forced(LogFormat format, bool skip = false) {
  LogReadOptions o;
  o.format = format;
  o.skip_malformed = skip;
  return o;
}

bool same_frame(const Frame& a, const Frame& b) {
  if (a.id != b.id || a.extended != b.extended || a.flags != b.flags || a.length != b.length ||
      a.timestamp_ns != b.timestamp_ns)
    return false;
  return a.is_rtr() || std::equal(a.data.begin(), a.data.begin() + a.length, b.data.begin());
}

std::string describe(const LogRecord& r) {
  std::array<char, kMaxCandumpLineLength> text{};
  return std::string(text.data(), format_candump_line(r, text, FractionDigits::k9));
}

// A mixed log of every frame kind (independent of the simulator), fixed seed.

std::string write_all(const std::vector<LogRecord>& records, LogFormat format, const std::string& channel_map = "") {
  std::string bytes;
  LogWriteOptions options;
  options.channels = ChannelMap::parse(channel_map).value();
  auto writer = LogWriter::to_memory(bytes, format, options);
  for (const auto& r : records) EXPECT_TRUE(writer.write(r));
  EXPECT_TRUE(writer.close());
  return bytes;
}

// Every record the same; an unknown direction reads back as Rx (ASC and BLF have no "unknown"),
// except on error frames, which carry none.
void expect_same_records(const std::vector<LogRecord>& expected, const std::vector<LogRecord>& got) {
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const LogRecord& e = expected[i];
    const LogRecord& g = got[i];
    EXPECT_TRUE(same_frame(e.frame, g.frame)) << "record " << i << ": " << describe(e) << " read back as " << describe(g);
    EXPECT_EQ(g.interface_name(), e.interface_name()) << "record " << i;
    const Direction want = e.direction == Direction::kUnknown && !e.frame.is_error() ? Direction::kRx : e.direction;
    EXPECT_EQ(g.direction, want) << "record " << i << ": " << describe(e);
  }
}

// Runs `body` with the process in time zone `zone`, restoring the previous one.
template <typename Body>
void in_time_zone(const char* zone, Body body) {
  const char* old = std::getenv("TZ");
  const std::string saved = old != nullptr ? old : "";
  ::setenv("TZ", zone, 1);
  ::tzset();
  body();
  if (old != nullptr) ::setenv("TZ", saved.c_str(), 1);
  else ::unsetenv("TZ");
  ::tzset();
}

// ---- recognising the format ------------------------------------------------------------------

TEST(LogFormat, RecognisedFromTheContent) {
  EXPECT_EQ(read_all("(1.000000) vcan0 123#11\n", "a.txt").format, LogFormat::kCandump);
  EXPECT_EQ(read_all("date Tue Nov 14 22:13:20.123 2023\nbase hex  timestamps absolute\n", "a.log").format, LogFormat::kAsc);
  EXPECT_EQ(read_all("\n   0.001000 1  123             Rx   d 1 11\n", "x").format, LogFormat::kAsc);
  EXPECT_EQ(read_all("// comment\n", "x").format, LogFormat::kAsc);
  BlfBuilder blf;
  EXPECT_EQ(read_all(blf.file(), "a.asc").format, LogFormat::kBlf);
  EXPECT_EQ(read_all("", "empty.asc").format, LogFormat::kAsc);  // nothing to read: the extension says
  EXPECT_EQ(read_all("", "empty").format, LogFormat::kCandump);
}

TEST(LogFormat, WhatIsNoneOfThemSaysWhatItLooksLike) {
  const auto plain = read_all("  vcan0  123   [2]  11 22\n  vcan0  124   [0]\n", "capture.log");
  EXPECT_NE(plain.error.find("capture.log:1: this is candump's default format"), std::string::npos) << plain.error;
  EXPECT_NE(plain.error.find("candump -L"), std::string::npos) << plain.error;
  const auto stamped = read_all(" (1700000000.000000)  vcan0  123   [2]  11 22\n", "t.log");
  EXPECT_NE(stamped.error.find("candump's default format"), std::string::npos) << stamped.error;
  const auto nul = read_all(std::string(4096, '\0'), "zero.log");
  EXPECT_NE(nul.error.find("zero.log:1: not a candump, ASC or BLF log: it starts with NUL bytes"), std::string::npos) << nul.error;
  const auto binary = read_all(std::string("\x7f" "ELF\x02\x01\x01\0\0\0", 10), "prog");
  EXPECT_NE(binary.error.find("not a candump, ASC or BLF log: binary data"), std::string::npos) << binary.error;
  const auto text = read_all("\n\ngarbage line\n(1.000000) vcan0 123#\n", "g.log");
  EXPECT_NE(text.error.find("g.log:3: not a candump, ASC or BLF log: its first line is \"garbage line\""), std::string::npos)
      << text.error;
  const auto not_blf = read_all("LOG?", "x.blf");
  EXPECT_NE(not_blf.error.find("a .blf file starts with \"LOGG\""), std::string::npos) << not_blf.error;
}

TEST(LogFormat, NamesAndExtensions) {
  EXPECT_EQ(parse_log_format("asc"), LogFormat::kAsc);
  EXPECT_EQ(parse_log_format("BLF"), std::nullopt);
  EXPECT_EQ(log_format_for_extension("dir.x/a.BLF"), LogFormat::kBlf);
  EXPECT_EQ(log_format_for_extension("a.Asc"), LogFormat::kAsc);
  EXPECT_EQ(log_format_for_extension("dir.asc/a"), std::nullopt);
  EXPECT_EQ(to_string(LogFormat::kBlf), "blf");
}

// ---- text lines --------------------------------------------------------------------------------

TEST(LogText, ALineLongerThanTheLimitIsAnErrorNotAMemoryHog) {
  const std::string huge = "(1.000000) vcan0 123#11\n" + std::string(1 << 20, 'x');
  const auto r = read_all(huge, "big.log");
  ASSERT_EQ(r.records.size(), 1u);
  EXPECT_NE(r.error.find("big.log:2:1: line longer than 16384 bytes"), std::string::npos) << r.error;
  const auto skipped = read_all(huge + "\n(2.000000) vcan0 123#22\n", "big.log", forced(LogFormat::kCandump, true));
  EXPECT_EQ(skipped.records.size(), 2u) << skipped.error;
  EXPECT_EQ(skipped.malformed, 1u);
  const auto asc = read_all("// x\n" + std::string(20000, '1'), "big.asc");
  EXPECT_NE(asc.error.find("big.asc:2:1: line longer than 16384 bytes"), std::string::npos) << asc.error;
}

TEST(LogText, ANulBlockInFrontOfALineIsAnErrorNamingIt) {
  const std::string text = "(1.000000) vcan0 123#11\n(2.000000) vcan0 123#22\n" + std::string(4096, '\0') +
                           "(3.000000) vcan0 123#33\n(4.000000) vcan0 123#44\n";
  const auto r = read_all(text, "nul.log");
  EXPECT_EQ(r.records.size(), 2u);
  EXPECT_NE(r.error.find("nul.log:3:1: not a candump record"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("\\x00\\x00"), std::string::npos) << "bytes escaped: " << r.error;
}

// ---- ASC reading -------------------------------------------------------------------------------

// As CANoe writes it: header, version comment, trigger block, internal events, statistics, chip
// states, symbolic names, CANoe's trailing fields, transmit requests.
constexpr const char* kCanoeAsc =
    "date Tue Nov 14 10:13:20.500 pm 2023\n"
    "base hex  timestamps absolute\n"
    "internal events logged\n"
    "// version 13.0.0\n"
    "Begin Triggerblock Tue Nov 14 10:13:20.500 pm 2023\n"
    "   0.000000 Start of measurement\n"
    "   0.001000 1  Statistic: D 0 R 0 XD 0 XR 0 E 0 O 0 B 0.00%\n"
    "   0.002000 CAN 1 Status:chip status error active\n"
    "   0.010000 1  123             Rx   d 8 01 02 03 04 05 06 07 08  Length = 228000 BitCount = 118 ID = 291\n"
    "   0.010100 2  1FFFFFFFx       Tx   d 2 AA BB\n"
    "   0.010200 1  7FF             Rx   r 4\n"
    "   0.010300 1  100             Rx   r\n"
    "   0.010400 1  123             TxRq d 1 00\n"
    "   0.010500 CANFD   1 Rx        3A9  MsgName                            1 1 a 16 00 01 02 03 04 05 06 07 08 09 0a 0b 0c 0d 0e 0f   130000  130     7000 1234 46500250 460a0250 20011736 20010205\n"
    "   0.010600 CANFD   2 Tx   12345678x                                    0 0 8  8 11 22 33 44 55 66 77 88   130000  130        0 0 0 0 0 0\n"
    "   0.010700 CANFD   1 Rx        200                                     0 0 3  0   130000  130       10 0 0 0 0 0\n"
    "   0.010800 1  ErrorFrame\n"
    "   0.010900 CANFD   1 Rx ErrorFrame Not Acknowledge error, dominant error flag  fffe c7 31ca Arb. 556 44 0 f 64 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00   130000  130 0 0 0 0 0 0\n"
    "End TriggerBlock\n";

TEST(AscReader, ReadsWhatCanoeWrites) {
  const auto r = read_all(kCanoeAsc, "canoe.asc");
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.format, LogFormat::kAsc);
  EXPECT_EQ(r.skipped, 5u) << "comment, Start of measurement, statistics, chip status, transmit request";
  ASSERT_EQ(r.records.size(), 9u);
  std::tm tm{};
  tm.tm_year = 123, tm.tm_mon = 10, tm.tm_mday = 14, tm.tm_hour = 22, tm.tm_min = 13, tm.tm_sec = 20, tm.tm_isdst = -1;
  const std::int64_t start_ns = static_cast<std::int64_t>(std::mktime(&tm)) * 1'000'000'000 + 500'000'000;
  const auto& c = r.records[0];
  EXPECT_EQ(c.frame.timestamp_ns, start_ns + 10'000'000);
  EXPECT_EQ(c.frame.id, 0x123u);
  EXPECT_EQ(c.frame.length, 8);
  EXPECT_EQ(c.frame.data[7], 0x08);
  EXPECT_EQ(c.direction, Direction::kRx);
  EXPECT_EQ(c.interface_name(), "can0");
  const auto& e = r.records[1];
  EXPECT_TRUE(e.frame.extended);
  EXPECT_EQ(e.frame.id, 0x1FFFFFFFu);
  EXPECT_EQ(e.direction, Direction::kTx);
  EXPECT_EQ(e.interface_name(), "can1");
  EXPECT_EQ(e.frame.timestamp_ns, start_ns + 10'100'000);
  EXPECT_TRUE(r.records[2].frame.is_rtr());
  EXPECT_EQ(r.records[2].frame.length, 4);
  EXPECT_TRUE(r.records[3].frame.is_rtr());
  EXPECT_EQ(r.records[3].frame.length, 0);
  const auto& fd = r.records[4];
  EXPECT_EQ(fd.frame.flags, kFlagFd | kFlagBrs | kFlagEsi);
  EXPECT_EQ(fd.frame.id, 0x3A9u);
  EXPECT_EQ(fd.frame.length, 16);
  EXPECT_EQ(fd.frame.data[15], 0x0F);
  const auto& classic_on_fd = r.records[5];
  EXPECT_EQ(classic_on_fd.frame.flags, 0) << "flags without FDF: a classic frame on an FD channel";
  EXPECT_EQ(classic_on_fd.frame.length, 8);
  EXPECT_EQ(classic_on_fd.frame.id, 0x12345678u);
  EXPECT_TRUE(classic_on_fd.frame.extended);
  EXPECT_EQ(classic_on_fd.direction, Direction::kTx);
  const auto& remote_on_fd = r.records[6];
  EXPECT_EQ(remote_on_fd.frame.flags, kFlagRtr);
  EXPECT_EQ(remote_on_fd.frame.length, 3);
  for (std::size_t i : {7u, 8u}) {
    const Frame& ef = r.records[i].frame;
    EXPECT_TRUE(ef.is_error());
    EXPECT_EQ(ef.id, 0x80u) << "as asc2log reads it: CAN_ERR_BUSERROR";
    EXPECT_EQ(ef.length, 8);
  }
}

TEST(AscReader, RelativeTimestampsAddUpAndDecimalBaseReadsDecimal) {
  const auto r = read_all(
      "date Tue Nov 14 22:13:20 2023\nbase dec  timestamps relative\n"
      "   0.5000 1  291             Rx   d 2 255 16\n"
      "   0.2500 1  Statistic: D 0\n"
      "   0.2500 1  100x            Rx   d 1 9\n",
      "rel.asc");
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.records[1].frame.timestamp_ns - r.records[0].frame.timestamp_ns, 500'000'000)
      << "a delta from the preceding event, whatever it is";
  EXPECT_EQ(r.records[0].frame.id, 291u);
  EXPECT_EQ(r.records[0].frame.data[0], 255);
  EXPECT_EQ(r.records[0].frame.data[1], 16);
  EXPECT_EQ(r.records[1].frame.id, 100u);
  EXPECT_TRUE(r.records[1].frame.extended);
}

TEST(AscReader, MixedRelativeAndAbsoluteTimestampsAreAnError) {
  const auto r = read_all(
      "base hex  timestamps absolute\n   1.000000 1  123 Rx d 0\nbase hex  timestamps relative\n   1.000000 1  123 Rx d 0\n",
      "mixed.asc", forced(LogFormat::kAsc, true));
  EXPECT_EQ(r.records.size(), 1u);
  EXPECT_NE(r.error.find("mixed.asc:3:"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("timestamps relative here, but absolute at line 1"), std::string::npos) << r.error;
}

TEST(AscReader, MalformedLinesNameFileLineAndColumn) {
  const std::string head = "base hex  timestamps absolute\n";
  struct Case {
    const char* line;
    const char* message;
  };
  const Case cases[] = {
      {"   1.000000 1  123             Rx   d 8 01 02 03\n", "bad.asc:2:49: DLC 8 but 3 data bytes"},
      {"   1.000000 1  123             Rx   d 2 01 XY\n", "bad.asc:2:44: bad data byte \"XY\""},
      {"   1.000000 1  800             Rx   d 0\n", "bad.asc:2:16: bad CAN id \"800\""},
      {"   1.000000 1  123             Sx   d 0\n", "bad.asc:2:32: expected Rx or Tx"},
      {"   1.000000 CANFD 1 Rx 123 1 0 9 16 00\n", "data length 16 but 1 data bytes"},
      {"   1.000000 CANFD 1 Rx 123 1 0 9 16 00 01 02 03 04 05 06 07 08 09 0a 0b 0c 0d 0e 0f 0 0 1000\n",
       "bad.asc:2:34: data length 16 beyond what DLC 9 holds"},
      {"   1.0x0000 1  123  Rx d 0\n", "bad.asc:2:4: bad timestamp"},
      {"garbage line\n", "bad.asc:2:1: not an ASC line: \"garbage line\""},
      {"date Someday\n", "bad.asc:2:1: unreadable date"},
  };
  for (const Case& c : cases) {
    const auto r = read_all(head + c.line + "   2.000000 1  123 Rx d 0\n", "bad.asc");
    EXPECT_NE(r.error.find(c.message), std::string::npos) << c.line << " -> " << r.error;
    const auto skipped = read_all(head + c.line + "   2.000000 1  123 Rx d 0\n", "bad.asc", forced(LogFormat::kAsc, true));
    EXPECT_TRUE(skipped.error.empty()) << skipped.error;
    EXPECT_EQ(skipped.malformed, 1u) << c.line;
    EXPECT_EQ(skipped.records.size(), 1u) << c.line;
  }
}

TEST(AscReader, DatesInEveryFormCanoeAndPythonCanWrite) {
  in_time_zone("UTC", [] {
    for (const char* date : {"date Tue Nov 14 22:13:20.250 2023", "date Tue Nov 14 10:13:20.250 PM 2023",
                             "date Di Nov 14 22:13:20.250 2023", "date Nov 14 22:13:20.25 2023",
                             "date Tue Nov 14 10:13:20.250 pm 2023"}) {
      const auto r = read_all(std::string(date) + "\n   0.000000 1  1 Rx d 0\n", "d.asc");
      ASSERT_EQ(r.records.size(), 1u) << date << ": " << r.error;
      EXPECT_EQ(r.records[0].frame.timestamp_ns, 1'700'000'000'250'000'000) << date;
    }
    const auto german = read_all("date Mi Dez 06 00:00:00.000 2023\n   0.000000 1  1 Rx d 0\n", "d.asc");
    ASSERT_EQ(german.records.size(), 1u) << german.error;
    EXPECT_EQ(german.records[0].frame.timestamp_ns, 1'701'820'800'000'000'000);
    const auto midnight = read_all("date Wed Dec 06 12:00:00.000 am 2023\n   0.000000 1  1 Rx d 0\n", "d.asc");
    ASSERT_EQ(midnight.records.size(), 1u) << midnight.error;
    EXPECT_EQ(midnight.records[0].frame.timestamp_ns, 1'701'820'800'000'000'000) << "12 am is midnight";
  });
}

TEST(AscReader, ChannelsNameInterfacesAsAsc2logOrAsMapped) {
  const std::string text = "   0.0 1  1 Rx d 0\n   0.0 2  1 Rx d 0\n   0.0 0  1 Rx d 0\n   0.0 12  1 Rx d 0\n";
  const auto plain = read_all(text, "c.asc", forced(LogFormat::kAsc));
  ASSERT_EQ(plain.records.size(), 4u) << plain.error;
  EXPECT_EQ(plain.records[0].interface_name(), "can0");
  EXPECT_EQ(plain.records[1].interface_name(), "can1");
  EXPECT_EQ(plain.records[2].interface_name(), "canX");
  EXPECT_EQ(plain.records[3].interface_name(), "can11");
  LogReadOptions options = forced(LogFormat::kAsc);
  options.channels = ChannelMap::parse("2=vcan1,12=slcan0").value();
  const auto mapped = read_all(text, "c.asc", options);
  ASSERT_EQ(mapped.records.size(), 4u);
  EXPECT_EQ(mapped.records[0].interface_name(), "can0");
  EXPECT_EQ(mapped.records[1].interface_name(), "vcan1");
  EXPECT_EQ(mapped.records[3].interface_name(), "slcan0");
}

TEST(ChannelMap, ParseErrorsSayWhatIsExpected) {
  EXPECT_TRUE(ChannelMap::parse("").has_value());
  EXPECT_EQ(ChannelMap::parse("1=can0,3=vcan1").value().channel_of("vcan1"), 3u);
  for (const char* bad : {"can0", "0=can0", "1=", "1=can0,1=can1", "1=can0,2=can0", "x=can0", "1=a/b",
                          "1=sixteencharsxxxx"}) {
    const auto map = ChannelMap::parse(bad);
    ASSERT_FALSE(map) << bad;
    EXPECT_EQ(map.error().kind, ErrorKind::kUsage);
  }
}

// ---- ASC writing -------------------------------------------------------------------------------

TEST(AscWriter, LinesAsLog2ascAndCanoeLayThemOut) {
  in_time_zone("UTC", [] {
    std::vector<LogRecord> records(5);
    records[0].frame.timestamp_ns = 1'700'000'000'123'456'789;  // the date: .123; this record at +0.000456
    records[0].frame.id = 0x123;
    records[0].frame.length = 2;
    records[0].frame.data = {0x11, 0x22};
    records[0].set_interface_name("vcan7");
    records[1] = records[0];
    records[1].frame.timestamp_ns += 1'000'000;
    records[1].frame.extended = true;
    records[1].frame.id = 0x1FFFFFFF;
    records[1].frame.flags = kFlagRtr;
    records[1].frame.length = 8;
    records[1].direction = Direction::kTx;
    records[1].set_interface_name("vcan3");
    records[2] = records[0];
    records[2].frame.flags = kFlagFd | kFlagBrs;
    records[2].frame.length = 12;
    records[2].frame.timestamp_ns = 1'700'000'001'000'000'000;
    records[3] = records[2];
    records[3].frame.flags = kFlagError;
    records[3].frame.id = 0x4;
    records[3].frame.length = 8;
    records[3].frame.data = {0, 0x04};
    records[4] = records[0];
    records[4].frame.timestamp_ns = 1'699'999'999'000'000'000;  // before the start
    std::string bytes;
    auto writer = LogWriter::to_memory(bytes, LogFormat::kAsc);
    for (const auto& r : records) ASSERT_TRUE(writer.write(r));
    ASSERT_TRUE(writer.close());
    EXPECT_EQ(writer.clamped(), 1u);
    EXPECT_EQ(bytes,
              "date Tue Nov 14 22:13:20.123 2023\n"
              "base hex  timestamps absolute\n"
              "no internal events logged\n"
              "Begin Triggerblock Tue Nov 14 22:13:20.123 2023\n"
              "   0.000456 1  123             Rx   d 2 11 22\n"
              "   0.001456 2  1FFFFFFFx       Tx   r 8\n"
              "   0.877000 CANFD   1 Rx         123                                  1 0 9 12 11 22 00 00 00 00 00 00 00 "
              "00 00 00        0    0     3000        0        0        0        0        0\n"
              "   0.877000 1  ErrorFrame // SocketCAN 20000004#0004000000000000\n"
              "   0.000000 1  123             Rx   d 2 11 22\n"
              "End TriggerBlock\n");
  });
}

TEST(AscWriter, ChannelsByFirstAppearanceOrMapNeverZero) {
  std::vector<LogRecord> records(3);
  records[0].set_interface_name("vcan5");
  records[1].set_interface_name("can0");
  records[2].set_interface_name("vcan5");
  std::string bytes;
  LogWriteOptions options;
  options.channels = ChannelMap::parse("1=can0").value();
  auto writer = LogWriter::to_memory(bytes, LogFormat::kAsc, options);
  for (const auto& r : records) ASSERT_TRUE(writer.write(r));
  ASSERT_TRUE(writer.close());
  const auto back = read_all(bytes, "ch.asc", forced(LogFormat::kAsc));
  ASSERT_EQ(back.records.size(), 3u);
  EXPECT_EQ(back.records[0].interface_name(), "can1") << "vcan5 took channel 2: 1 is mapped to can0";
  EXPECT_EQ(back.records[1].interface_name(), "can0");
  for (std::size_t pos = bytes.find("\n   "); pos != std::string::npos; pos = bytes.find("\n   ", pos + 1))
    EXPECT_NE(bytes.substr(pos + 12, 2), "0 ") << "channel 0 written: " << bytes.substr(pos + 1, 40);
}

// ---- BLF reading -------------------------------------------------------------------------------

// File offsets of the top-level objects (the containers), walked by their sizes.
std::vector<std::size_t> container_offsets(const std::string& file) {
  std::vector<std::size_t> offsets;
  for (std::size_t pos = 144; pos + 16 <= file.size();) {
    offsets.push_back(pos);
    std::uint32_t size = 0;
    for (int i = 3; i >= 0; --i) size = size << 8 | static_cast<unsigned char>(file[pos + 8 + static_cast<std::size_t>(i)]);
    pos += size + size % 4;
  }
  return offsets;
}

TEST(BlfReader, EveryObjectKindAndHeaderVersion) {
  in_time_zone("UTC", [] {
    BlfBuilder b;
    b.top_level(65, std::string(8, 'm'), 0);  // an application object before the containers
    b.object(1, BlfBuilder::can_message(1, 0x00, 8, 0x123, {1, 2, 3, 4, 5, 6, 7, 8}), 1'000, 1);
    b.object(86, BlfBuilder::can_message(2, 0x01, 3, 0x80000000u | 0x1ABCDEF, {9, 8, 7}, true), 2'000, 2);
    b.object(1, BlfBuilder::can_message(1, 0x80, 5, 0x7FF, {}), 300, 3, true);  // 10 µs units: 3 ms
    b.object(100, BlfBuilder::can_fd_message(1, 0x00, 13, 0x55, 0x07, std::vector<std::uint8_t>(32, 0xA5)), 4'000, 1);
    b.object(100, BlfBuilder::can_fd_message(1, 0x81, 2, 0x56, 0x00, {}), 4'500, 1);  // classic remote in an FD object
    b.object(101, BlfBuilder::can_fd_message64(3, 15, 0x80000000u | 0x10, 0x1000 | 0x2000, 1, std::vector<std::uint8_t>(64, 0x5A)), 5'000, 1);
    b.object(101, BlfBuilder::can_fd_message64(1, 12, 0x20, 0x1000, 0, std::vector<std::uint8_t>(24, 0x33), 16), 6'000, 1);
    b.object(101, BlfBuilder::can_fd_message64(1, 8, 0x21, 0x1000, 2, std::vector<std::uint8_t>(8, 0)), 6'500, 1);  // TxRq
    b.object(73, BlfBuilder::can_error_ext(1, 0x04, {0, 0x04, 0, 0, 0, 0, 0, 0}), 7'000, 1);
    b.object(2, std::string("\x01\x00\x00\x00", 4), 8'000, 1);
    b.object(999, std::string(12, 'x'), 9'000, 1);  // unknown: skipped and counted
    for (const bool zlib : {true, false}) {
      for (const std::size_t container : {std::size_t{128 * 1024}, std::size_t{50}, std::size_t{7}}) {
        const auto r = read_all(b.file(container, zlib, {2023, 11, 2, 14, 22, 13, 20, 250}), "k.blf");
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_EQ(r.skipped, 3u) << "the application object, the transmit request, the unknown object";
        ASSERT_EQ(r.records.size(), 9u) << "containers of " << container;
        const std::int64_t start = 1'700'000'000'250'000'000;
        EXPECT_EQ(r.records[0].frame.timestamp_ns, start + 1'000);
        EXPECT_EQ(r.records[0].frame.data[7], 8);
        EXPECT_EQ(r.records[0].direction, Direction::kRx);
        EXPECT_EQ(r.records[0].interface_name(), "can0");
        EXPECT_TRUE(r.records[1].frame.extended);
        EXPECT_EQ(r.records[1].frame.id, 0x1ABCDEFu);
        EXPECT_EQ(r.records[1].frame.length, 3);
        EXPECT_EQ(r.records[1].direction, Direction::kTx);
        EXPECT_EQ(r.records[1].interface_name(), "can1");
        EXPECT_EQ(r.records[2].frame.timestamp_ns, start + 3'000'000);
        EXPECT_TRUE(r.records[2].frame.is_rtr());
        EXPECT_EQ(r.records[2].frame.length, 5);
        EXPECT_EQ(r.records[3].frame.flags, kFlagFd | kFlagBrs | kFlagEsi);
        EXPECT_EQ(r.records[3].frame.length, 32);
        EXPECT_EQ(r.records[3].frame.data[31], 0xA5);
        EXPECT_EQ(r.records[4].frame.flags, kFlagRtr);
        EXPECT_EQ(r.records[4].frame.length, 2);
        EXPECT_EQ(r.records[5].frame.flags, kFlagFd | kFlagBrs);
        EXPECT_EQ(r.records[5].frame.length, 64);
        EXPECT_EQ(r.records[5].interface_name(), "can2");
        EXPECT_EQ(r.records[5].direction, Direction::kTx);
        EXPECT_EQ(r.records[6].frame.length, 24);
        EXPECT_EQ(r.records[6].frame.data[15], 0x33);
        EXPECT_EQ(r.records[6].frame.data[16], 0) << "valid bytes beyond the object's data read as zeros";
        EXPECT_TRUE(r.records[7].frame.is_error());
        EXPECT_EQ(r.records[7].frame.id, 0x04u);
        EXPECT_EQ(r.records[7].frame.data[1], 0x04);
        EXPECT_TRUE(r.records[8].frame.is_error());
        EXPECT_EQ(r.records[8].frame.id, 0x80u);
      }
    }
  });
}

TEST(BlfReader, DamageGivesFileOffsetNeverACrash) {
  BlfBuilder b;
  for (int i = 0; i < 200; ++i) b.object(1, BlfBuilder::can_message(1, 0, 8, 0x100 + i, {1, 2, 3}), i * 1000);
  const std::string good = b.file(1024);
  ASSERT_TRUE(read_all(good, "g.blf").error.empty());

  // The file cut inside its third container.
  const std::size_t third = container_offsets(good).at(2);
  const auto cut = read_all(good.substr(0, third + 40), "cut.blf");
  EXPECT_NE(cut.error.find("cut.blf:" + std::to_string(third) + ": truncated: the file ends inside the log container"),
            std::string::npos)
      << cut.error;
  EXPECT_GT(cut.records.size(), 0u) << "what came before is read";

  // A flipped byte in the middle of a zlib stream.
  std::string corrupt = good;
  corrupt[third + 32 + 10] = static_cast<char>(corrupt[third + 32 + 10] ^ 0x55);
  const auto z = read_all(corrupt, "z.blf");
  EXPECT_NE(z.error.find("z.blf:" + std::to_string(third) + ": "), std::string::npos) << z.error;
  EXPECT_FALSE(z.error.empty());

  // An object size smaller than its header, inside a container.
  BlfBuilder small;
  small.object(1, BlfBuilder::can_message(1, 0, 1, 0x1, {1}), 0);
  std::string bad_size = small.file(1 << 20, false);
  bad_size.replace(144 + 32 + 8, 4, std::string("\x08\x00\x00\x00", 4));
  const auto s = read_all(bad_size, "s.blf");
  EXPECT_NE(s.error.find("s.blf:144+0: bad object header (header size 32, object size 8)"), std::string::npos) << s.error;

  // An object larger than what follows it.
  std::string too_big = small.file(1 << 20, false);
  too_big.replace(144 + 32 + 8, 4, std::string("\x00\x10\x00\x00", 4));
  const auto t = read_all(too_big, "t.blf");
  EXPECT_NE(t.error.find("t.blf:144+0: truncated: the log ends inside an object of 4096 bytes"), std::string::npos) << t.error;

  // A container whose data is shorter than its header declares.
  std::string declared = small.file(1 << 20, false);
  declared.replace(144 + 24, 4, std::string("\x40\x00\x00\x00", 4));
  const auto d = read_all(declared, "d.blf");
  EXPECT_NE(d.error.find("d.blf:144: the log container holds 48 bytes, its header declares 64"), std::string::npos) << d.error;

  // Junk where the next container should start.
  const auto junk = read_all(good + "JUNKJUNKJUNKJUNK", "j.blf");
  const std::size_t last = container_offsets(good).back();
  const std::size_t end = last + (good.size() - last) / 4 * 4;  // the last container's end, its padding aside
  EXPECT_NE(junk.error.find(": expected a BLF object (\"LOBJ\"), found"), std::string::npos) << junk.error;
  EXPECT_GE(std::stoul(junk.error.substr(6)), end - 3) << junk.error;
  EXPECT_LE(std::stoul(junk.error.substr(6)), good.size()) << junk.error;
  EXPECT_EQ(junk.records.size(), 200u);

  // A header too short to hold its fields; a file header cut short.
  std::string header = good.substr(0, 8);
  header[4] = 16;
  EXPECT_NE(read_all(header, "h.blf").error.find("h.blf:4: bad file header size 16"), std::string::npos);
  EXPECT_NE(read_all(good.substr(0, 100), "h.blf").error.find("h.blf:100: truncated: the file ends inside its header"),
            std::string::npos);

  // With --skip-malformed, a broken file is counted and ends: the records before it are kept.
  const auto skipped = read_all(good.substr(0, third + 40), "cut.blf", forced(LogFormat::kBlf, true));
  EXPECT_TRUE(skipped.error.empty()) << skipped.error;
  EXPECT_EQ(skipped.malformed, 1u);
  EXPECT_EQ(skipped.records.size(), cut.records.size());
}

TEST(BlfReader, MalformedObjectsAreRecordsToSkipOrStopAt) {
  BlfBuilder b;
  b.object(1, BlfBuilder::can_message(1, 0, 1, 0x1, {1}), 0);
  b.object(1, BlfBuilder::can_message(1, 0, 20, 0x2, {}), 1);     // DLC 20
  b.object(1, BlfBuilder::can_message(1, 0, 1, 0x900, {}), 2);    // standard id above 7FF
  b.object(1, std::string(6, '\0'), 3);                           // too small for a CAN message
  b.object(1, BlfBuilder::can_message(1, 0, 1, 0x3, {3}), 4, 7);  // header version 7
  b.object(1, BlfBuilder::can_message(1, 0, 1, 0x4, {4}), 5);
  const auto stop = read_all(b.file(), "m.blf");
  EXPECT_EQ(stop.records.size(), 1u);
  EXPECT_NE(stop.error.find("m.blf:144+48: CAN message DLC 20"), std::string::npos) << stop.error;
  const auto skip = read_all(b.file(), "m.blf", forced(LogFormat::kBlf, true));
  EXPECT_TRUE(skip.error.empty()) << skip.error;
  ASSERT_EQ(skip.records.size(), 2u);
  EXPECT_EQ(skip.records[1].frame.id, 4u);
  EXPECT_EQ(skip.malformed, 4u);
  ASSERT_EQ(skip.first_errors.size(), 4u);
  EXPECT_NE(skip.first_errors[3].find("object header version 7 unknown"), std::string::npos) << skip.first_errors[3];
}

// ---- BLF writing -------------------------------------------------------------------------------

TEST(BlfWriter, HeaderHoldsSizesCountAndLocalStartNeverChannelZero) {
  in_time_zone("Europe/Berlin", [] {
    auto records = mixed_records(7, 20000, {.whole_microseconds = false});
    const std::string bytes = write_all(records, LogFormat::kBlf);
    ASSERT_GE(bytes.size(), 144u);
    auto u32 = [&](std::size_t at) {
      return static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at]) | static_cast<unsigned char>(bytes[at + 1]) << 8 |
                                        static_cast<unsigned char>(bytes[at + 2]) << 16 |
                                        static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 3])) << 24);
    };
    auto u16 = [&](std::size_t at) { return u32(at) & 0xFFFF; };
    EXPECT_EQ(bytes.substr(0, 4), "LOGG");
    EXPECT_EQ(u32(4), 144u);
    EXPECT_EQ(u32(16), bytes.size()) << "file size";
    EXPECT_EQ(u32(32), records.size()) << "object count";
    std::time_t seconds = static_cast<std::time_t>(records[0].frame.timestamp_ns / 1'000'000'000);
    std::tm local{};
    ::localtime_r(&seconds, &local);
    EXPECT_EQ(u16(40), static_cast<std::uint32_t>(local.tm_year + 1900));
    EXPECT_EQ(u16(42), static_cast<std::uint32_t>(local.tm_mon + 1));
    EXPECT_EQ(u16(46), static_cast<std::uint32_t>(local.tm_mday));
    EXPECT_EQ(u16(48), static_cast<std::uint32_t>(local.tm_hour)) << "local time, as CANoe shows it";
    EXPECT_EQ(u16(54), static_cast<std::uint32_t>(records[0].frame.timestamp_ns / 1'000'000 % 1000));
    // Containers: every one declares 128 KiB of data but the last.
    std::size_t containers = 0;
    for (std::size_t pos = 144; pos + 32 <= bytes.size(); ++containers) {
      ASSERT_EQ(bytes.substr(pos, 4), "LOBJ") << "container " << containers;
      ASSERT_EQ(u32(pos + 12), 10u);
      const std::uint32_t size = u32(pos + 8);
      if (pos + size + size % 4 < bytes.size()) {
        EXPECT_EQ(u32(pos + 24), 128u * 1024u);
      }
      pos += size + size % 4;
    }
    EXPECT_GT(containers, 5u);
    const auto back = read_all(bytes, "w.blf");
    ASSERT_TRUE(back.error.empty()) << back.error;
    for (const auto& r : back.records) ASSERT_NE(r.interface_name(), "canX") << "channel 0 written";
  });
}

// ---- round trips -------------------------------------------------------------------------------

TEST(LogRoundTrip, CandumpAscCandumpKeepsEveryFrameKindToTheMicrosecond) {
  const auto records = mixed_records(20261218, 5000);
  const std::string candump = write_all(records, LogFormat::kCandump);
  const auto from_candump = read_all(candump, "mixed.log");
  ASSERT_TRUE(from_candump.error.empty()) << from_candump.error;
  const std::string asc = write_all(from_candump.records, LogFormat::kAsc, "1=vcan0,2=vcan1");
  LogReadOptions options;
  options.channels = ChannelMap::parse("1=vcan0,2=vcan1").value();
  const auto back = read_all(asc, "mixed.asc", options);
  ASSERT_TRUE(back.error.empty()) << back.error;
  EXPECT_EQ(back.skipped, 0u);
  expect_same_records(records, back.records);
  EXPECT_EQ(write_all(back.records, LogFormat::kCandump), candump) << "the candump text itself comes back";
}

TEST(LogRoundTrip, CandumpBlfCandumpKeepsEveryFrameKindToTheNanosecond) {
  for (const char* zone : {"UTC", "Europe/Berlin"}) {
    in_time_zone(zone, [] {
      const auto records = mixed_records(20261219, 20000, {.whole_microseconds = false});
      const std::string blf = write_all(records, LogFormat::kBlf, "1=vcan0,2=vcan1");
      LogReadOptions options;
      options.channels = ChannelMap::parse("1=vcan0,2=vcan1").value();
      const auto back = read_all(blf, "mixed.blf", options);
      ASSERT_TRUE(back.error.empty()) << back.error;
      EXPECT_EQ(back.skipped, 0u);
      EXPECT_EQ(back.format, LogFormat::kBlf);
      expect_same_records(records, back.records);
      EXPECT_EQ(write_all(back.records, LogFormat::kCandump), write_all(records, LogFormat::kCandump));
    });
  }
}

TEST(LogRoundTrip, AcrossTheDaylightSavingChangeInLocalTime) {
  in_time_zone("Europe/Berlin", [] {
    // 2023-03-26 00:59:59.9995 UTC: 01:59:59 local, a moment before the clocks go to 03:00.
    std::vector<LogRecord> records(3);
    records[0].frame.timestamp_ns = 1'679'792'399'999'500'000;
    records[1].frame.timestamp_ns = records[0].frame.timestamp_ns + 1'000'000;
    records[2].frame.timestamp_ns = records[0].frame.timestamp_ns + 3'600'000'000'000;
    for (auto& r : records) r.set_interface_name("can0");
    for (LogFormat format : {LogFormat::kAsc, LogFormat::kBlf}) {
      const auto back = read_all(write_all(records, format), "dst");
      ASSERT_EQ(back.records.size(), 3u) << back.error;
      for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(back.records[i].frame.timestamp_ns, records[i].frame.timestamp_ns) << to_string(format) << " " << i;
      }
    }
  });
}

}  // namespace
}  // namespace anglegw::protocol
