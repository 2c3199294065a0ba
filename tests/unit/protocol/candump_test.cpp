// candump log format: every syntax, malformed lines, round trips; files through LogReader/LogWriter.

#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace anglegw::protocol {
namespace {

LogRecord parse_ok(std::string_view line) {
  auto parsed = parse_candump_line(line);
  EXPECT_TRUE(parsed.has_value()) << line << ": " << (parsed ? "" : parsed.error().reason());
  return parsed ? *parsed : LogRecord{};
}

CandumpErrorCode parse_error(std::string_view line) {
  auto parsed = parse_candump_line(line);
  EXPECT_FALSE(parsed.has_value()) << line;
  return parsed ? CandumpErrorCode::kNotARecord : parsed.error().code;
}

std::string format(const LogRecord& record, FractionDigits digits = FractionDigits::k6) {
  std::array<char, kMaxCandumpLineLength> buffer{};
  const std::size_t n = format_candump_line(record, buffer, digits);
  return {buffer.data(), n};
}

TEST(Candump, StandardFrame) {
  const LogRecord r = parse_ok("(1436509052.249713) vcan0 123#DEADBEEF");
  EXPECT_EQ(r.frame.timestamp_ns, 1436509052249713000LL);
  EXPECT_EQ(r.interface_name(), "vcan0");
  EXPECT_EQ(r.frame.id, 0x123u);
  EXPECT_FALSE(r.frame.extended);
  EXPECT_EQ(r.frame.flags, 0);
  ASSERT_EQ(r.frame.length, 4);
  EXPECT_EQ(r.frame.data[0], 0xDE);
  EXPECT_EQ(r.frame.data[3], 0xEF);
}

TEST(Candump, ExtendedFrameKeptApartFromStandard) {
  const LogRecord e = parse_ok("(0.000001) can1 00000123#01");
  EXPECT_TRUE(e.frame.extended);
  EXPECT_EQ(e.frame.id, 0x123u);
  const LogRecord big = parse_ok("(0.000001) can1 1FFFFFFF#");
  EXPECT_TRUE(big.frame.extended);
  EXPECT_EQ(big.frame.id, 0x1FFFFFFFu);
  EXPECT_EQ(big.frame.length, 0);
}

TEST(Candump, LowercaseHexAndDotSeparators) {
  const LogRecord r = parse_ok("(1.000000) vcan0 7ff#de.ad.be.ef");
  EXPECT_EQ(r.frame.id, 0x7FFu);
  ASSERT_EQ(r.frame.length, 4);
  EXPECT_EQ(r.frame.data[1], 0xAD);
}

TEST(Candump, NineDigitFraction) {
  const LogRecord r = parse_ok("(1436509052.249713123) vcan0 123#");
  EXPECT_EQ(r.frame.timestamp_ns, 1436509052249713123LL);
  EXPECT_EQ(format(r, FractionDigits::k9), "(1436509052.249713123) vcan0 123#");
  EXPECT_EQ(format(r), "(1436509052.249713) vcan0 123#");
}

TEST(Candump, RemoteRequestWithAndWithoutLength) {
  const LogRecord plain = parse_ok("(1.000000) vcan0 123#R");
  EXPECT_TRUE(plain.frame.is_rtr());
  EXPECT_EQ(plain.frame.length, 0);
  const LogRecord with_length = parse_ok("(1.000000) vcan0 123#R5");
  EXPECT_TRUE(with_length.frame.is_rtr());
  EXPECT_EQ(with_length.frame.length, 5);
  EXPECT_EQ(format(with_length), "(0000000001.000000) vcan0 123#R5");
  EXPECT_EQ(parse_ok("(1.000000) vcan0 12345678#r").frame.extended, true);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#R9"), CandumpErrorCode::kBadRtrLength);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#RX"), CandumpErrorCode::kBadRtrLength);
}

TEST(Candump, CanFdOldAndNewFlags) {
  const LogRecord old_plain = parse_ok("(1.000000) vcan0 123##0112233");
  EXPECT_TRUE(old_plain.frame.is_fd());
  EXPECT_EQ(old_plain.frame.flags & (kFlagBrs | kFlagEsi), 0);
  EXPECT_EQ(old_plain.frame.length, 3);
  const LogRecord old_brs = parse_ok("(1.000000) vcan0 123##1112233");
  EXPECT_NE(old_brs.frame.flags & kFlagBrs, 0);
  const LogRecord new_plain = parse_ok("(1.000000) vcan0 123##4112233");
  EXPECT_TRUE(new_plain.frame.is_fd());
  EXPECT_EQ(new_plain.frame.flags & (kFlagBrs | kFlagEsi), 0);
  const LogRecord new_brs = parse_ok("(1.000000) vcan0 123##5112233");
  EXPECT_NE(new_brs.frame.flags & kFlagBrs, 0);
  EXPECT_EQ(new_brs.frame.flags & kFlagEsi, 0);
  const LogRecord esi = parse_ok("(1.000000) vcan0 123##3");
  EXPECT_NE(esi.frame.flags & kFlagBrs, 0);
  EXPECT_NE(esi.frame.flags & kFlagEsi, 0);
  EXPECT_EQ(esi.frame.length, 0);
  // Written without FDF, readable by old and new canplayer.
  EXPECT_EQ(format(new_brs), "(0000000001.000000) vcan0 123##1112233");
}

TEST(Candump, CanFd64Bytes) {
  std::string line = "(1.000000) vcan0 12345678##1";
  for (int i = 0; i < 64; ++i) line += "A5";
  const LogRecord r = parse_ok(line);
  EXPECT_TRUE(r.frame.extended);
  EXPECT_EQ(r.frame.length, 64);
  EXPECT_EQ(r.frame.data[63], 0xA5);
  EXPECT_EQ(parse_error(line + "00"), CandumpErrorCode::kTooLong);
  EXPECT_EQ(format(r), "(0000000001.000000) vcan0 " + line.substr(17));
}

TEST(Candump, ErrorFrame) {
  const LogRecord r = parse_ok("(1.000000) vcan0 20000004#0004000000000000");
  EXPECT_TRUE(r.frame.is_error());
  EXPECT_FALSE(r.frame.extended);
  EXPECT_EQ(r.frame.id, 0x4u);
  EXPECT_EQ(r.frame.length, 8);
  EXPECT_EQ(r.frame.data[1], 0x04);
  EXPECT_EQ(format(r), "(0000000001.000000) vcan0 20000004#0004000000000000");
  EXPECT_EQ(parse_error("(1.000000) vcan0 60000004#00"), CandumpErrorCode::kBadId);
}

TEST(Candump, Len8DlcSuffixAccepted) {
  const LogRecord r = parse_ok("(1.000000) vcan0 123#1122334455667788_C");
  EXPECT_EQ(r.frame.length, 8);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#11_C"), CandumpErrorCode::kBadData);
}

TEST(Candump, DirectionMarkerAndWhitespace) {
  EXPECT_EQ(parse_ok("(1.000000) vcan0 123#11 R").frame.length, 1);
  EXPECT_EQ(parse_ok("(1.000000) vcan0 123#11 R").direction, Direction::kRx);
  EXPECT_EQ(parse_ok("(1.000000) vcan0 123#11 T").direction, Direction::kTx);
  EXPECT_EQ(parse_ok("(1.000000) vcan0 123#11").direction, Direction::kUnknown);
  EXPECT_EQ(format(parse_ok("(1.000000) vcan0 123#11 T")), "(0000000001.000000) vcan0 123#11 T");
  EXPECT_EQ(format(parse_ok("(1.000000) vcan0 123#11")), "(0000000001.000000) vcan0 123#11");
  EXPECT_EQ(parse_ok("(1.000000) vcan0 123#11 T\r\n").frame.length, 1);
  EXPECT_EQ(parse_ok("(1.000000)  vcan0\t123#11   ").frame.id, 0x123u);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#11 X"), CandumpErrorCode::kTrailingGarbage);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#11 R extra"), CandumpErrorCode::kTrailingGarbage);
}

TEST(Candump, LinesNotStartingWithParenAreNotRecords) {
  EXPECT_EQ(parse_error(""), CandumpErrorCode::kNotARecord);
  EXPECT_EQ(parse_error("# comment"), CandumpErrorCode::kNotARecord);
  EXPECT_EQ(parse_error(" (1.000000) vcan0 123#"), CandumpErrorCode::kNotARecord);
  EXPECT_EQ(parse_error("vcan0 123 [2] 11 22"), CandumpErrorCode::kNotARecord);
}

TEST(Candump, MalformedLines) {
  EXPECT_EQ(parse_error("(1.00000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);     // 5 digits
  EXPECT_EQ(parse_error("(1.0000000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);   // 7 digits
  EXPECT_EQ(parse_error("(1.0000000000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);  // 10 digits
  EXPECT_EQ(parse_error("(.000000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(1.000000 vcan0 123#"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(1,000000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(99999999999.000000) vcan0 123#"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(1.000000)vcan0 123#"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(1.000000)"), CandumpErrorCode::kBadTimestamp);
  EXPECT_EQ(parse_error("(1.000000) "), CandumpErrorCode::kBadInterface);
  EXPECT_EQ(parse_error("(1.000000) averyveryverylongname 123#"), CandumpErrorCode::kBadInterface);
  // Found by candump_line_fuzz: a NUL in the name was kept, and the name written back was cut at it.
  EXPECT_EQ(parse_error(std::string_view("(1.000000) vc\0n0 123#", 21)), CandumpErrorCode::kBadInterface);
  EXPECT_EQ(parse_error("(1.000000) vc\x01n0 123#"), CandumpErrorCode::kBadInterface);
  EXPECT_EQ(parse_error("(1.000000) vcan/0 123#"), CandumpErrorCode::kBadInterface);
  EXPECT_EQ(parse_error("(1.000000) vcan:0 123#"), CandumpErrorCode::kBadInterface);
  EXPECT_EQ(parse_error("(1.000000) vcan0"), CandumpErrorCode::kBadId);
  EXPECT_EQ(parse_error("(1.000000) vcan0 12#11"), CandumpErrorCode::kBadId);
  EXPECT_EQ(parse_error("(1.000000) vcan0 1234#11"), CandumpErrorCode::kBadId);
  EXPECT_EQ(parse_error("(1.000000) vcan0 800#11"), CandumpErrorCode::kBadId);
  EXPECT_EQ(parse_error("(1.000000) vcan0 G23#11"), CandumpErrorCode::kBadId);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123"), CandumpErrorCode::kMissingHash);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#1"), CandumpErrorCode::kBadData);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#1G"), CandumpErrorCode::kBadData);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123#112233445566778899"), CandumpErrorCode::kTooLong);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123##"), CandumpErrorCode::kBadFdFlags);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123##X11"), CandumpErrorCode::kBadFdFlags);
  EXPECT_EQ(parse_error("(1.000000) vcan0 123##0112"), CandumpErrorCode::kBadData);
  EXPECT_EQ(parse_error("(1.000000) vcan0 20000004##0"), CandumpErrorCode::kBadFdFlags);
}

TEST(Candump, ErrorsCarryAColumnAndAReason) {
  auto parsed = parse_candump_line("(1.000000) vcan0 123#1G");
  ASSERT_FALSE(parsed);
  EXPECT_EQ(parsed.error().column, 22u);
  EXPECT_FALSE(parsed.error().reason().empty());
}

TEST(Candump, FrameOnlySyntax) {
  auto frame = parse_candump_frame("1F334455#1122334455667788");
  ASSERT_TRUE(frame);
  EXPECT_TRUE(frame->extended);
  EXPECT_EQ(frame->length, 8);
  std::array<char, 64> out{};
  const std::size_t n = format_candump_frame(*frame, out);
  EXPECT_EQ(std::string_view(out.data(), n), "1F334455#1122334455667788");
  EXPECT_EQ(format_candump_frame(*frame, std::span<char>(out.data(), 5)), 0u);
}

TEST(Candump, FormatRejectsSmallBuffers) {
  const LogRecord r = parse_ok("(1.000000) vcan0 123#11");
  std::array<char, 10> small{};
  EXPECT_EQ(format_candump_line(r, small), 0u);
}

TEST(Candump, RandomRoundTrip) {
  const unsigned seed = 20240613;
  std::mt19937 rng(seed);
  auto u32 = [&rng] { return static_cast<std::uint32_t>(rng()); };
  SCOPED_TRACE("seed " + std::to_string(seed));
  for (int i = 0; i < 5000; ++i) {
    LogRecord r;
    r.set_interface_name(i % 3 == 0 ? "vcan0" : (i % 3 == 1 ? "can1" : "a_long_name_15c"));
    Frame& f = r.frame;
    const unsigned kind = u32() % 5;
    f.timestamp_ns = static_cast<std::int64_t>(u32() % 4'000'000'000u) * 1'000'000'000 + (u32() % 1'000'000) * 1000;
    if (kind == 0) {  // classic std
      f.id = u32() & kMaxStandardId;
      f.length = static_cast<std::uint8_t>(u32() % 9);
    } else if (kind == 1) {  // classic ext
      f.extended = true;
      f.id = u32() & kMaxExtendedId;
      f.length = static_cast<std::uint8_t>(u32() % 9);
    } else if (kind == 2) {  // FD
      f.extended = (u32() & 1) != 0;
      f.id = u32() & (f.extended ? kMaxExtendedId : kMaxStandardId);
      f.flags = kFlagFd | static_cast<std::uint8_t>((u32() & 1) ? kFlagBrs : 0) |
                static_cast<std::uint8_t>((u32() & 1) ? kFlagEsi : 0);
      f.length = fd_length_for(u32() % 65);
    } else if (kind == 3) {  // RTR
      f.id = u32() & kMaxStandardId;
      f.flags = kFlagRtr;
      f.length = static_cast<std::uint8_t>(u32() % 9);
    } else {  // error
      f.id = u32() & 0x3FF;
      f.flags = kFlagError;
      f.length = 8;
    }
    if (!f.is_rtr())
      for (std::size_t b = 0; b < f.length; ++b) f.data[b] = static_cast<std::uint8_t>(u32());
    const std::string line = format(r);
    auto back = parse_candump_line(line);
    ASSERT_TRUE(back) << line << ": " << back.error().reason();
    EXPECT_EQ(back->interface_name(), r.interface_name()) << line;
    EXPECT_EQ(back->frame.timestamp_ns, f.timestamp_ns) << line;
    EXPECT_EQ(back->frame.id, f.id) << line;
    EXPECT_EQ(back->frame.extended, f.extended) << line;
    EXPECT_EQ(back->frame.flags, f.flags) << line;
    EXPECT_EQ(back->frame.length, f.length) << line;
    EXPECT_EQ(back->frame.data, f.data) << line;
    EXPECT_EQ(format(*back), line);
  }
}

LogReadOptions candump_options(bool skip = false) {
  LogReadOptions options;
  options.format = LogFormat::kCandump;
  options.skip_malformed = skip;
  return options;
}

TEST(CandumpReader, StopsAtTheFirstLineThatIsNoRecordWithFileLineAndColumn) {
  auto reader = LogReader::from_bytes("(1.000000) vcan0 123#11\n\n# header\n(2.000000) vcan0 123#1\n", "test.log",
                                      candump_options());
  ASSERT_TRUE(reader) << reader.error().message;
  LogRecord r;
  auto first = reader->next(r);
  ASSERT_TRUE(first);
  EXPECT_TRUE(*first);
  auto second = reader->next(r);  // the blank line is nothing; "# header" is no record
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().kind, ErrorKind::kBadData);
  EXPECT_EQ(second.error().message.rfind("test.log:3:1: not a candump record", 0), 0u) << second.error().message;
  EXPECT_NE(second.error().message.find("\"# header\""), std::string::npos) << second.error().message;
}

TEST(CandumpReader, SkipMalformedCountsAndKeepsTheFirstMessages) {
  auto reader = LogReader::from_bytes(
      "(1.000000) vcan0 123#11\nxx\n(2.000000) vcan0 123#1\n(bad\n(3.000000) vcan0 123#33", "m.log",
      candump_options(true));
  ASSERT_TRUE(reader);
  LogRecord r;
  int records = 0;
  for (;;) {
    auto next = reader->next(r);
    ASSERT_TRUE(next);
    if (!*next) break;
    ++records;
  }
  EXPECT_EQ(records, 2);
  EXPECT_EQ(r.frame.data[0], 0x33);  // last line without a newline is read
  EXPECT_EQ(reader->records(), 2u);
  EXPECT_EQ(reader->malformed(), 3u);
  EXPECT_EQ(reader->skipped(), 0u);
  ASSERT_EQ(reader->first_errors().size(), 3u);
  EXPECT_EQ(reader->first_errors()[0].rfind("m.log:2:1: not a candump record", 0), 0u);
  EXPECT_EQ(reader->first_errors()[1].rfind("m.log:3:22: bad data", 0), 0u) << reader->first_errors()[1];
  EXPECT_EQ(reader->first_errors()[2].rfind("m.log:4:2: bad timestamp", 0), 0u) << reader->first_errors()[2];
  EXPECT_EQ(reader->summary(), "2 records, 3 malformed records skipped");
}

TEST(CandumpReader, MissingFileIsAnIoError) {
  auto reader = LogReader::open("/nonexistent/dir/x.log");
  ASSERT_FALSE(reader);
  EXPECT_EQ(reader.error().kind, ErrorKind::kIo);
  EXPECT_NE(reader.error().message.find("/nonexistent/dir/x.log: "), std::string::npos);
}

TEST(CandumpWriter, FileRoundTrip) {
  const auto path = std::filesystem::temp_directory_path() / ("anglegw_candump_" + std::to_string(::getpid()) + ".log");
  {
    auto writer = LogWriter::open(path.string());
    ASSERT_TRUE(writer);
    EXPECT_EQ(writer->format(), LogFormat::kCandump);
    Frame f;
    f.id = 0x321;
    f.length = 2;
    f.data[0] = 0xAB;
    f.timestamp_ns = 1'700'000'000'123'456'789;
    ASSERT_TRUE(writer->write(f, "vcan1"));
    f.flags = kFlagFd | kFlagBrs;
    f.length = 12;
    ASSERT_TRUE(writer->write(f, "vcan1", Direction::kTx));
    EXPECT_EQ(writer->records(), 2u);
    ASSERT_TRUE(writer->close());
  }
  std::ifstream in(path);
  std::string line1, line2;
  std::getline(in, line1);
  std::getline(in, line2);
  EXPECT_EQ(line1, "(1700000000.123456) vcan1 321#AB00");
  EXPECT_EQ(line2, "(1700000000.123456) vcan1 321##1AB0000000000000000000000 T");
  auto reader = LogReader::open(path.string());
  ASSERT_TRUE(reader);
  LogRecord r;
  ASSERT_TRUE(reader->next(r).value_or(false));
  EXPECT_EQ(r.frame.timestamp_ns, 1'700'000'000'123'456'000);
  ASSERT_TRUE(reader->next(r).value_or(false));
  EXPECT_TRUE(r.frame.is_fd());
  EXPECT_EQ(r.frame.length, 12);
  EXPECT_EQ(r.direction, Direction::kTx);
  EXPECT_FALSE(reader->next(r).value_or(true));
  std::filesystem::remove(path);
}

TEST(CandumpWriter, UnwritablePathIsAnIoError) {
  auto writer = LogWriter::open("/nonexistent/dir/out.log");
  ASSERT_FALSE(writer);
  EXPECT_EQ(writer.error().kind, ErrorKind::kIo);
}

}  // namespace
}  // namespace anglegw::protocol
