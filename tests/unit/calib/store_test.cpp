#include <anglegw/calib/store.hpp>
#include <anglegw/calib/store_lock.hpp>

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace anglegw::calib {
namespace {

namespace fs = std::filesystem;

SensorCalibration sample_calibration(std::int64_t turns = 3) {
  SensorCalibration c;
  c.sensor_id = "steering-1";
  EolRecord cold;
  cold.method = "dft";
  cold.temperature_c = -20.0;
  cold.date = "2026-12-13T21:00:00Z";
  cold.sample_count = 360;
  cold.residual_rms_deg = 0.0123;
  cold.residual_peak_deg = 0.04;
  cold.params.offset_x = 0.0312;
  cold.params.offset_y = -0.1 / 3.0;
  cold.params.amplitude_x = 1.0512;
  cold.params.amplitude_y = 0.9488;
  cold.params.phase_x_deg = 1.25;
  cold.params.phase_y_deg = 4.75;
  cold.params.harmonics[3] = {0.02, -0.001, 0.0, 0.019};
  EolRecord hot = cold;
  hot.method = "nllsq";
  hot.temperature_c = 85.0;
  hot.params.amplitude_x = 0.98;
  hot.params.clear_harmonics();
  c.eol = {cold, hot};
  c.online.valid = true;
  c.online.temperature_c = 41.5;
  c.online.d_offset_x = 0.001;
  c.online.d_phase_shift_deg = -0.02;
  c.online.quality = 0.93;
  c.online.updates = 17;
  c.zero_offset_deg = -3.5;
  c.turn_count = turns;
  c.angle_deg = 123.456;
  c.radius_band = {0.5, 1.5};
  return c;
}

struct TempDir {
  TempDir() {
    char tmpl[] = "/tmp/calib_store_XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path path;
};

bool any_temporary_of(const fs::path& file) {
  const std::string prefix = temporary_prefix(file).filename().string();
  for (const auto& entry : fs::directory_iterator(file.parent_path()))
    if (entry.path().filename().string().rfind(prefix, 0) == 0) return true;
  return false;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

TEST(calib_store, RoundTripIsExact) {
  const SensorCalibration c = sample_calibration();
  auto back = parse_calibration(serialize_calibration(c));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->sensor_id, c.sensor_id);
  ASSERT_EQ(back->eol.size(), 2u);
  EXPECT_EQ(back->eol[0].params.offset_y, c.eol[0].params.offset_y);  // bit exact
  EXPECT_EQ(back->eol[0].params.harmonics[3].y_sin, 0.019);
  EXPECT_EQ(back->eol[1].params.highest_harmonic(), 1);
  EXPECT_EQ(back->eol[1].method, "nllsq");
  EXPECT_EQ(back->online.updates, 17u);
  EXPECT_EQ(back->online.d_phase_shift_deg, -0.02);
  EXPECT_EQ(back->turn_count, 3);
  EXPECT_EQ(back->angle_deg, 123.456);
  EXPECT_EQ(back->radius_band.max, 1.5);
  EXPECT_EQ(serialize_calibration(*back), serialize_calibration(c));
  const CalibrationSet set = back->to_set();
  EXPECT_EQ(set.points.size(), 2u);
  EXPECT_EQ(set.zero_offset_deg, -3.5);
}

TEST(calib_store, LoadValidatesSchemaRangesAndChecksum) {
  const std::string good = serialize_calibration(sample_calibration());
  // Change one digit of a value: still JSON, checksum no longer matches.
  std::string tampered = good;
  const auto pos = tampered.find("123.456");
  ASSERT_NE(pos, std::string::npos);
  tampered[pos] = '9';
  auto r = parse_calibration(tampered);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().status, CalibStatus::kCorrupt);
  EXPECT_NE(r.error().message.find("checksum"), std::string::npos) << r.error().message;
  EXPECT_EQ(parse_calibration(good.substr(0, good.size() / 2)).error().status, CalibStatus::kCorrupt);
  EXPECT_EQ(parse_calibration("[]").error().status, CalibStatus::kCorrupt);
  // Out of range values with a valid checksum.
  SensorCalibration bad = sample_calibration();
  bad.eol[0].params.amplitude_x = -1.0;
  auto rb = parse_calibration(serialize_calibration(bad));
  ASSERT_FALSE(rb);
  EXPECT_NE(rb.error().message.find("amplitude_x"), std::string::npos) << rb.error().message;
  bad = sample_calibration();
  bad.eol[0].temperature_c = 500.0;
  EXPECT_FALSE(parse_calibration(serialize_calibration(bad)));
  // A version this build does not know.
  std::string v3 = good;
  v3.replace(v3.find("\"version\": 2"), 12, "\"version\": 3");
  auto rv = parse_calibration(v3);
  ASSERT_FALSE(rv);
  EXPECT_NE(rv.error().message.find("version"), std::string::npos);
}

TEST(calib_store, SaveKeepsLastGoodCopyAndLoadFallsBack) {
  TempDir dir;
  const fs::path file = dir.path / "steering-1.json";
  EXPECT_EQ(load_calibration(file).error().status, CalibStatus::kNotFound);
  ASSERT_TRUE(save_calibration(file, sample_calibration(1)));
  EXPECT_FALSE(fs::exists(backup_path(file)));
  ASSERT_TRUE(save_calibration(file, sample_calibration(2)));
  ASSERT_TRUE(fs::exists(backup_path(file)));
  EXPECT_FALSE(any_temporary_of(file));
  auto l = load_calibration(file);
  ASSERT_TRUE(l);
  EXPECT_EQ(l->calibration.turn_count, 2);
  EXPECT_FALSE(l->from_backup);
  EXPECT_TRUE(l->warnings.empty());
  // Corrupt the main file: the backup (turns = 1) is used, with a warning.
  std::string text = slurp(file);
  text[text.size() / 2] = '#';
  spit(file, text);
  l = load_calibration(file);
  ASSERT_TRUE(l);
  EXPECT_TRUE(l->from_backup);
  EXPECT_EQ(l->calibration.turn_count, 1);
  ASSERT_EQ(l->warnings.size(), 1u);
  EXPECT_NE(l->warnings[0].find(".bak"), std::string::npos) << l->warnings[0];
  // Saving over a corrupt main file keeps the good backup.
  ASSERT_TRUE(save_calibration(file, sample_calibration(3)));
  EXPECT_EQ(load_calibration(backup_path(file).string().substr(0, backup_path(file).string().size()))->calibration.turn_count, 1);
  // Missing main file: backup.
  fs::remove(file);
  l = load_calibration(file);
  ASSERT_TRUE(l);
  EXPECT_TRUE(l->from_backup);
  // Both bad.
  spit(backup_path(file), "garbage");
  auto both = load_calibration(file);
  ASSERT_FALSE(both);
  EXPECT_EQ(both.error().status, CalibStatus::kCorrupt);
  // Unwritable location.
  EXPECT_EQ(save_calibration(dir.path / "no" / "such" / "dir.json", sample_calibration()).error().status,
            CalibStatus::kIoError);
}

// A writer killed (SIGKILL) after writing and syncing the temporary file, before the rename: the old
// file is intact byte for byte and loads.
TEST(calib_store, WriterKilledBetweenWriteAndRenameLeavesOldFileIntact) {
  TempDir dir;
  const fs::path file = dir.path / "s.json";
  ASSERT_TRUE(save_calibration(file, sample_calibration(10)));
  const std::string before = slurp(file);
  int pipefd[2];
  ASSERT_EQ(pipe(pipefd), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(pipefd[0]);
    StoreHooks hooks;
    hooks.on_stage = [&](std::string_view stage) {
      if (stage == "tmp_written") {
        const char c = 'w';
        (void)!write(pipefd[1], &c, 1);
        for (;;) pause();  // killed here
      }
    };
    (void)save_calibration(file, sample_calibration(11), hooks);
    _exit(0);
  }
  close(pipefd[1]);
  char c = 0;
  ASSERT_EQ(read(pipefd[0], &c, 1), 1);
  close(pipefd[0]);
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_TRUE(any_temporary_of(file));  // the new content was written, never renamed
  EXPECT_EQ(slurp(file), before);
  auto l = load_calibration(file);
  ASSERT_TRUE(l) << l.error().message;
  EXPECT_EQ(l->calibration.turn_count, 10);
  EXPECT_FALSE(l->from_backup);
  // The next save works over the stale temporary file.
  ASSERT_TRUE(save_calibration(file, sample_calibration(12)));
  EXPECT_EQ(load_calibration(file)->calibration.turn_count, 12);
}

// Kill a writer that saves in a loop at random points: every time, the file loads (old or new).
TEST(calib_store, WriterKilledAtRandomPointsNeverLosesTheFile) {
  TempDir dir;
  const fs::path file = dir.path / "loop.json";
  ASSERT_TRUE(save_calibration(file, sample_calibration(0)));
  const unsigned seed = 20261213;
  std::printf("[calib test] seed %u\n", seed);
  std::mt19937 rng(seed);
  std::int64_t last = 0;
  for (int round = 0; round < 25; ++round) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      for (std::int64_t i = last + 1;; ++i) (void)save_calibration(file, sample_calibration(i));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200 + rng() % 5000));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    auto l = load_calibration(file);
    ASSERT_TRUE(l) << "round " << round << ": " << l.error().message;
    EXPECT_FALSE(l->from_backup) << "the main file is never missing or partial";
    EXPECT_GE(l->calibration.turn_count, last);
    last = l->calibration.turn_count;
  }
  std::printf("[calib test] %lld saves survived 25 kills\n", static_cast<long long>(last));
}

TEST(Store, SensorTwoStoreLivesBesideSensorOne) {
  EXPECT_EQ(store_path_for("/var/lib/anglegw/calib.json", 1), "/var/lib/anglegw/calib.json");
  EXPECT_EQ(store_path_for("/var/lib/anglegw/calib.json", 2), "/var/lib/anglegw/calib.sensor2.json");
  EXPECT_EQ(store_path_for("calib", 2), "calib.sensor2");
}

}  // namespace
// ------------------------------------------------------------------ one store, one writer (issue 13, item 5)

TEST(calib_store, LockRefusesASecondHolderNamingItsPid) {
  TempDir dir;
  const fs::path file = dir.path / "s.json";
  auto first = StoreLock::acquire(file);
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_EQ(slurp(lock_path(file)), std::to_string(getpid()) + "\n");
  auto second = StoreLock::acquire(file);  // another open file description: flock refuses it
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().status, CalibStatus::kIoError);
  EXPECT_NE(second.error().message.find("in use by process " + std::to_string(getpid())), std::string::npos)
      << second.error().message;
  EXPECT_FALSE(fs::exists(file)) << "the lock is beside the store, never the store itself";
  { StoreLock released = std::move(first.value()); }
  EXPECT_TRUE(StoreLock::acquire(file)) << "free again once the holder is gone";
}

// Two processes saving the same store at once (what two gateways, or calibrate beside a gateway,
// did): with one fixed temporary name saves failed or renamed each other's half-written files.
TEST(calib_store, ConcurrentSavesNeverShareATemporaryFile) {
  TempDir dir;
  const fs::path file = dir.path / "s.json";
  ASSERT_TRUE(save_calibration(file, sample_calibration(1)));
  constexpr int kSaves = 150;
  pid_t pids[2];
  for (int w = 0; w < 2; ++w) {
    pids[w] = fork();
    ASSERT_GE(pids[w], 0);
    if (pids[w] == 0) {
      int failed = 0;
      for (int i = 0; i < kSaves; ++i) {
        auto saved = save_calibration(file, sample_calibration(100 * (w + 1) + i));
        if (!saved) std::fprintf(stderr, "writer %d, save %d: %s\n", w, i, saved.error().message.c_str());
        failed += saved ? 0 : 1;
      }
      _exit(failed > 255 ? 255 : failed);
    }
  }
  for (pid_t pid : pids) {
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "saves that failed in one writer";
  }
  auto loaded = load_calibration(file);
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_FALSE(loaded->from_backup);
  EXPECT_FALSE(any_temporary_of(file)) << "every temporary file was renamed";
}

// ------------------------------------------------------- stores that are not files (issue 14)

// A directory, a FIFO and /dev/zero as the store are refused at once, naming the path; before,
// the FIFO blocked the start and /dev/zero was read until memory ran out.
TEST(calib_store, PathsThatAreNotRegularFilesAreRefusedAtOnce) {
  TempDir dir;
  const fs::path directory = dir.path / "a-directory.json";
  fs::create_directory(directory);
  const fs::path fifo = dir.path / "a-fifo.json";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  for (const fs::path& path : {directory, fifo, fs::path("/dev/zero")}) {
    SCOPED_TRACE(path.string());
    auto loaded = load_calibration(path);
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.error().status, CalibStatus::kIoError);
    EXPECT_NE(loaded.error().message.find(path.string() + ": refused: is a"), std::string::npos) << loaded.error().message;
    EXPECT_NE(loaded.error().message.find("not a regular file"), std::string::npos) << loaded.error().message;
  }
}

}  // namespace anglegw::calib
