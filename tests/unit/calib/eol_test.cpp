#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/eol.hpp>

#include <gtest/gtest.h>

#include <cmath>

#include "calib_sim.hpp"

namespace anglegw::calib {
namespace {

using test::eol_samples;
using test::make_params;
using test::Noise;

// Standard errors of N samples over one turn with per-axis noise σ: σ/√N for offsets, σ·√(2/N) for
// amplitudes and σ·√(2/N)/A rad for phases. Tolerances are 6 of those.
struct Tol {
  double offset, amplitude, phase_deg;
};
Tol tolerances(double sigma, std::size_t n, double amplitude = 1.0) {
  const double k = 6.0, nn = static_cast<double>(n);
  return {k * sigma / std::sqrt(nn) + 1e-12, k * sigma * std::sqrt(2.0 / nn) + 1e-12,
          k * sigma * std::sqrt(2.0 / nn) / amplitude * kDegPerRad + 1e-10};
}

void expect_params(const SensorParams& est, const SensorParams& truth, const Tol& t) {
  EXPECT_NEAR(est.offset_x, truth.offset_x, t.offset);
  EXPECT_NEAR(est.offset_y, truth.offset_y, t.offset);
  EXPECT_NEAR(est.amplitude_x, truth.amplitude_x, t.amplitude);
  EXPECT_NEAR(est.amplitude_y, truth.amplitude_y, t.amplitude);
  EXPECT_NEAR(wrap_deg(est.phase_x_deg - truth.phase_x_deg), 0.0, t.phase_deg);
  EXPECT_NEAR(wrap_deg(est.phase_y_deg - truth.phase_y_deg), 0.0, t.phase_deg);
  EXPECT_NEAR(est.phase_shift_deg(), truth.phase_shift_deg(), 1.5 * t.phase_deg);
}

class calib_nllsq_shift : public ::testing::TestWithParam<double> {};

TEST_P(calib_nllsq_shift, RecoversParametersWithinNoiseTolerance) {
  const double sigma = 1e-3;
  const SensorParams truth = make_params(GetParam(), 17.0);
  Noise noise(1000 + static_cast<std::uint64_t>(GetParam() + 100), sigma);
  // Irregular spacing: 700 random reference angles.
  std::vector<EolSample> s;
  std::uniform_real_distribution<double> u(0.0, 360.0);
  for (int i = 0; i < 700; ++i) {
    const double ref = u(noise.rng);
    const XY xy = simulate_xy(truth, ref * kRadPerDeg);
    s.push_back({ref, xy.x + noise(), xy.y + noise()});
  }
  auto r = fit_nllsq(s);
  ASSERT_TRUE(r) << r.error().message;
  expect_params(r->params, truth, tolerances(sigma, s.size()));
  EXPECT_NEAR(r->noise_sigma, sigma, 0.1 * sigma);
  EXPECT_EQ(r->method, "nllsq");
  EXPECT_GT(r->iterations, 0);
  // Reported standard errors agree with the theory (±25%, random spacing).
  EXPECT_NEAR(r->std_error[0], sigma / std::sqrt(700.0), 0.25 * sigma / std::sqrt(700.0));
  EXPECT_NEAR(r->std_error[5], sigma * std::sqrt(2.0 / 700.0) / 0.95, 0.25 * sigma * std::sqrt(2.0 / 700.0));
  EXPECT_LT(r->angle_error_rms_deg, 3.0 * sigma * kDegPerRad);
}

INSTANTIATE_TEST_SUITE_P(BothSigns, calib_nllsq_shift, ::testing::Values(5.0, -5.0, 0.3, -12.0));

TEST(calib_nllsq, EstimatesHarmonicsOnIrregularSpacing) {
  SensorParams truth = make_params(-3.0);
  truth.harmonics[3] = {0.02, -0.01, 0.005, 0.015};
  Noise noise(77, 5e-4);
  std::vector<EolSample> s;
  std::uniform_real_distribution<double> u(0.0, 360.0);
  for (int i = 0; i < 400; ++i) {
    const double ref = u(noise.rng);
    const XY xy = simulate_xy(truth, ref * kRadPerDeg);
    s.push_back({ref, xy.x + noise(), xy.y + noise()});
  }
  NllsqOptions o;
  o.harmonic_order = 4;
  auto r = fit_nllsq(s, o);
  ASSERT_TRUE(r) << r.error().message;
  const double tol = 6.0 * 5e-4 * std::sqrt(2.0 / 400.0);
  EXPECT_NEAR(r->params.harmonics[3].x_cos, 0.02, tol);
  EXPECT_NEAR(r->params.harmonics[3].y_sin, 0.015, tol);
  EXPECT_NEAR(r->params.harmonics[2].x_cos, 0.0, tol);
  // Calibration error on noise-free signals (the error at the samples includes their noise).
  EXPECT_LT(test::calibration_error(truth, r->params, false).peak_deg, 0.02);
  EXPECT_GT(test::calibration_error(truth, make_params(-3.0), false).peak_deg, 1.0);
  EXPECT_LT(r->angle_error_rms_deg, 2.0 * 5e-4 * kDegPerRad);
}

TEST(calib_nllsq, DegenerateInputGivesStatus) {
  const SensorParams truth = make_params(2.0);
  Noise none(1, 0.0);
  auto s = eol_samples(truth, 100, none);
  EXPECT_EQ(fit_nllsq(std::span(s).first(5)).error().status, CalibStatus::kTooFewPoints);
  // Half a turn.
  auto half = eol_samples(truth, 100, none, 0.0, 180.0);
  EXPECT_EQ(fit_nllsq(half).error().status, CalibStatus::kInsufficientCoverage);
  // Constant samples.
  std::vector<EolSample> flat = s;
  for (EolSample& e : flat) e.x = e.y = 0.25;
  EXPECT_EQ(fit_nllsq(flat).error().status, CalibStatus::kDegenerate);
  // NaN and huge.
  auto nan = s;
  nan[7].y = NAN;
  EXPECT_EQ(fit_nllsq(nan).error().status, CalibStatus::kInvalidInput);
  auto huge = s;
  huge[3].x = 1e300;
  EXPECT_EQ(fit_nllsq(huge).error().status, CalibStatus::kInvalidInput);
  // Large but consistent signals (raw ADC counts) are fine.
  SensorParams big = truth;
  big.offset_x *= 1e6;
  big.offset_y *= 1e6;
  big.amplitude_x *= 1e6;
  big.amplitude_y *= 1e6;
  auto r = fit_nllsq(eol_samples(big, 50, none));
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->params.amplitude_x / big.amplitude_x, 1.0, 1e-9);
}

class calib_dft_shift : public ::testing::TestWithParam<double> {};

TEST_P(calib_dft_shift, RecoversParametersWithinNoiseTolerance) {
  const double sigma = 1e-3;
  const SensorParams truth = make_params(GetParam(), -40.0);
  Noise noise(2000 + static_cast<std::uint64_t>(GetParam() + 100), sigma);
  auto s = eol_samples(truth, 720, noise, 13.0);  // starts anywhere
  auto r = fit_dft(s);
  ASSERT_TRUE(r) << r.error().message;
  expect_params(r->params, truth, tolerances(sigma, s.size()));
  EXPECT_EQ(r->params.highest_harmonic(), 1) << "noise must not be taken for harmonics";
  EXPECT_EQ(r->harmonic_order, 8);
  EXPECT_NEAR(r->noise_sigma, sigma, 0.1 * sigma);
  // Reversed direction and shuffled order give the same answer.
  std::vector<EolSample> rev(s.rbegin(), s.rend());
  auto r2 = fit_dft(rev);
  ASSERT_TRUE(r2);
  EXPECT_NEAR(r2->params.phase_shift_deg(), r->params.phase_shift_deg(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(BothSigns, calib_dft_shift, ::testing::Values(5.0, -5.0, 1.0, -25.0));

// The note's DFT phase formula with its own Re = Σx·cosθ, Im = Σx·sinθ returns 90° − Δφ; ours Δφ.
TEST(calib_dft, ConventionAgainstTheNote) {
  const SensorParams truth = make_params(5.0, 5.0);  // φx = 0, φy = 5°
  Noise none(2, 0.0);
  auto s = eol_samples(truth, 64, none);
  double xr = 0, xi = 0, yr = 0, yi = 0;
  for (const EolSample& e : s) {
    const double t = e.reference_deg * kRadPerDeg;
    xr += e.x * std::cos(t);
    xi += e.x * std::sin(t);
    yr += e.y * std::cos(t);
    yi += e.y * std::sin(t);
  }
  EXPECT_NEAR((std::atan2(yi, yr) - std::atan2(xi, xr)) * kDegPerRad, 85.0, 1e-9);
  auto r = fit_dft(s);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->params.phase_shift_deg(), 5.0, 1e-9);
  EXPECT_NEAR(r->params.phase_x_deg, 0.0, 1e-9);
}

TEST(calib_dft, EstimatesHarmonicsAndNeedsTwoKPlusTwoPoints) {
  SensorParams truth = make_params(-2.0);
  truth.harmonics[2] = {0.004, 0.0, 0.0, 0.003};
  truth.harmonics[3] = {0.02, 0.001, -0.002, 0.019};
  Noise noise(3, 2e-4);
  auto s = eol_samples(truth, 360, noise);
  auto r = fit_dft(s);
  ASSERT_TRUE(r) << r.error().message;
  const double tol = 6.0 * 2e-4 * std::sqrt(2.0 / 360.0);
  EXPECT_NEAR(r->params.harmonics[3].x_cos, 0.02, tol);
  EXPECT_NEAR(r->params.harmonics[3].y_sin, 0.019, tol);
  EXPECT_NEAR(r->params.harmonics[2].x_cos, 0.004, tol);
  EXPECT_LT(test::calibration_error(truth, r->params, false).peak_deg, 0.01);
  // 4 points: only the fundamental, with a warning; an explicit K needs N >= 2K+2.
  Noise none(4, 0.0);
  auto s4 = eol_samples(truth, 4, none);
  auto r4 = fit_dft(s4);
  ASSERT_TRUE(r4);
  EXPECT_EQ(r4->harmonic_order, 1);
  EXPECT_FALSE(r4->warnings.empty());
  DftOptions k3;
  k3.harmonic_order = 3;
  auto s7 = eol_samples(truth, 7, none);
  EXPECT_EQ(fit_dft(s7, k3).error().status, CalibStatus::kTooFewPoints);
  auto s8 = eol_samples(truth, 8, none);
  ASSERT_TRUE(fit_dft(s8, k3));
  EXPECT_NEAR(fit_dft(s8, k3)->params.harmonics[3].x_cos, 0.02, 1e-12);
}

// At N = 4 a 3rd harmonic aliases into the fundamental (documented; this pins the reason for 2K+2).
TEST(calib_dft, HarmonicAliasesAtFourPoints) {
  SensorParams truth = make_params(0.0, 0.0);
  truth.harmonics[3] = {0.02, 0.0, 0.0, 0.0};
  Noise none(5, 0.0);
  auto r = fit_dft(eol_samples(truth, 4, none));
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->params.amplitude_x / truth.amplitude_x - 1.0, 0.02 / truth.amplitude_x, 1e-9);
}

TEST(calib_dft, RejectsBadSpacingShortAndDegenerateInput) {
  const SensorParams truth = make_params(2.0);
  Noise none(6, 0.0);
  EXPECT_EQ(fit_dft(eol_samples(truth, 3, none)).error().status, CalibStatus::kTooFewPoints);
  auto half = fit_dft(eol_samples(truth, 100, none, 0.0, 180.0));
  EXPECT_EQ(half.error().status, CalibStatus::kBadSpacing);
  EXPECT_NE(half.error().message.find("equally spaced"), std::string::npos) << half.error().message;
  auto s = eol_samples(truth, 100, none);
  s[10].reference_deg += 0.5;
  EXPECT_EQ(fit_dft(s).error().status, CalibStatus::kBadSpacing);
  auto dup = eol_samples(truth, 100, none);
  dup[10] = dup[11];
  EXPECT_EQ(fit_dft(dup).error().status, CalibStatus::kBadSpacing);
  auto flat = eol_samples(truth, 100, none);
  for (EolSample& e : flat) e.x = 1.0;
  EXPECT_EQ(fit_dft(flat).error().status, CalibStatus::kDegenerate);
  auto nan = eol_samples(truth, 100, none);
  nan[0].x = INFINITY;
  EXPECT_EQ(fit_dft(nan).error().status, CalibStatus::kInvalidInput);
  auto huge = eol_samples(truth, 100, none);
  huge[0].y = -1e200;
  EXPECT_EQ(fit_dft(huge).error().status, CalibStatus::kInvalidInput);
}

// Monte Carlo: the calibration error of both EOL estimators sits at the Cramér–Rao bound.
TEST(calib_eol, CalibrationErrorNearCramerRaoBound) {
  const double sigma = 2e-3;
  const std::size_t n = 256;
  const SensorParams truth = make_params(4.0, 10.0);
  const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
  double ss_nllsq = 0.0, ss_dft = 0.0;
  const int trials = 60;
  Noise noise(424242, sigma);
  for (int k = 0; k < trials; ++k) {
    auto s = eol_samples(truth, n, noise);
    ss_nllsq += std::pow(test::calibration_error(truth, fit_nllsq(s)->params, false, 720).rms_deg, 2);
    DftOptions o;
    o.harmonic_order = 1;
    ss_dft += std::pow(test::calibration_error(truth, fit_dft(s, o)->params, false, 720).rms_deg, 2);
  }
  const double bound = crb_reference_rad(sigma, a, n) * kDegPerRad;
  const double nl = std::sqrt(ss_nllsq / trials), df = std::sqrt(ss_dft / trials);
  std::printf("[calib test] bound %.5f°, NLLSQ %.5f° (%.2f×), DFT %.5f° (%.2f×)\n", bound, nl, nl / bound, df,
              df / bound);
  EXPECT_GT(nl / bound, 0.75);
  EXPECT_LT(nl / bound, 1.25);
  EXPECT_LT(df / bound, 1.25);
}

}  // namespace
}  // namespace anglegw::calib
