// Interoperability with can-utils on vcan: frames we send appear in `candump -L`, logs we write play
// with `canplayer`, logs `candump -l` writes parse; `anglegw monitor` prints what cangen sends and
// writes what it receives into ASC and BLF logs.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <string>
#include <thread>
#include <vector>

#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/transport.hpp"
#include "test_paths.hpp"
#include "vcan_support.hpp"

namespace anglegw::protocol {
namespace {

using test::Child;
using test::read_text;
using test::VcanTest;

Frame frame_of(std::string_view text) {
  auto parsed = parse_candump_frame(text);
  EXPECT_TRUE(parsed) << text;
  return parsed ? *parsed : Frame{};
}

std::vector<Frame> sample_frames() {
  return {frame_of("123#DEADBEEF"),         frame_of("1ABCDEF0#0011223344556677"),
          frame_of("7FF#"),                 frame_of("100#R3"),
          frame_of("042##1" + std::string(128, 'A')), frame_of("12345678##2" "0102030405060708090A0B0C"),
          frame_of("000##0")};
}

void expect_same(const Frame& a, const Frame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.extended, b.extended);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.length, b.length);
  if (!a.is_rtr()) {
    EXPECT_TRUE(std::equal(a.data.begin(), a.data.begin() + a.length, b.data.begin()));
  }
}

std::vector<LogRecord> records_of(Result<LogReader, Error> reader) {
  std::vector<LogRecord> records;
  if (!reader) {
    ADD_FAILURE() << reader.error().message;
    return records;
  }
  LogRecord record;
  for (;;) {
    auto next = reader->next(record);
    if (!next) {
      ADD_FAILURE() << next.error().message;
      break;
    }
    if (!*next) break;
    records.push_back(record);
  }
  return records;
}

std::vector<LogRecord> parse_log(const std::string& text, const std::string& name) {
  return records_of(LogReader::from_bytes(text, name));
}

bool contains(const std::filesystem::path& path, const std::string& needle) {
  return read_text(path).find(needle) != std::string::npos;
}

// A child that reads vcan0 is ready once it shows a probe frame; send probes until it does.
bool probe_until_seen(Transport& tx, const std::filesystem::path& out, const std::string& needle) {
  Frame probe = frame_of("7EF#");
  return test::wait_until(
      [&] {
        (void)tx.send(probe);
        std::this_thread::sleep_for(std::chrono::milliseconds(40));
        return contains(out, needle);
      },
      std::chrono::milliseconds(10000));
}

class InteropVcan : public VcanTest {};

TEST_F(InteropVcan, FramesWeSendAppearInCandump) {
  const auto dir = test::scratch_dir("candump");
  Child candump({"candump", "-L", "vcan0"}, dir / "out.log", dir / "err.txt");
  ASSERT_TRUE(candump.started());
  TransportOptions options;
  options.interface = "vcan0";
  options.receive_nothing = true;
  Transport tx = open_or_fail(options);
  ASSERT_TRUE(probe_until_seen(tx, dir / "out.log", "7EF#")) << "candump never printed: " << read_text(dir / "err.txt");
  const auto frames = sample_frames();
  ASSERT_EQ(tx.send_batch(frames).value_or(0), frames.size());
  ASSERT_EQ(tx.send(frame_of("7EE#EE")).value_or(0), 1u);
  ASSERT_TRUE(test::wait_until([&] { return contains(dir / "out.log", "7EE#EE"); }, std::chrono::milliseconds(5000)));
  candump.terminate();
  std::vector<LogRecord> records;
  for (const LogRecord& r : parse_log(read_text(dir / "out.log"), "candump output"))
    if (r.frame.id != 0x7EF && r.frame.id != 0x7EE) records.push_back(r);
  ASSERT_EQ(records.size(), frames.size()) << read_text(dir / "out.log");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(records[i].interface_name(), "vcan0");
    EXPECT_NE(records[i].frame.timestamp_ns, 0);
    expect_same(frames[i], records[i].frame);
  }
  std::filesystem::remove_all(dir);
}

TEST_F(InteropVcan, LogsWeWritePlayWithCanplayer) {
  const auto dir = test::scratch_dir("canplayer");
  const auto path = dir / "ours.log";
  const auto frames = sample_frames();
  {
    auto writer = LogWriter::open(path.string());
    ASSERT_TRUE(writer) << writer.error().message;
    std::int64_t t = 1'700'000'000'000'000'000;
    for (Frame f : frames) {
      f.timestamp_ns = t;
      t += 1'000'000;  // 1 ms apart
      ASSERT_TRUE(writer->write(f, "vcan0"));
    }
    ASSERT_TRUE(writer->close());
  }
  TransportOptions options;
  options.interface = "vcan0";
  Transport rx = open_or_fail(options);
  Child player({"canplayer", "-I", path.string()}, dir / "out.txt", dir / "err.txt");
  ASSERT_EQ(player.wait(), 0) << read_text(dir / "err.txt");
  const auto got = receive_n(rx, frames.size(), 3000);
  ASSERT_EQ(got.size(), frames.size()) << "canplayer did not replay every line of:\n" << read_text(path);
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same(frames[i], got[i]);
  std::filesystem::remove_all(dir);
}

TEST_F(InteropVcan, LogsCandumpWritesParse) {
  const auto dir = test::scratch_dir("candump-l");
  const auto frames = sample_frames();
  constexpr int kCangenFrames = 200;
  // candump -l buffers its log file until it exits: -n makes it exit after exactly our frames.
  const std::string count = std::to_string(frames.size() + kCangenFrames);
  Child candump({"candump", "-l", "-n", count, "vcan0"}, dir / "out.txt", dir / "err.txt", dir);
  TransportOptions options;
  options.interface = "vcan0";
  options.receive_nothing = true;
  Transport tx = open_or_fail(options);
  // candump binds its socket before it creates candump-<date>.log, so the file means it listens.
  auto log_file = [&]() -> std::filesystem::path {
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      if (entry.path().extension() == ".log") return entry.path();
    return {};
  };
  ASSERT_TRUE(test::wait_until([&] { return !log_file().empty(); }, std::chrono::milliseconds(10000)))
      << "candump -l created no log file: " << read_text(dir / "err.txt");
  ASSERT_EQ(tx.send_batch(frames).value_or(0), frames.size());
  // And a mix of every kind from cangen (extended, FD, BRS, ESI, RTR).
  Child cangen({"cangen", "vcan0", "-m", "-n", std::to_string(kCangenFrames), "-g", "0", "-p", "10"},
               dir / "cangen.txt", dir / "cangen.err");
  ASSERT_EQ(cangen.wait(), 0) << read_text(dir / "cangen.err");
  ASSERT_EQ(candump.wait(), 0) << read_text(dir / "err.txt");
  const auto file = log_file();
  const auto records = records_of(LogReader::open(file.string()));
  ASSERT_EQ(records.size(), frames.size() + kCangenFrames);
  for (std::size_t i = 0; i < frames.size(); ++i) expect_same(frames[i], records[i].frame);
  std::size_t fd = 0, ext = 0, rtr = 0;
  std::int64_t previous = 0;
  for (const LogRecord& r : records) {
    EXPECT_EQ(r.interface_name(), "vcan0");
    EXPECT_GE(r.frame.timestamp_ns, previous);
    previous = r.frame.timestamp_ns;
    fd += r.frame.is_fd() ? 1 : 0;
    ext += r.frame.extended ? 1 : 0;
    rtr += r.frame.is_rtr() ? 1 : 0;
  }
  EXPECT_GT(fd, 3u);
  EXPECT_GT(ext, 2u);
  EXPECT_GT(rtr, 1u);
  // Our writer reproduces candump's lines byte for byte (6-digit fractions, 10-digit seconds).
  const std::string text = read_text(file);
  std::size_t line_start = 0, compared = 0;
  while (line_start < text.size()) {
    const std::size_t end = text.find('\n', line_start);
    const std::string line = text.substr(line_start, end - line_start);
    line_start = end == std::string::npos ? text.size() : end + 1;
    auto parsed = parse_candump_line(line);
    ASSERT_TRUE(parsed) << line;
    // candump 2020.11 omits RTR lengths, which we write.
    if (parsed->frame.is_rtr()) continue;
    std::array<char, kMaxCandumpLineLength> out{};
    const std::size_t n = format_candump_line(*parsed, out);
    std::string ours(out.data(), n);
    std::string theirs = line;
    if (parsed->frame.is_fd()) {
      // Kernels since 6.0 set CANFD_FDF (0x4) in received FD frames and candump prints the flags
      // nibble as is (##4/##5); we write it without FDF (##0/##1) for older canplayers.
      const std::size_t at = theirs.find("##") + 2;
      const int nibble = std::stoi(theirs.substr(at, 1), nullptr, 16) & ~0x4;
      theirs[at] = "0123456789ABCDEF"[nibble];
    }
    EXPECT_EQ(ours, theirs);
    ++compared;
  }
  EXPECT_GT(compared, 100u);
  std::filesystem::remove_all(dir);
}

TEST_F(InteropVcan, MonitorPrintsWhatCangenSends) {
  const auto dir = test::scratch_dir("monitor");
  Child monitor({test::cli_path().string(), "monitor", "--iface", "vcan0"}, dir / "out.log", dir / "err.txt");
  TransportOptions options;
  options.interface = "vcan0";
  options.receive_nothing = true;
  Transport tx = open_or_fail(options);
  ASSERT_TRUE(probe_until_seen(tx, dir / "out.log", "7EF#")) << "monitor printed nothing: " << read_text(dir / "err.txt");
  Child cangen({"cangen", "vcan0", "-I", "123", "-L", "4", "-D", "i", "-n", "50", "-g", "0", "-p", "10"},
               dir / "cangen.txt", dir / "cangen.err");
  ASSERT_EQ(cangen.wait(), 0) << read_text(dir / "cangen.err");
  ASSERT_EQ(tx.send(frame_of("7EE#EE")).value_or(0), 1u);
  ASSERT_TRUE(test::wait_until([&] { return contains(dir / "out.log", "7EE#EE"); }, std::chrono::milliseconds(5000)));
  EXPECT_EQ(monitor.terminate(), 0) << read_text(dir / "err.txt");
  std::size_t from_cangen = 0;
  for (const LogRecord& r : parse_log(read_text(dir / "out.log"), "monitor output")) {
    if (r.frame.id != 0x123) continue;
    EXPECT_EQ(r.frame.length, 4);
    EXPECT_EQ(r.frame.data[0], static_cast<std::uint8_t>(from_cangen));  // cangen -D i increments
    ++from_cangen;
  }
  EXPECT_EQ(from_cangen, 50u);
  EXPECT_NE(read_text(dir / "err.txt").find("frames received"), std::string::npos);

  // --count and --json.
  Child json({test::cli_path().string(), "monitor", "--iface", "vcan0", "--count", "3", "--json"}, dir / "json.txt",
             dir / "json.err");
  ASSERT_TRUE(probe_until_seen(tx, dir / "json.txt", "\"id\":2031"));
  const std::vector<Frame> three(3, frame_of("7EF#"));
  ASSERT_EQ(tx.send_batch(three).value_or(0), 3u);  // at most 2 probes were printed: these end it
  EXPECT_EQ(json.wait(), 0) << read_text(dir / "json.err");
  const std::string text = read_text(dir / "json.txt");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3) << text;
  EXPECT_NE(text.find("\"extended\":false"), std::string::npos);

  Child missing({test::cli_path().string(), "monitor", "--iface", "vcan9"}, dir / "m.txt", dir / "m.err");
  EXPECT_EQ(missing.wait(), 3);
  EXPECT_NE(read_text(dir / "m.err").find("anglegw: monitor: vcan9"), std::string::npos) << read_text(dir / "m.err");
  std::filesystem::remove_all(dir);
}

std::vector<LogRecord> read_log_file(const std::filesystem::path& path, const std::string& map) {
  LogReadOptions options;
  options.channels = ChannelMap::parse(map).value();
  return records_of(LogReader::open(path.string(), options));
}

TEST_F(InteropVcan, MonitorWritesWhatItReceivesIntoAscAndBlfLogs) {
  const auto dir = test::scratch_dir("monitor-output");
  TransportOptions options;
  options.interface = "vcan0";
  options.receive_nothing = true;
  Transport tx = open_or_fail(options);
  const auto frames = sample_frames();  // classic, extended, remote, FD with BRS/ESI, empty FD

  // ASC: flushed as frames arrive, so the probes show when the monitor listens.
  {
    Child monitor({test::cli_path().string(), "monitor", "--iface", "vcan0", "--output", (dir / "m.asc").string(),
                   "--channel-map", "1=vcan0"},
                  dir / "asc.out", dir / "asc.err");
    ASSERT_TRUE(probe_until_seen(tx, dir / "m.asc", " 7EF ")) << "monitor wrote nothing: " << read_text(dir / "asc.err");
    ASSERT_EQ(tx.send_batch(frames).value_or(0), frames.size());
    ASSERT_EQ(tx.send(frame_of("7EE#EE")).value_or(0), 1u);
    ASSERT_TRUE(test::wait_until([&] { return contains(dir / "m.asc", " 7EE "); }, std::chrono::milliseconds(5000)));
    EXPECT_EQ(monitor.terminate(), 0) << read_text(dir / "asc.err");
    std::vector<LogRecord> got;
    for (const LogRecord& r : read_log_file(dir / "m.asc", "1=vcan0"))
      if (r.frame.id != 0x7EF && r.frame.id != 0x7EE) got.push_back(r);
    ASSERT_EQ(got.size(), frames.size());
    for (std::size_t i = 0; i < frames.size(); ++i) {
      expect_same(frames[i], got[i].frame);
      EXPECT_EQ(got[i].interface_name(), "vcan0");
    }
    EXPECT_NE(read_text(dir / "m.asc").find("End TriggerBlock"), std::string::npos) << "closed on SIGTERM";
  }

  // BLF: containers are written when full, so the monitor stops itself after --count frames while
  // the frames go round; the log then holds a run of them in order.
  constexpr std::size_t kCount = 500;
  Child monitor({test::cli_path().string(), "monitor", "--iface", "vcan0", "--output", (dir / "m.blf").string(),
                 "--count", std::to_string(kCount), "--channel-map", "1=vcan0"},
                dir / "blf.out", dir / "blf.err");
  std::size_t sent = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (monitor.running() && std::chrono::steady_clock::now() < deadline) {
    (void)tx.send(frames[sent % frames.size()]);
    ++sent;
    if (sent % frames.size() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(monitor.wait(), 0) << read_text(dir / "blf.err");
  const auto got = read_log_file(dir / "m.blf", "1=vcan0");
  ASSERT_EQ(got.size(), kCount);
  std::size_t phase = frames.size();
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (got[0].frame.id == frames[k].id && got[0].frame.flags == frames[k].flags) phase = k;
  ASSERT_LT(phase, frames.size()) << "the first record is none of the frames sent";
  std::int64_t last = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    expect_same(frames[(phase + i) % frames.size()], got[i].frame);
    EXPECT_EQ(got[i].interface_name(), "vcan0");
    EXPECT_GE(got[i].frame.timestamp_ns, last) << "kernel receive times, in order";
    last = got[i].frame.timestamp_ns;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace anglegw::protocol
