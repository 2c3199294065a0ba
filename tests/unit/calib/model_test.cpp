#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/model.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace anglegw::calib {
namespace {

TEST(calib_model, ForwardModelMatchesEquation) {
  SensorParams p;
  p.offset_x = 0.1;
  p.offset_y = -0.2;
  p.amplitude_x = 2.0;
  p.amplitude_y = 3.0;
  p.phase_x_deg = 10.0;
  p.phase_y_deg = -20.0;
  p.harmonics[3] = {0.01, 0.02, 0.03, 0.04};
  p.harmonics[5] = {-0.005, 0.0, 0.0, 0.006};
  EXPECT_EQ(p.highest_harmonic(), 5);
  EXPECT_DOUBLE_EQ(p.phase_shift_deg(), -30.0);
  for (double deg = -400.0; deg <= 400.0; deg += 7.3) {
    const double t = deg * kRadPerDeg;
    const XY s = simulate_xy(p, t);
    const double ex = 2.0 * std::cos(t + 10.0 * kRadPerDeg) + 0.1 + 0.01 * std::cos(3 * t) + 0.02 * std::sin(3 * t) -
                      0.005 * std::cos(5 * t);
    const double ey = 3.0 * std::sin(t - 20.0 * kRadPerDeg) - 0.2 + 0.03 * std::cos(3 * t) + 0.04 * std::sin(3 * t) +
                      0.006 * std::sin(5 * t);
    EXPECT_NEAR(s.x, ex, 1e-13) << deg;
    EXPECT_NEAR(s.y, ey, 1e-13) << deg;
  }
}

TEST(calib_model, WrapIntoHalfOpenRange) {
  EXPECT_DOUBLE_EQ(wrap_deg(180.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_deg(-180.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_deg(190.0), -170.0);
  EXPECT_DOUBLE_EQ(wrap_deg(-540.0), 180.0);
  EXPECT_NEAR(wrap_deg(725.0), 5.0, 1e-12);
  EXPECT_NEAR(wrap_rad(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_rad(-kPi), kPi, 1e-12);
}

TEST(calib_model, ValidateRejectsImpossibleParameters) {
  SensorParams p;
  EXPECT_EQ(validate(p), CalibStatus::kOk);
  p.amplitude_x = 0.0;
  EXPECT_EQ(validate(p), CalibStatus::kDegenerate);
  p.amplitude_x = NAN;
  EXPECT_EQ(validate(p), CalibStatus::kInvalidInput);
  p = SensorParams{};
  p.phase_y_deg = 95.0;
  EXPECT_EQ(validate(p), CalibStatus::kDegenerate);  // |Δφ| >= 90°: the axes are not independent
  p.phase_y_deg = -89.0;
  EXPECT_EQ(validate(p), CalibStatus::kOk);
  EXPECT_STREQ(to_string(CalibStatus::kInsufficientCoverage), "insufficient coverage");
}

TEST(calib_crb, BoundFormulas) {
  // σ/A = 1e-3, N = 4096: √3·1e-3/64, √2·1e-3/64, 2·1e-3/64 rad.
  EXPECT_NEAR(crb_reference_rad(1e-3, 1.0, 4096), std::sqrt(3.0) * 1e-3 / 64.0, 1e-18);
  EXPECT_NEAR(crb_reference_no_constant_rad(2e-3, 2.0, 4096), std::sqrt(2.0) * 1e-3 / 64.0, 1e-18);
  EXPECT_NEAR(crb_reference_free_rad(1e-3, 1.0, 4096) * kDegPerRad, 0.00179, 1e-5);  // the 0.0018°
}

}  // namespace
}  // namespace anglegw::calib
