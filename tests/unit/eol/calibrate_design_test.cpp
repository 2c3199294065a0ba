// anglegw calibrate on benches the simulator does not make (an independent generator): partial arcs
// (harmonics significant for the arc actually seen, the error over that arc at the bound of the
// design), a few distinct angles (refused by every method that cannot determine the model), and the
// noise and bound reported on every bench shape (from what the model cannot explain).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "anglegw/calib/crb.hpp"
#include "anglegw/eol/calibrate.hpp"
#include "bench_frames.hpp"
#include "test_files.hpp"

namespace anglegw::eol {
namespace {

namespace bench = anglegw::test::bench;
using test_bench::bound_deg;
using test_bench::error_of;
using test_bench::log_of;
using test_bench::sigma_eff;
using test_bench::truth_angles;

Result<CalibrateResult, Error> run(const EolLog& log, CalibMethod method, int harmonics = -1) {
  CalibrateOptions o;
  o.method = method;
  o.harmonic_order = harmonics;
  return calibrate(log, o);
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

std::string all_warnings(const CalibrateResult& r) {
  std::string s = joined(r.warnings);
  for (const auto& set : r.sets) s += joined(set.warnings);
  return s;
}

// Seen: at 185–270° of a turn, nllsq's default K = 5 kept harmonics 2–5 fitted to noise (1.62° RMS
// outside the arc at 185°, 0.156° over a turn at 200°) and said nothing.
TEST(CalibrateCoverage, PartialArcsKeepOnlyHarmonicsSignificantOnTheArc) {
  const bench::Sensor truth;  // Ox 150, Oy −90, Ax 10000, Ay 9800, Δφ 1°, no harmonics
  bench::Adc adc;
  adc.sigma = 3.0;
  const double sigma = sigma_eff(adc);
  for (double span : {185.0, 200.0, 270.0}) {
    const std::uint64_t seed0 = 15000 + static_cast<std::uint64_t>(span);
    std::printf("[partial arc] span %.0f°, seeds %llu + k, k < 40\n", span, static_cast<unsigned long long>(seed0));
    std::mt19937_64 rng(seed0);
    std::uniform_real_distribution<double> start_of(0.0, 360.0);
    double e2 = 0.0, b2 = 0.0, worst_crb = 0.0;
    int told = 0;
    constexpr int kTrials = 40;
    for (int k = 0; k < kTrials; ++k) {
      const double start = start_of(rng);
      const bench::Log bl = bench::continuous_arc(truth, start, span, 100.0, adc, seed0 + static_cast<std::uint64_t>(k));
      auto r = run(log_of(bl), CalibMethod::kNllsq);
      ASSERT_TRUE(r) << r.error();
      const auto eval = bench::arc(start, span);
      const double e = error_of(r->primary().params, truth, eval).rms_deg;
      const double b = bound_deg(truth, truth_angles(bl), sigma, eval);
      e2 += e * e;
      b2 += b * b;
      worst_crb = std::max(worst_crb, std::fabs(r->primary().crb_rms_deg / b - 1.0));
      const std::string w = all_warnings(*r);
      if (w.find("harmonic") != std::string::npos && w.find("dropped") != std::string::npos) ++told;
      if (k == 0) std::printf("[partial arc] first trial: %s", w.c_str());
    }
    const double ratio = std::sqrt(e2 / b2);
    std::printf("[partial arc] span %.0f°: error over the arc %.2f× the bound of the design; reported CRB off by at "
                "most %.0f%%; %d of %d trials say which harmonics were dropped\n",
                span, ratio, 100.0 * worst_crb, told, kTrials);
    EXPECT_LT(ratio, 1.2) << span;
    EXPECT_LT(worst_crb, 0.2) << span;  // the bound printed is the one of this arc
    EXPECT_EQ(told, kTrials) << span;
  }
}

// The samples taken at rest on one of the positions.
bench::Log at_rest(bench::Log log) {
  std::erase_if(log.samples, [](const bench::Sample& s) { return s.moving; });
  return log;
}

// Seen: samples at 3 or 4 distinct angles gave `calibrate --method ellipse` exit 0 with Ox 428
// (truth 150) and a 3.9° RMS error.
TEST(CalibrateDesign, FewDistinctAnglesAreRefusedByEveryMethodThatCannotDetermineTheModel) {
  const bench::Sensor truth;
  bench::Adc adc;
  bench::Encoder enc;
  enc.on_departure = true;  // pairing is not what this test is about
  struct Case {
    std::vector<double> angles;
    bool reference_ok;  // nllsq and dft determine the 6 parameters (4 angles: one to spare per channel)
    bool free_ok;       // the conic needs 5 angles and one to check it
  };
  const std::vector<Case> cases = {{bench::positions(3, 0.0, 120.0), false, false},
                                   {bench::positions(4, 0.0, 90.0), true, false},
                                   {bench::positions(4, 17.0, 90.0), true, false},
                                   {bench::positions(5, 5.0, 72.0), true, false},
                                   {bench::positions(8, 0.0, 45.0), true, true}};
  std::uint64_t seed = 16000;
  for (const Case& c : cases) {
    std::printf("[distinct angles] %zu positions from %.0f°, seed %llu\n", c.angles.size(), c.angles[0],
                static_cast<unsigned long long>(seed));
    // Only the samples at rest: the ECU logged while the table stood (moves would fill the ellipse in).
    const bench::Log bl = at_rest(bench::stepping(truth, c.angles, 0.3, 0.1, 2, adc, enc, seed++));
    const EolLog log = log_of(bl);
    for (CalibMethod m : {CalibMethod::kNllsq, CalibMethod::kDft, CalibMethod::kEllipse, CalibMethod::kMinMax}) {
      const bool reference = needs_reference(m);
      const bool ok = m == CalibMethod::kMinMax ? false : (reference ? c.reference_ok : c.free_ok);
      auto r = run(log, m);
      SCOPED_TRACE(std::string(to_string(m)) + " on " + std::to_string(c.angles.size()) + " angles");
      if (!ok) {
        ASSERT_FALSE(r) << "accepted: Ox " << r->primary().params.offset_x << " Δφ "
                        << r->primary().params.phase_shift_deg();
        std::printf("  %s refused: %s\n", to_string(m), r.error().message.c_str());
        if (c.angles.size() < 8) {
          EXPECT_NE(r.error().message.find("distinct angles"), std::string::npos) << r.error();
        }
        continue;
      }
      ASSERT_TRUE(r) << r.error();
      // Accepted: then it is right (within 4× the bound of this design).
      const auto eval = bench::arc(0.0, 360.0);
      const double e = error_of(r->primary().params, truth, eval, !reference).rms_deg;
      const double b = reference ? bound_deg(truth, truth_angles(bl), sigma_eff(adc), eval)
                                 : calib::crb_reference_free_rad(sigma_eff(adc), truth.amplitude(), r->primary().samples) *
                                       calib::kDegPerRad;
      std::printf("  %s accepted: error %.5f°, bound %.5f°\n", to_string(m), e, b);
      EXPECT_LT(e, 4.0 * b);
    }
  }
  // The CLI says so and exits 1.
  test::TempDir dir;
  test_bench::write_candump(at_rest(bench::stepping(truth, bench::positions(4, 0.0, 90.0), 0.3, 0.1, 2, adc, enc, 16100)),
                            dir / "four.log");
  std::string out;
  const int code = test::run_cli("calibrate --method ellipse --log " + (dir / "four.log").string() + " 2>&1", &out);
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("distinct angles"), std::string::npos) << out;
}

// Seen: `calibrate --method dft` on 120 positions of 3 ms reported noise_sigma 122 for a true 3
// (second differences taken across the moves); 1.3–1.5× on continuous benches at >= 2.2° per sample.
TEST(CalibrateNoise, NoiseAndBoundComeFromWhatTheModelCannotExplainOnEveryBenchShape) {
  const bench::Sensor truth;
  bench::Adc adc;
  adc.sigma = 3.0;
  const double sigma = sigma_eff(adc);
  const double a = truth.amplitude();
  bench::Encoder sim_like;
  sim_like.on_departure = true;
  struct Shape {
    const char* name;
    bench::Log log;
    bool stepping;
  };
  std::vector<Shape> shapes;
  shapes.push_back({"stepping 120 x 3 ms", bench::stepping(truth, bench::positions(120, 0.0, 3.0), 0.003, 0.005, 1, adc,
                                                             sim_like, 17001), true});
  shapes.push_back({"stepping 36 x 250 ms", bench::stepping(truth, bench::positions(36, 0.0, 10.0), 0.25, 0.08, 1, adc,
                                                              sim_like, 17002), true});
  shapes.push_back({"stepping 36 x 30 ms, real encoder",
                    bench::stepping(truth, bench::positions(36, 0.0, 10.0), 0.03, 0.02, 2, adc, bench::Encoder{}, 17003),
                    true});
  shapes.push_back({"continuous 36°/s", bench::continuous_arc(truth, 0.0, 365.0, 36.0, adc, 17004), false});
  shapes.push_back({"continuous 2.5° per sample", bench::continuous_arc(truth, 0.0, 725.0, 2500.0, adc, 17005), false});
  for (const Shape& s : shapes) {
    const EolLog log = log_of(s.log);
    for (CalibMethod m : {CalibMethod::kNllsq, CalibMethod::kDft, CalibMethod::kEllipse, CalibMethod::kMinMax}) {
      if (m == CalibMethod::kDft && !s.stepping) continue;
      if (m == CalibMethod::kMinMax && s.stepping) continue;  // needs the ±2° windows at 45°: no grid has them
      auto r = run(log, m);
      SCOPED_TRACE(std::string(s.name) + " " + to_string(m));
      ASSERT_TRUE(r) << r.error();
      const CalibrationSetResult& set = r->primary();
      const double free_bound = calib::crb_reference_free_rad(sigma, a, set.samples) * calib::kDegPerRad;
      const double ref_bound = calib::crb_reference_rad(sigma, a, set.samples) * calib::kDegPerRad;
      const double bound = needs_reference(m) ? ref_bound : free_bound;
      std::printf("[noise] %-34s %-7s N %6zu  sigma %8.3f (truth %.3f)  CRB %.6f° (truth %.6f°)\n", s.name,
                  to_string(m), set.samples, set.noise_sigma, sigma, set.crb_rms_deg, bound);
      EXPECT_NEAR(set.noise_sigma / sigma, 1.0, 0.2);
      EXPECT_NEAR(set.crb_rms_deg / bound, 1.0, 0.2);
    }
  }
}

}  // namespace
}  // namespace anglegw::eol
