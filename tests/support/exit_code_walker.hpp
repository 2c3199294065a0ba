#pragma once
// Runs the exit-code cases (exit_code_cases.hpp) against the built CLI: the files they name are
// prepared once, with the CLI itself (a drive log, a stepping-bench log, a calibrated store) and by
// hand (malformed DBC, store, TOML and log; a folder where a store should be).

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <utility>

#include "exit_code_cases.hpp"
#include "test_files.hpp"
#include "test_paths.hpp"

namespace anglegw::test {

class ExitCodeFiles {
  static void write_key_file(const std::filesystem::path& path, mode_t mode) {
    write_text(path, "000102030405060708090a0b0c0d0e0f\n");
    ::chmod(path.c_str(), mode);
  }

 public:
  ExitCodeFiles() {
    const auto& d = dir_.path();
    if (run_cli("simulate --output " + (d / "drive.log").string() + " --duration 0.2 > /dev/null 2>&1") != 0) {
      problem_ = "simulate of the drive log failed";
      return;
    }
    if (run_cli("simulate --bench stepping --positions 12 --dwell 0.2 --duration 3 --output " +
                (d / "bench.log").string() + " > /dev/null 2>&1") != 0) {
      problem_ = "simulate of the bench log failed";
      return;
    }
    if (run_cli("calibrate --log " + (d / "bench.log").string() + " --calib " + (d / "store.json").string() +
                " > /dev/null 2>&1") != 0) {
      problem_ = "calibrate of the bench log failed";
      return;
    }
    write_text(d / "bad.log", read_text(d / "drive.log") + "(1700000000.5) vcan0 0A0#ZZ\n");
    write_text(d / "bad-store.json", "{\n");
    write_text(d / "bad.toml", "[gateway\n");
    write_text(d / "bad.dbc", "VERSION \"\"\n\nBO_ 100 BROKEN: 8 Vector__XXX\n SG_ X : zero|8@1+ (1,0) [0|0] \"\" X\n");
    std::filesystem::create_directories(d / "store-dir");
    write_key_file(d / "command.key", 0600);
    write_key_file(d / "open.key", 0644);
  }

  [[nodiscard]] bool ready() const { return problem_.empty(); }
  [[nodiscard]] const std::string& problem() const { return problem_; }

  // The case's arguments with its files in place; `index` makes its output file its own.
  [[nodiscard]] std::string expand(std::string_view args, std::size_t index) const {
    const auto& d = dir_.path();
    const std::pair<std::string_view, std::string> names[] = {
        {"{log}", (d / "drive.log").string()},        {"{bad_log}", (d / "bad.log").string()},
        {"{bench}", (d / "bench.log").string()},      {"{store}", (d / "store.json").string()},
        {"{bad_store}", (d / "bad-store.json").string()}, {"{dbc}", (source_dir() / "dbc" / "anglegw.dbc").string()},
        {"{bad_dbc}", (d / "bad.dbc").string()},      {"{bad_toml}", (d / "bad.toml").string()},
        {"{missing}", (d / "missing.file").string()}, {"{no_dir}", (d / "no-such-dir").string()},
        {"{store_dir}", (d / "store-dir").string()},  {"{out}", (d / ("out-" + std::to_string(index))).string()},
        {"{key}", (d / "command.key").string()},      {"{open_key}", (d / "open.key").string()},
        {"{cli}", cli_path().string()},
    };
    std::string text(args);
    for (const auto& [name, value] : names) {
      for (auto at = text.find(name); at != std::string::npos; at = text.find(name, at + value.size())) {
        text.replace(at, name.size(), value);
      }
    }
    return text;
  }
  [[nodiscard]] std::filesystem::path stderr_path(std::size_t index) const {
    return dir_.path() / ("stderr-" + std::to_string(index));
  }

 private:
  TempDir dir_;
  std::string problem_;
};

// "run_3_a_DBC_that_is_not_there": a gtest-safe name.
inline std::string case_name(std::size_t index) {
  const ExitCodeCase& c = exit_code_cases()[index];
  std::string name = std::string(c.command) + "_" + std::to_string(c.code) + "_" + std::string(c.why);
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name + "_" + std::to_string(index);
}

// Runs the case; its exit code must be the README's, and a failure must say why on stderr.
inline void expect_exit_code(const ExitCodeCase& c, const ExitCodeFiles& files, std::size_t index,
                             const std::string& prefix = "") {
  const std::string args = files.expand(c.args, index);
  const auto err = files.stderr_path(index);
  const int code = shell(prefix + cli_path().string() + " " + args + " > /dev/null 2> " + err.string());
  EXPECT_EQ(code, c.code) << "anglegw " << args << " (" << c.why << ")\nstderr:\n" << read_text(err);
  if (c.code != 0 && code == c.code) {
    EXPECT_NE(read_text(err).find("anglegw"), std::string::npos) << "anglegw " << args << ": no message on stderr";
  }
}

}  // namespace anglegw::test
