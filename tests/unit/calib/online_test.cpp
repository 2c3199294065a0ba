#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/online.hpp>

#include <gtest/gtest.h>

#include <cmath>

#include "calib_sim.hpp"

namespace anglegw::calib {
namespace {

using test::make_params;
using test::Noise;

CalibrationSet eol_set(const SensorParams& p) {
  CalibrationSet set;
  set.points.push_back({25.0, p});
  return set;
}

// Feeds `turns` turns of n samples per turn; returns the number of accepted updates.
template <typename Est>
int feed(Est& est, const SensorParams& truth, double turns, std::size_t per_turn, Noise& noise, double t_c = 25.0,
         double start_deg = 0.0) {
  int updates = 0;
  const auto total = static_cast<std::size_t>(turns * static_cast<double>(per_turn));
  for (std::size_t i = 0; i < total; ++i) {
    const double th = (start_deg + 360.0 * static_cast<double>(i) / static_cast<double>(per_turn)) * kRadPerDeg;
    const XY s = simulate_xy(truth, th);
    if (est.add(s.x + noise(), s.y + noise(), t_c).updated) ++updates;
  }
  return updates;
}

// M² = x1² + y1² = 1 + sin(2α + Δφ)·sin Δφ with α = θ + φx: at the raw normalised angle 45° it is
// 1 + sin Δφ, at 135° 1 − sin Δφ, so Δφ = 2·atan2(M45 − M135, M45 + M135); the note's
// 2·atan2(M135 − M45, M135 + M45) returns −Δφ.
TEST(calib_minmax, QuadrantMagnitudeFormula) {
  for (double shift : {5.0, -5.0, 30.0}) {
    const SensorParams p = make_params(shift);
    const double d = shift * kRadPerDeg;
    auto m_at = [&](double raw_deg) {  // magnitude where atan2(y1, x1) = raw_deg (by bisection on θ)
      double lo = (raw_deg - 45.0) * kRadPerDeg - p.phase_x_deg * kRadPerDeg, hi = lo + kPi / 2.0;
      for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        const XY s = simulate_xy(p, mid);
        const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
        (wrap_deg(std::atan2(y1, x1) * kDegPerRad - raw_deg) < 0.0 ? lo : hi) = mid;
      }
      const XY s = simulate_xy(p, lo);
      const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
      return std::sqrt(x1 * x1 + y1 * y1);
    };
    const double m45 = m_at(45.0), m135 = m_at(135.0), m225 = m_at(-135.0), m315 = m_at(-45.0);
    EXPECT_NEAR(m45 * m45, 1.0 + std::sin(d), 1e-9);
    EXPECT_NEAR(m135 * m135, 1.0 - std::sin(d), 1e-9);
    EXPECT_NEAR(m225, m45, 1e-9);
    EXPECT_NEAR(m315, m135, 1e-9);
    EXPECT_NEAR(2.0 * std::atan2(m45 - m135, m45 + m135) * kDegPerRad, shift, 1e-7);
    EXPECT_NEAR(2.0 * std::atan2(m135 - m45, m135 + m45) * kDegPerRad, -shift, 1e-7);  // the note's sign
  }
}

class calib_minmax_shift : public ::testing::TestWithParam<double> {};

TEST_P(calib_minmax_shift, ConvergesFromEolToTheTruth) {
  const SensorParams truth = make_params(GetParam());
  SensorParams eol = make_params(0.0);
  eol.offset_x += 0.02;
  eol.amplitude_y *= 1.03;
  MinMaxOptions o;
  o.blend = 1.0;
  MinMaxEstimator est(eol_set(eol), o);
  Noise noise(31, 0.0);
  // Dense, noise-free turns: min/max then is exact up to the sampling of the extremes.
  const int updates = feed(est, truth, 6.0, 36000, noise);
  EXPECT_GE(updates, 4);
  const SensorParams p = est.params();
  EXPECT_NEAR(p.offset_x, truth.offset_x, 1e-6);
  EXPECT_NEAR(p.amplitude_y, truth.amplitude_y, 1e-6);
  EXPECT_NEAR(p.phase_shift_deg(), truth.phase_shift_deg(), 0.01);
  EXPECT_NEAR(p.phase_y_deg, eol.phase_y_deg, 1e-12) << "the zero is kept from EOL";
  EXPECT_TRUE(est.state().valid);
}

INSTANTIATE_TEST_SUITE_P(BothSigns, calib_minmax_shift, ::testing::Values(4.0, -4.0));

TEST(calib_minmax, NeedsAFullTurnAndBlends) {
  const SensorParams truth = make_params(3.0);
  MinMaxEstimator est(eol_set(make_params(0.0)));  // blend 0.25
  Noise noise(32, 1e-3);
  EXPECT_EQ(feed(est, truth, 0.9, 3600, noise), 0);
  EXPECT_FALSE(est.state().valid);
  EXPECT_EQ(feed(est, truth, 1.2, 3600, noise), 1);
  EXPECT_NEAR(est.state().d_phase_shift_deg, 0.25 * 3.0, 0.1);  // IIR: a quarter of the way
  EXPECT_EQ(est.add(NAN, 0.0, 25.0).status, CalibStatus::kInvalidInput);
}

class calib_rls_shift : public ::testing::TestWithParam<double> {};

TEST_P(calib_rls_shift, RecoversOffsetsAmplitudesAndShift) {
  const double sigma = 1e-3;
  const SensorParams truth = make_params(GetParam());
  SensorParams eol = make_params(0.0);
  eol.offset_y += 0.02;
  eol.amplitude_x *= 0.97;
  RlsConicEstimator est(eol_set(eol));
  Noise noise(41 + static_cast<std::uint64_t>(GetParam() + 50), sigma);
  EXPECT_GE(feed(est, truth, 3.0, 4096, noise), 3);
  const SensorParams p = est.params();
  // Reference-free tolerances: 6 standard errors of a one-turn fit (σ·√(2/N)-scaled, ×2 for the conic).
  const double tol_o = 6.0 * sigma * std::sqrt(2.0 / 4096.0) * 2.0, tol_phase = tol_o * kDegPerRad;
  EXPECT_NEAR(p.offset_x, truth.offset_x, tol_o);
  EXPECT_NEAR(p.offset_y, truth.offset_y, tol_o);
  EXPECT_NEAR(p.amplitude_x, truth.amplitude_x, tol_o);
  EXPECT_NEAR(p.amplitude_y, truth.amplitude_y, tol_o);
  EXPECT_NEAR(p.phase_shift_deg(), truth.phase_shift_deg(), tol_phase);
  EXPECT_NEAR(p.phase_y_deg, eol.phase_y_deg, 1e-12);
  const OnlineUpdate& u = est.last_update();
  EXPECT_EQ(u.status, CalibStatus::kOk);
  EXPECT_GT(u.quality, 0.5);
  EXPECT_GT(u.predicted_error_deg, 0.0);
  EXPECT_LT(u.predicted_error_deg, 0.01);
}

INSTANTIATE_TEST_SUITE_P(BothSigns, calib_rls_shift, ::testing::Values(5.0, -5.0, 0.5, -8.0));

TEST(calib_rls, HalfTurnNeverUpdates) {
  const SensorParams truth = make_params(2.0);
  RlsConicEstimator est(eol_set(make_params(0.0)));
  Noise noise(42, 1e-3);
  int updates = 0;
  OnlineUpdate last;
  for (int k = 0; k < 20; ++k) {  // back and forth over 0..170°
    for (int i = 0; i < 170; ++i) {
      const double th = (k % 2 == 0 ? i : 170 - i) * kRadPerDeg;
      const XY s = simulate_xy(truth, th);
      last = est.add(s.x + noise(), s.y + noise(), 25.0);
      updates += last.updated ? 1 : 0;
    }
  }
  EXPECT_EQ(updates, 0);
  EXPECT_EQ(last.status, CalibStatus::kPending);
  EXPECT_LT(last.coverage_deg, 180.0 + 1e-9);
  EXPECT_FALSE(est.state().valid);
}

TEST(calib_rls, MinimumCoverageGuard) {
  // Even when asked to update early, below 180° of data it returns INSUFFICIENT_COVERAGE.
  RlsOptions o;
  o.first_update_coverage_deg = 90.0;
  RlsConicEstimator est(eol_set(make_params(0.0)), o);
  Noise noise(43, 1e-3);
  CalibStatus seen = CalibStatus::kPending;
  for (int i = 0; i < 120; ++i) {
    const XY s = simulate_xy(make_params(1.0), i * kRadPerDeg);
    const OnlineUpdate u = est.add(s.x + noise(), s.y + noise(), 25.0);
    if (u.status != CalibStatus::kPending) seen = u.status;
    EXPECT_FALSE(u.updated);
  }
  EXPECT_EQ(seen, CalibStatus::kInsufficientCoverage);
}

TEST(calib_rls, DwellingNearCentreDoesNotWindUp) {
  const double sigma = 1e-3;
  const SensorParams truth = make_params(3.0);
  RlsConicEstimator est(eol_set(truth));
  Noise noise(44, sigma);
  feed(est, truth, 1.5, 3600, noise);
  ASSERT_TRUE(est.state().valid);
  const SensorParams before = est.params();
  // 200000 samples with the wheel held within ±2° of centre, plus a slight bias in that region only.
  for (int i = 0; i < 200000; ++i) {
    const double th = 2.0 * std::sin(i * 1e-3) * kRadPerDeg;
    const XY s = simulate_xy(truth, th);
    est.add(s.x + noise() + 0.002, s.y + noise(), 25.0);
  }
  feed(est, truth, 1.0, 3600, noise);
  const SensorParams after = est.params();
  EXPECT_NEAR(after.offset_x, before.offset_x, 5e-4);
  EXPECT_NEAR(after.phase_shift_deg(), before.phase_shift_deg(), 0.05);
}

TEST(calib_rls, TemperatureGatePauses) {
  const SensorParams truth = make_params(1.0);
  RlsOptions o;
  o.temperature_gate_c = 5.0;
  RlsConicEstimator est(eol_set(truth), o);
  Noise noise(45, 1e-3);
  bool gated = false;
  int updates = 0;
  for (int i = 0; i < 3 * 3600; ++i) {  // temperature ramps 20 K per turn
    const XY s = simulate_xy(truth, i * 0.1 * kRadPerDeg);
    const OnlineUpdate u = est.add(s.x + noise(), s.y + noise(), 25.0 + 20.0 * i / 3600.0);
    gated |= u.status == CalibStatus::kTemperatureUnstable;
    updates += u.updated ? 1 : 0;
  }
  EXPECT_TRUE(gated);
  EXPECT_EQ(updates, 0);
  EXPECT_EQ(feed(est, truth, 2.0, 3600, noise, 80.0) > 0, true);  // steady again: updates resume
  EXPECT_NEAR(est.state().temperature_c, 80.0, 1e-9);
}

TEST(calib_rls, BoundedChangeRelativeToEol) {
  SensorParams truth = make_params(1.0);
  truth.offset_x += 0.4;  // 40% of A away from EOL: rejected
  RlsConicEstimator est(eol_set(make_params(1.0)));
  Noise noise(46, 1e-3);
  CalibStatus seen = CalibStatus::kPending;
  const int n = 3 * 3600;
  for (int i = 0; i < n; ++i) {
    const XY s = simulate_xy(truth, i * 0.1 * kRadPerDeg);
    const OnlineUpdate u = est.add(s.x + noise(), s.y + noise(), 25.0);
    if (u.status != CalibStatus::kPending) seen = u.status;
  }
  EXPECT_EQ(seen, CalibStatus::kOutOfBounds);
  EXPECT_FALSE(est.state().valid);
  // A 10% step is applied at most 5% per half turn of new data (the updates come every 30°).
  SensorParams near = make_params(1.0);
  near.offset_y += 0.1;
  RlsConicEstimator est2(eol_set(make_params(1.0)));
  const double a = std::sqrt(1.05 * 0.95);
  int i = 0;
  for (; i < 3600 && !est2.state().valid; ++i) {
    const XY s = simulate_xy(near, i * 0.1 * kRadPerDeg);
    est2.add(s.x + noise(), s.y + noise(), 25.0);
  }
  ASSERT_TRUE(est2.state().valid);
  EXPECT_NEAR(est2.state().d_offset_y, 0.05 * a, 1e-12);  // the first update: one full step
  for (const int end = i + 900; i < end; ++i) {  // a quarter turn more: half a step more at most
    const XY s = simulate_xy(near, i * 0.1 * kRadPerDeg);
    est2.add(s.x + noise(), s.y + noise(), 25.0);
  }
  EXPECT_GT(est2.state().d_offset_y, 0.05 * a);
  EXPECT_LE(est2.state().d_offset_y, 0.075 * a + 1e-12);
  feed(est2, near, 3.0, 3600, noise);
  EXPECT_NEAR(est2.state().d_offset_y, 0.1, 2e-4);
}

TEST(calib_rls, RecoversAfterOffsetStepWithinOneAndAHalfTurns) {
  const double sigma = 1e-3;
  const std::size_t n = 4096;
  SensorParams truth = make_params(2.0);
  RlsConicEstimator est(eol_set(truth));
  Noise noise(47, sigma);
  feed(est, truth, 2.3, n, noise);
  SensorParams stepped = truth;
  stepped.offset_x += 0.02 * std::sqrt(truth.amplitude_x * truth.amplitude_y);
  stepped.offset_y -= 0.02 * std::sqrt(truth.amplitude_x * truth.amplitude_y);
  feed(est, stepped, 1.5, n, noise, 25.0, 0.3 * 360.0);
  const test::AngleError e = test::calibration_error(stepped, est.params(), true);
  const double bound = crb_reference_free_rad(sigma, 1.0, n) * kDegPerRad;
  std::printf("[calib test] RLS 1.5 turns after a 2%% offset step: %.5f° RMS, bound %.5f°\n", e.rms_deg, bound);
  EXPECT_LT(e.rms_deg, 2.0 * bound * 1.5);
}

}  // namespace
}  // namespace anglegw::calib
