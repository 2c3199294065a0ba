// The design of a calibration: coverage, distinct angles, and the Cramér–Rao bound of the angles
// actually sampled — against the closed forms on a uniform turn and against an independent
// numerical Fisher computation (tests/support/independent_bench.hpp) on a partial arc; and the
// NLLSQ harmonic gate that uses it.
#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/design.hpp>
#include <anglegw/calib/ellipse.hpp>
#include <anglegw/calib/eol.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "calib_sim.hpp"
#include "bench_calib.hpp"
#include "independent_bench.hpp"

namespace anglegw::calib {
namespace {

namespace bench = anglegw::test::bench;
using test::make_params;
using test::Noise;

AngleHistogram uniform(double start_deg, double span_deg, int n) {
  AngleHistogram h;
  for (int i = 0; i < n; ++i) h.add(start_deg + span_deg * (i + 0.5) / n);
  return h;
}

TEST(calib_design, HistogramCoverageFullTurnAndDistinctAngles) {
  const AngleHistogram turn = uniform(0.0, 360.0, 3600);
  EXPECT_NEAR(turn.coverage_deg(), 360.0, 0.11);
  EXPECT_TRUE(turn.full_turn());
  EXPECT_EQ(turn.distinct_angles(), 360u);
  const AngleHistogram arc = uniform(300.0, 200.0, 2000);  // wraps through 0°
  EXPECT_NEAR(arc.coverage_deg(), 200.0, 0.2);
  EXPECT_FALSE(arc.full_turn());
  EXPECT_TRUE(arc.on_covered_arc(350.0));
  EXPECT_TRUE(arc.on_covered_arc(130.0));
  EXPECT_FALSE(arc.on_covered_arc(200.0));
  EXPECT_EQ(arc.distinct_angles(), 200u);  // samples over 199.9°: 1 + 199
  AngleHistogram grid;  // 36 stepping positions: a full turn, 36 distinct angles
  for (int k = 0; k < 36; ++k) grid.add(10.0 * k, 250);
  EXPECT_TRUE(grid.full_turn());
  EXPECT_EQ(grid.distinct_angles(), 36u);
  EXPECT_TRUE(grid.on_covered_arc(5.0));
  AngleHistogram clusters;  // 4 positions, each spread over 0.2° (straddling a 1° bin)
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 20; ++i) clusters.add(90.0 * k + 0.9 + 0.01 * i);
  EXPECT_EQ(clusters.distinct_angles(), 4u);
  EXPECT_EQ(AngleHistogram{}.distinct_angles(), 0u);
}

// On N samples spread over a turn the bounds are the closed forms of crb.hpp.
TEST(calib_design, UniformTurnGivesTheClosedForms) {
  const SensorParams p = make_params(2.0);
  const double a = std::sqrt(p.amplitude_x * p.amplitude_y);
  const AngleHistogram h = uniform(0.0, 360.0, 4096);
  const DesignBound r = reference_design_bound(p, 0, h, 1e-3);
  const DesignBound f = reference_free_design_bound(p, h, 1e-3);
  ASSERT_TRUE(r.determined && f.determined);
  EXPECT_NEAR(r.arc_rms_rad / crb_reference_rad(1e-3, a, 4096), 1.0, 0.01);
  EXPECT_NEAR(reference_design_bound(p, 0, h, 1e-3, true).arc_rms_rad / crb_reference_no_constant_rad(1e-3, a, 4096),
              1.0, 0.01);
  EXPECT_NEAR(f.arc_rms_rad / crb_reference_free_rad(1e-3, a, 4096), 1.0, 0.01);
  EXPECT_DOUBLE_EQ(r.arc_rms_rad, r.turn_rms_rad);
  EXPECT_NEAR(r.design_factor(1e-3, a), std::sqrt(3.0 / 4096.0), 0.01 * std::sqrt(3.0 / 4096.0));
}

// On a partial arc the analytic sensitivity −(d × δm)/(d × d') gives what an independent
// finite-difference computation through the product's corrector gives.
TEST(calib_design, PartialArcBoundMatchesAnIndependentFisherComputation) {
  const bench::Sensor s;  // counts: Ox 150, Oy −90, Ax 10000, Ay 9800, Δφ 1°
  const SensorParams p = bench::sensor_params(s);
  std::vector<double> angles;
  AngleHistogram h;
  for (int i = 0; i < 2000; ++i) {
    angles.push_back(40.0 + 0.1 * i);
    h.add(angles.back());
  }
  const auto& calibrated = bench::calibrated_deg;
  const DesignBound b = reference_design_bound(p, 0, h, 3.0);
  ASSERT_FALSE(h.full_turn());
  const double arc = bench::design_bound_deg(s, angles, 3.0, bench::arc(40.0, 200.0), calibrated);
  const double turn = bench::design_bound_deg(s, angles, 3.0, bench::arc(0.0, 360.0), calibrated);
  std::printf("[design] arc %.3e° (independent %.3e°), turn %.3e° (independent %.3e°)\n", b.arc_rms_rad * kDegPerRad,
              arc, b.turn_rms_rad * kDegPerRad, turn);
  EXPECT_NEAR(b.arc_rms_rad * kDegPerRad / arc, 1.0, 0.02);
  EXPECT_NEAR(b.turn_rms_rad * kDegPerRad / turn, 1.0, 0.02);
  EXPECT_GT(b.turn_rms_rad, 1.5 * b.arc_rms_rad);  // extrapolation costs
  const double free = bench::free_design_bound_deg(s, angles, 3.0, bench::arc(40.0, 200.0), calibrated);
  EXPECT_NEAR(reference_free_design_bound(p, h, 3.0).arc_rms_rad * kDegPerRad / free, 1.0, 0.03);
}

TEST(calib_design, FourClustersDoNotDetermineAnEllipse) {
  const SensorParams p = make_params(2.0);
  AngleHistogram four, six;
  for (int k = 0; k < 4; ++k) four.add(90.0 * k + 10.0, 500);
  for (int k = 0; k < 6; ++k) six.add(60.0 * k + 10.0, 500);
  EXPECT_FALSE(reference_free_design_bound(p, four, 1e-3).determined);
  EXPECT_TRUE(reference_free_design_bound(p, six, 1e-3).determined);
  EXPECT_TRUE(reference_design_bound(p, 0, four, 1e-3).determined);  // with a reference, 4 are enough
  // fit_ellipse on noisy samples at 4 angles: refused, saying why.
  Noise noise(24, 1e-3);
  std::vector<XY> xy;
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 300; ++i) {
      const XY m = simulate_xy(p, (90.0 * k + 10.0) * kRadPerDeg);
      xy.push_back({m.x + noise(), m.y + noise()});
    }
  auto r = fit_ellipse(xy);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().status, CalibStatus::kTooFewPoints);
  EXPECT_NE(r.error().message.find("distinct angles"), std::string::npos) << r.error().message;
}

// The gate keeps a real 2 % 3rd harmonic on a 270° arc and drops the orders the arc cannot support.
TEST(calib_nllsq, HarmonicGateKeepsWhatIsSignificantForTheArc) {
  SensorParams truth = make_params(1.0);
  truth.harmonics[3] = {0.02, 0.0, 0.0, -0.02};
  Noise noise(25, 1e-3);
  const auto samples = test::eol_samples(truth, 2700, noise, 30.0, 270.0);
  NllsqOptions o;
  o.harmonic_order = 5;
  auto r = fit_nllsq(samples, o);
  ASSERT_TRUE(r) << r.error().message;
  std::vector<int> dropped = r->dropped_harmonics;  // least significant first
  std::sort(dropped.begin(), dropped.end());
  EXPECT_EQ(dropped, (std::vector<int>{2, 4, 5}));
  EXPECT_NEAR(r->params.harmonics[3].x_cos, 0.02, 5e-4);
  EXPECT_NEAR(r->params.harmonics[3].y_sin, -0.02, 5e-4);
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_NE(r->warnings[0].find("dropped"), std::string::npos);
  // On a full turn without harmonics every order goes, and nothing is said.
  SensorParams clean = make_params(1.0);
  auto full = fit_nllsq(test::eol_samples(clean, 3600, noise), o);
  ASSERT_TRUE(full);
  EXPECT_EQ(full->params.highest_harmonic(), 1);
  EXPECT_TRUE(full->warnings.empty());
  // Three distinct angles cannot determine even the fundamental.
  std::vector<EolSample> three;
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 100; ++i) three.push_back(test::eol_samples(clean, 3, noise)[static_cast<std::size_t>(k)]);
  EXPECT_EQ(fit_nllsq(three).error().status, CalibStatus::kTooFewPoints);
}

}  // namespace
}  // namespace anglegw::calib
