// Samples clipped at the ADC rails (the int16 range of X_RAW/Y_RAW) with SENSOR_STATUS OK, from an
// independent generator sent as real frames: counted as saturated and never used, by calibrate and
// report; the radius band alone misses them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "anglegw/calib/crb.hpp"
#include "anglegw/eol/calibrate.hpp"
#include "anglegw/eol/report.hpp"
#include "bench_frames.hpp"
#include "test_files.hpp"

namespace anglegw::eol {
namespace {

namespace bench = anglegw::test::bench;
using test_bench::bound_deg;
using test_bench::error_of;
using test_bench::sigma_eff;
using test_bench::truth_angles;

// x peaks at 32850 counts: 2.3 % of a turn beyond the int16 rail.
bench::Sensor clipping_sensor() {
  bench::Sensor s;
  s.ax = 32700.0;
  s.ay = 32000.0;
  s.ox = 150.0;
  s.oy = -90.0;
  return s;
}

std::size_t clipped(const bench::Log& log) {
  std::size_t n = 0;
  for (const auto& s : log.samples) n += s.clipped ? 1 : 0;
  return n;
}

// At or near the int16 rails: within 0.1 % of the range (65.5 counts), as documented.
std::size_t near_rails(const bench::Log& log) {
  const double margin = 0.001 * 65535.0;
  const auto near = [&](double v) { return v <= -32768.0 + margin || v >= 32767.0 - margin; };
  std::size_t n = 0;
  for (const auto& s : log.samples) n += near(s.x) || near(s.y) ? 1 : 0;
  return n;
}

// Seen: nllsq 0.053°, ellipse 0.136°, minmax 0.53° calibration error with 2.3 % of the samples at
// the rail (flagging them: 0.0012°).
TEST(EolSaturation, SamplesAtTheRailsAreCountedAndNotUsed) {
  const bench::Sensor truth = clipping_sensor();
  bench::Adc adc;
  const std::uint64_t seed = 19000;
  std::printf("[rails] seed %llu\n", static_cast<unsigned long long>(seed));
  const bench::Log continuous = bench::continuous_arc(truth, 0.0, 400.0, 36.0, adc, seed);
  const std::size_t at_rail = clipped(continuous);
  std::printf("[rails] %zu of %zu samples clipped (%.1f %%)\n", at_rail, continuous.samples.size(),
              100.0 * static_cast<double>(at_rail) / static_cast<double>(continuous.samples.size()));
  ASSERT_GT(at_rail, continuous.samples.size() / 60);
  const std::size_t saturated = near_rails(continuous);
  const EolLog log = test_bench::collect(continuous);
  EXPECT_EQ(log.saturated, saturated);
  const auto eval = bench::arc(0.0, 360.0);
  const double sigma = sigma_eff(adc);
  for (CalibMethod m : {CalibMethod::kNllsq, CalibMethod::kEllipse}) {
    CalibrateOptions o;
    o.method = m;
    auto r = calibrate(log, o);
    ASSERT_TRUE(r) << r.error();
    const bool reference = needs_reference(m);
    const double e = error_of(r->primary().params, truth, eval, !reference).rms_deg;
    const double b = reference ? bound_deg(truth, truth_angles(continuous), sigma, eval)
                               : calib::crb_reference_free_rad(sigma, truth.amplitude(), r->primary().samples) *
                                     calib::kDegPerRad;
    std::printf("[rails] %s: error %.5f°, bound %.5f°, %zu samples used\n", to_string(m), e, b, r->primary().samples);
    EXPECT_LT(e, 3.0 * b) << to_string(m);
    EXPECT_LE(r->primary().samples + saturated, continuous.samples.size()) << to_string(m);
    EXPECT_EQ(r->rejected_saturated, saturated);
  }
  // minmax needs the peaks of both channels: with the x peak clipped it refuses.
  {
    CalibrateOptions o;
    o.method = CalibMethod::kMinMax;
    auto r = calibrate(log, o);
    ASSERT_FALSE(r) << "minmax accepted Ox " << r->primary().params.offset_x;
    EXPECT_NE(r.error().message.find("rail"), std::string::npos) << r.error();
  }
  // A stepping bench for dft.
  bench::Encoder enc;
  const bench::Log steps = bench::stepping(truth, bench::positions(72, 0.0, 5.0), 0.1, 0.05, 1, adc, enc, seed + 1);
  CalibrateOptions o;
  o.method = CalibMethod::kDft;
  const EolLog step_log = test_bench::collect(steps);
  auto d = calibrate(step_log, o);
  // 4 of the 72 positions are at the rail: the DFT says they are missing rather than fitting clipped values.
  ASSERT_FALSE(d);
  std::printf("[rails] dft: %s\n", d.error().message.c_str());
  EXPECT_NE(d.error().message.find("rail"), std::string::npos) << d.error();
  o.method = CalibMethod::kNllsq;
  auto n = calibrate(step_log, o);
  ASSERT_TRUE(n) << n.error();
  const double e = error_of(n->primary().params, truth, eval).rms_deg;
  EXPECT_LT(e, 3.0 * calib::crb_reference_rad(sigma, truth.amplitude(), n->primary().samples) * calib::kDegPerRad);

  // The CLI counts them (JSON and table) and the report shows them.
  test::TempDir dir;
  test_bench::write_candump(continuous, dir / "clipped.log");
  std::string out;
  ASSERT_EQ(test::run_cli("calibrate --json --log " + (dir / "clipped.log").string(), &out), 0) << out;
  const auto j = nlohmann::json::parse(out);
  ASSERT_TRUE(j.contains("rejected_saturated")) << out;
  EXPECT_EQ(j["rejected_saturated"].get<std::size_t>(), saturated);
  ASSERT_EQ(test::run_cli("calibrate --log " + (dir / "clipped.log").string(), &out), 0) << out;
  EXPECT_NE(out.find("saturated " + std::to_string(saturated)), std::string::npos) << out;
  // An ADC whose rails are narrower than the signal's range: --adc-range puts them at ±32000.
  ASSERT_EQ(test::run_cli("calibrate --json --adc-range -32000,32000 --log " + (dir / "clipped.log").string(), &out), 0)
      << out;
  EXPECT_GT(nlohmann::json::parse(out)["rejected_saturated"].get<std::size_t>(), 2 * saturated);
  EXPECT_EQ(test::run_cli("calibrate --adc-range 5,1 --log " + (dir / "clipped.log").string() + " 2> /dev/null"), 2);

  ReportInput input;
  input.log_name = "clipped.log";
  auto report = make_report(log, input);
  ASSERT_TRUE(report) << report.error();
  EXPECT_NE(report->html.find("at the ADC rails"), std::string::npos);
  EXPECT_NE(report->html.find(std::to_string(saturated)), std::string::npos);
}

}  // namespace
}  // namespace anglegw::eol
