#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/ellipse.hpp>

#include <gtest/gtest.h>

#include <cmath>

#include "calib_sim.hpp"

namespace anglegw::calib {
namespace {

using test::make_params;
using test::Noise;
using test::xy_samples;

// (x'/Ax)² + (y'/Ay)² − 2 sin Δφ·(x'/Ax)(y'/Ay) = cos² Δφ: conic ↔ parameters round trip, both signs.
TEST(calib_conic, RoundTripBothSigns) {
  for (double shift : {7.0, -7.0, 0.0, 45.0, -60.0}) {
    const SensorParams p = make_params(shift, 20.0);
    const Conic q = params_to_conic(p);
    // Every model point satisfies the conic.
    for (int i = 0; i < 360; i += 10) {
      const XY s = simulate_xy(p, i * kRadPerDeg);
      EXPECT_NEAR(q.a * s.x * s.x + q.b * s.y * s.y + q.c * s.x * s.y + q.d * s.x + q.e * s.y, 1.0, 1e-12);
    }
    auto back = conic_to_params(q, 20.0);
    ASSERT_TRUE(back);
    EXPECT_NEAR(back->offset_x, p.offset_x, 1e-12);
    EXPECT_NEAR(back->offset_y, p.offset_y, 1e-12);
    EXPECT_NEAR(back->amplitude_x, p.amplitude_x, 1e-12);
    EXPECT_NEAR(back->amplitude_y, p.amplitude_y, 1e-12);
    EXPECT_NEAR(back->phase_shift_deg(), shift, 1e-10);
  }
  EXPECT_EQ(conic_to_params(Conic{1.0, -1.0, 0.0, 0.0, 0.0}).error().status, CalibStatus::kInvalidEllipse);
  EXPECT_EQ(conic_to_params(Conic{-1.0, -1.0, 0.0, 0.0, 0.0}).error().status, CalibStatus::kInvalidEllipse);
}

class calib_ellipse_fit : public ::testing::TestWithParam<std::tuple<EllipseMethod, double>> {};

TEST_P(calib_ellipse_fit, RecoversParametersFromOneTurn) {
  const auto [method, shift] = GetParam();
  const double sigma = 1e-3;
  const SensorParams truth = make_params(shift);
  Noise noise(51 + static_cast<std::uint64_t>(shift + 50), sigma);
  auto s = xy_samples(truth, 2048, noise, 33.0);
  EllipseFitOptions o;
  o.method = method;
  o.phase_y_deg = truth.phase_y_deg;
  auto r = fit_ellipse(s, o);
  ASSERT_TRUE(r) << r.error().message;
  const double tol = 6.0 * 2.0 * sigma / std::sqrt(2048.0);
  EXPECT_NEAR(r->params.offset_x, truth.offset_x, tol);
  EXPECT_NEAR(r->params.offset_y, truth.offset_y, tol);
  EXPECT_NEAR(r->params.amplitude_x, truth.amplitude_x, tol);
  EXPECT_NEAR(r->params.amplitude_y, truth.amplitude_y, tol);
  EXPECT_NEAR(r->params.phase_shift_deg(), shift, tol * kDegPerRad);
  EXPECT_GT(r->coverage_deg, 359.0);
  EXPECT_NEAR(r->residual_rms, sigma, 0.2 * sigma);
  const test::AngleError e = test::calibration_error(truth, r->params, true);
  EXPECT_LT(e.rms_deg, 3.0 * crb_reference_free_rad(sigma, 1.0, 2048) * kDegPerRad);
}

INSTANTIATE_TEST_SUITE_P(MethodsAndSigns, calib_ellipse_fit,
                         ::testing::Combine(::testing::Values(EllipseMethod::kConicLeastSquares,
                                                              EllipseMethod::kHalirFlusser),
                                            ::testing::Values(6.0, -6.0)));

TEST(calib_ellipse, ShortArcsAreRefused) {
  const SensorParams truth = make_params(3.0);
  Noise noise(52, 1e-3);
  for (EllipseMethod m : {EllipseMethod::kConicLeastSquares, EllipseMethod::kHalirFlusser}) {
    EllipseFitOptions o;
    o.method = m;
    for (double span : {60.0, 170.0}) {
      auto r = fit_ellipse(xy_samples(truth, 500, noise, 10.0, span), o);
      ASSERT_FALSE(r) << span;
      EXPECT_TRUE(r.error().status == CalibStatus::kInsufficientCoverage ||
                  r.error().status == CalibStatus::kInvalidEllipse ||
                  r.error().status == CalibStatus::kIllConditioned)
          << to_string(r.error().status) << ": " << r.error().message;
    }
    auto ok = fit_ellipse(xy_samples(truth, 500, noise, 10.0, 270.0), o);
    EXPECT_TRUE(ok) << (ok ? "" : ok.error().message);
  }
}

TEST(calib_ellipse, DegenerateInputGivesStatus) {
  Noise none(53, 0.0);
  const SensorParams truth = make_params(2.0);
  auto s = xy_samples(truth, 100, none);
  EXPECT_EQ(fit_ellipse(std::span(s).first(4)).error().status, CalibStatus::kTooFewPoints);
  std::vector<XY> flat(100, XY{0.3, 0.4});
  EXPECT_EQ(fit_ellipse(flat).error().status, CalibStatus::kDegenerate);
  auto nan = s;
  nan[3].x = NAN;
  EXPECT_EQ(fit_ellipse(nan).error().status, CalibStatus::kInvalidInput);
  auto huge = s;
  huge[3].y = 1e300;
  EXPECT_EQ(fit_ellipse(huge).error().status, CalibStatus::kInvalidInput);
  std::vector<XY> line;
  for (int i = 0; i < 100; ++i) line.push_back({0.01 * i, 0.02 * i});
  auto r = fit_ellipse(line);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().status, CalibStatus::kIllConditioned);
}

}  // namespace
}  // namespace anglegw::calib
