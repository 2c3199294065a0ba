// anglegw calibrate --iface: a live capture of the simulated stepping bench on vcan0 is calibrated
// and written to the store. Fails (never skips) without vcan.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "anglegw/calib/store.hpp"
#include "test_paths.hpp"
#include "vcan_support.hpp"

namespace {

namespace fs = std::filesystem;
using anglegw::test::Child;

class CalibrateVcanTest : public anglegw::test::VcanTest {};

TEST_F(CalibrateVcanTest, LiveSteppingBenchIsCalibratedIntoTheStore) {
  const fs::path dir = anglegw::test::scratch_dir("calibrate");
  const fs::path out = dir / "calibrate.json", err = dir / "calibrate.err", store = dir / "calib.json";
  const std::string cli = anglegw::test::cli_path().string();
  // One turn: 36 positions × (0.3 s dwell + 0.05 s move) = 12.6 s; 200 SENSOR_RAW/s, REF_ANGLE every 10 ms.
  Child calibrate({cli, "calibrate", "--method", "nllsq", "--iface", "vcan0", "--duration", "17", "--calib",
                   store.string(), "--json"},
                  out, err);
  ASSERT_TRUE(calibrate.started());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // let it bind (UML is slow)
  const int sim = anglegw::test::shell(cli + " simulate --iface vcan0 --bench stepping --rate 200 --duration 13 "
                                             "--positions 36 --dwell 0.3 --move 0.05 --seed 5 --noise 2 > " +
                                       (dir / "simulate.out").string() + " 2>&1");
  ASSERT_EQ(sim, 0) << anglegw::test::read_text(dir / "simulate.out");
  ASSERT_EQ(calibrate.wait(std::chrono::milliseconds(30000)), 0) << anglegw::test::read_text(err);
  const std::string text = anglegw::test::read_text(out);
  const auto j = nlohmann::json::parse(text, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << text;
  std::printf("%s\n", text.c_str());
  EXPECT_EQ(j["method"], "nllsq");
  EXPECT_EQ(j["bench"], "stepping");
  EXPECT_GT(j["paired"].get<int>(), 1500);
  EXPECT_EQ(j["rejected_e2e"].get<int>(), 0);
  // The simulator's defaults: Ox 150, Oy −90, Ax 10000, Ay 9800, φx 0°, φy 1°, σ 2 counts. With about
  // 2000 samples the standard errors are 0.05 counts (offsets), 0.07 (amplitudes), 4e-4° (phases):
  // allow 10 of them (live timing).
  EXPECT_NEAR(j["offset_x"].get<double>(), 150.0, 0.5);
  EXPECT_NEAR(j["offset_y"].get<double>(), -90.0, 0.5);
  EXPECT_NEAR(j["amplitude_x"].get<double>(), 10000.0, 0.7);
  EXPECT_NEAR(j["amplitude_y"].get<double>(), 9800.0, 0.7);
  EXPECT_NEAR(j["phase_shift_deg"].get<double>(), 1.0, 0.005);
  EXPECT_NEAR(j["zero_deg"].get<double>(), 1.0, 0.005);
  auto loaded = anglegw::calib::load_calibration(store);
  ASSERT_TRUE(loaded) << loaded.error().message;
  ASSERT_EQ(loaded->calibration.eol.size(), 1u);
  EXPECT_EQ(loaded->calibration.eol[0].method, "nllsq");
  fs::remove_all(dir);
}

TEST_F(CalibrateVcanTest, MissingInterfaceIsAnIoError) {
  const int rc = anglegw::test::shell(anglegw::test::cli_path().string() +
                                      " calibrate --method ellipse --iface vcan9 --duration 1 2>/dev/null");
  EXPECT_EQ(rc, 3);
}

}  // namespace
