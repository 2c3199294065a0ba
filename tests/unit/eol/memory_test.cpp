// Memory of `calibrate` and `report` on a big log: bounded bytes per sample kept. Seen: 956 MB for
// 4.3 M samples (about 220 B per sample), growing linearly, while `run --replay` of the same log
// used 8 MB. The peak resident set of the real command (fork, exec, wait4) on a log of 400 000
// samples, less the peak of the same command on a log of 2 000 samples, per sample.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "test_files.hpp"

namespace anglegw::eol {
namespace {

// Peak RSS (bytes) of `anglegw ARGS` run as a child process; -1 on failure.
long long peak_rss_bytes(const std::vector<std::string>& args) {
  std::vector<std::string> argv_s = {test::cli_path().string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::FILE* null = std::freopen("/dev/null", "w", stdout);
    (void)null;
    // ASan's quarantine would keep freed blocks resident: measure what the program holds.
    ::setenv("ASAN_OPTIONS", "quarantine_size_mb=0:detect_leaks=0", 1);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  struct rusage usage {};
  if (::wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return static_cast<long long>(usage.ru_maxrss) * 1024;
}

TEST(CalibrateMemory, PeakPerSampleIsBounded) {
  test::TempDir dir;
  const std::string big = (dir / "big.log").string(), small = (dir / "small.log").string();
  // A continuous bench at 1 kHz: 400 s = 400 000 SENSOR_RAW and 40 000 REF_ANGLE frames.
  ASSERT_EQ(test::run_cli("simulate --bench continuous --bench-speed 9 --duration 400 --noise 3 --seed 7 --output " + big +
                          " > /dev/null"),
            0);
  ASSERT_EQ(test::run_cli("simulate --bench continuous --bench-speed 200 --duration 2 --noise 3 --seed 7 --output " + small +
                          " > /dev/null"),
            0);
  constexpr double kSamples = 400'000.0;
  struct Command {
    const char* name;
    std::vector<std::string> big, small;
  };
  const std::vector<Command> commands = {
      {"calibrate nllsq", {"calibrate", "--log", big}, {"calibrate", "--log", small}},
      {"calibrate ellipse", {"calibrate", "--method", "ellipse", "--log", big}, {"calibrate", "--method", "ellipse", "--log", small}},
      {"report", {"report", "--log", big, "--output", (dir / "big.html").string()},
       {"report", "--log", small, "--output", (dir / "small.html").string()}},
  };
  for (const Command& c : commands) {
    const long long peak_big = peak_rss_bytes(c.big), peak_small = peak_rss_bytes(c.small);
    ASSERT_GT(peak_big, 0) << c.name;
    ASSERT_GT(peak_small, 0) << c.name;
    const double per_sample = static_cast<double>(peak_big - peak_small) / kSamples;
    std::printf("[memory] %-18s peak %.1f MB (small log %.1f MB): %.0f B per sample\n", c.name,
                static_cast<double>(peak_big) / 1e6, static_cast<double>(peak_small) / 1e6, per_sample);
    EXPECT_LT(per_sample, 96.0) << c.name;
  }
}

}  // namespace
}  // namespace anglegw::eol
