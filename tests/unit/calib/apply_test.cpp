#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/saturation.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "calib_sim.hpp"

// Counting allocator: the apply path must not allocate.
static std::atomic<long> g_allocations{0};
// malloc/free behind new/delete on purpose: gcc sees through the replacement when it inlines.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace anglegw::calib {
namespace {

using test::make_params;

Corrector corrector_for(const SensorParams& p, double zero = 0.0) {
  CalibrationSet set;
  set.points.push_back({25.0, p});
  set.zero_offset_deg = zero;
  return Corrector::create(set).value();
}

TEST(calib_fast_atan2, WorstCaseErrorOverDenseSweep) {
  // 4·10⁶ directions over the full circle plus the octant boundaries, against long double atan2.
  double worst = 0.0;
  const int n = 4'000'000;
  for (int i = 0; i <= n; ++i) {
    const long double t = -3.14159265358979323846L + 6.28318530717958647692L * i / n;
    const double x = static_cast<double>(cosl(t)) * 3.7, y = static_cast<double>(sinl(t)) * 3.7;
    const long double ref = atan2l(static_cast<long double>(y), static_cast<long double>(x));
    long double e = fabsl(static_cast<long double>(fast_atan2(y, x)) - ref);
    if (e > 3.14159265358979323846L) e = fabsl(e - 6.28318530717958647692L);
    worst = std::max(worst, static_cast<double>(e));
  }
  for (double x : {1.0, -1.0, 1e-300, -1e-300, 1e300})
    for (double y : {0.0, 1.0, -1.0, 0.41421356237309503, 2.414213562373095, 1e300}) {
      const double e = std::fabs(wrap_rad(fast_atan2(y, x) - std::atan2(y, x)));
      worst = std::max(worst, e);
    }
  std::printf("[calib test] fast_atan2 worst-case error %.3e rad = %.3e deg\n", worst, worst * kDegPerRad);
  EXPECT_LT(worst, kFastAtan2MaxErrorRad);
  EXPECT_LT(worst * kDegPerRad, 1e-6);
  EXPECT_EQ(fast_atan2(0.0, 0.0), 0.0);
  EXPECT_TRUE(std::isnan(fast_atan2(NAN, 1.0)));
}

// x3 = (x1 − sin Δφ·y1)/cos Δφ, y3 = y1 makes atan2(y3, x3) = θ + φy for either sign of Δφ; the note's
// x3 = (sin Δφ·y2 + x2)/cos Δφ leaves a 2Δφ-sized error (10° at Δφ = +5°).
TEST(calib_apply, OrthogonalityCorrectionGivesThetaPlusPhiY) {
  for (double shift : {5.0, -5.0, 20.0, -37.0}) {
    const SensorParams p = make_params(shift, 7.0);
    const double d = shift * kRadPerDeg;
    double worst = 0.0, worst_note = 0.0;
    for (int i = 0; i < 360; ++i) {
      const double t = i * kRadPerDeg;
      const XY s = simulate_xy(p, t);
      const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
      const double ours = std::atan2(y1, (x1 - std::sin(d) * y1) / std::cos(d));
      const double note = std::atan2(y1, (std::sin(d) * y1 + x1) / std::cos(d));
      worst = std::max(worst, std::fabs(wrap_rad(ours - (t + 7.0 * kRadPerDeg))));
      worst_note = std::max(worst_note, std::fabs(wrap_rad(note - (t + 7.0 * kRadPerDeg))));
    }
    EXPECT_LT(worst, 1e-12) << shift;
    if (shift == 5.0) {
      EXPECT_GT(worst_note * kDegPerRad, 9.0);
    }
  }
}

TEST(calib_apply, OutputEqualsReferenceAngleAndZeroOffset) {
  for (double shift : {4.0, -4.0}) {
    Corrector c = corrector_for(make_params(shift, -12.0));
    Corrector z = corrector_for(make_params(shift, -12.0), 30.0);
    for (int i = -180; i < 180; i += 3) {
      const XY s = simulate_xy(make_params(shift, -12.0), i * kRadPerDeg);
      const AngleSample a = c.apply(s.x, s.y, 25.0);
      ASSERT_TRUE(a.ok());
      EXPECT_NEAR(wrap_deg(a.angle_deg - i), 0.0, 1e-7) << i;
      EXPECT_NEAR(a.radius, 1.0, 1e-12);
      EXPECT_NEAR(a.angle_rad, a.angle_deg * kRadPerDeg, 1e-15);
      EXPECT_NEAR(wrap_deg(z.apply(s.x, s.y, 25.0).angle_deg - (i - 30.0)), 0.0, 1e-7);
    }
  }
}

TEST(calib_apply, StdAndFastArctanAgree) {
  CalibrationSet set;
  set.points.push_back({25.0, make_params(3.0)});
  Corrector fast = Corrector::create(set).value();
  Corrector slow = Corrector::create(set, {ArctanMethod::kStd, 2048}).value();
  for (int i = 0; i < 3600; ++i) {
    const XY s = simulate_xy(make_params(3.0), i * 0.1 * kRadPerDeg);
    EXPECT_NEAR(fast.apply(s.x, s.y).angle_deg, slow.apply(s.x, s.y).angle_deg, 1e-7);
  }
}

TEST(calib_apply, RadiusBandFlagsMagnetLossAndSaturation) {
  Corrector c = corrector_for(make_params(2.0));
  const SensorParams p = make_params(2.0);
  // Half the amplitude: magnet loss. Double: saturation/short.
  EXPECT_EQ(c.apply(p.offset_x + 0.5 * p.amplitude_x, p.offset_y).status, SampleStatus::kRadiusLow);
  EXPECT_EQ(c.apply(p.offset_x + 1.5 * p.amplitude_x, p.offset_y).status, SampleStatus::kRadiusHigh);
  EXPECT_EQ(c.apply(p.offset_x + 1.0 * p.amplitude_x, p.offset_y + 0.02).status, SampleStatus::kOk);
  const AngleSample lost = c.apply(p.offset_x, p.offset_y);  // no field at all
  EXPECT_EQ(lost.status, SampleStatus::kRadiusLow);
  EXPECT_TRUE(std::isfinite(lost.angle_deg));
  c.set_radius_band({0.4, 1.6});
  EXPECT_EQ(c.apply(p.offset_x + 0.5 * p.amplitude_x, p.offset_y).status, SampleStatus::kOk);
}

TEST(calib_apply, NanInfAndHugeInputGiveStatusNeverNan) {
  Corrector c = corrector_for(make_params(2.0));
  for (double bad : {NAN, INFINITY, -INFINITY}) {
    AngleSample a = c.apply(bad, 0.5);
    EXPECT_EQ(a.status, SampleStatus::kInvalidInput);
    EXPECT_EQ(a.angle_deg, 0.0);
    a = c.apply(0.5, bad, 25.0);
    EXPECT_EQ(a.status, SampleStatus::kInvalidInput);
    EXPECT_FALSE(std::isnan(a.angle_rad));
  }
  for (double huge : {1e300, -1e300, 1e160}) {
    const AngleSample a = c.apply(huge, huge);
    EXPECT_EQ(a.status, SampleStatus::kRadiusHigh);
    EXPECT_TRUE(std::isfinite(a.angle_deg));
  }
  // A NaN temperature keeps the previous coefficients: the angle stays valid.
  const XY s = simulate_xy(make_params(2.0), 1.0);
  EXPECT_TRUE(c.apply(s.x, s.y, NAN).ok());
  EXPECT_NEAR(c.apply(s.x, s.y, NAN).angle_rad, 1.0, 1e-9);
}

TEST(calib_apply, CreateRejectsBadSets) {
  CalibrationSet empty;
  EXPECT_EQ(Corrector::create(empty).error().status, CalibStatus::kTooFewPoints);
  CalibrationSet bad;
  SensorParams p = make_params(1.0);
  p.amplitude_y = 0.0;
  bad.points.push_back({25.0, p});
  EXPECT_EQ(Corrector::create(bad).error().status, CalibStatus::kDegenerate);
  CalibrationSet dup;
  dup.points.push_back({25.0, make_params(1.0)});
  dup.points.push_back({25.0, make_params(2.0)});
  EXPECT_EQ(Corrector::create(dup).error().status, CalibStatus::kInvalidInput);
}

TEST(calib_apply, TemperatureTableInterpolatesLinearlyAndClamps) {
  SensorParams cold = make_params(2.0), hot = make_params(4.0);
  hot.offset_x = 0.07;
  hot.amplitude_x = 0.9;
  CalibrationSet set;
  set.points.push_back({85.0, hot});  // any order
  set.points.push_back({-15.0, cold});
  const SensorParams mid = set.eol_params_at(35.0);
  EXPECT_NEAR(mid.offset_x, 0.05, 1e-15);
  EXPECT_NEAR(mid.amplitude_x, 0.975, 1e-15);
  EXPECT_NEAR(mid.phase_shift_deg(), 3.0, 1e-12);
  EXPECT_NEAR(set.eol_params_at(-40.0).offset_x, 0.03, 1e-15);  // clamped
  EXPECT_NEAR(set.eol_params_at(150.0).offset_x, 0.07, 1e-15);
  Corrector c = Corrector::create(set).value();
  // Seen: CALIB_PARAMS page 6 said 100 °C (the sensor's temperature) while the 85 °C set was in use.
  EXPECT_DOUBLE_EQ(c.table_temperature_c(100.0), 85.0);
  EXPECT_DOUBLE_EQ(c.table_temperature_c(-40.0), -15.0);
  EXPECT_DOUBLE_EQ(c.table_temperature_c(35.5), 35.5);
  EXPECT_DOUBLE_EQ(c.table_temperature_c(NAN), -15.0);
  for (double t : {-30.0, -15.0, 10.0, 35.0, 60.0, 85.0, 100.0}) {
    const SensorParams truth = set.eol_params_at(t);
    for (int i = 0; i < 360; i += 17) {
      const XY s = simulate_xy(truth, i * kRadPerDeg);
      EXPECT_NEAR(wrap_deg(c.apply(s.x, s.y, t).angle_deg - i), 0.0, 1e-7) << t << " " << i;
    }
  }
}

TEST(calib_apply, OnlineDeltaShiftsTheSetAtEveryTemperature) {
  CalibrationSet set;
  set.points.push_back({25.0, make_params(2.0)});
  set.points.push_back({85.0, make_params(3.0)});
  Corrector c = Corrector::create(set).value();
  OnlineState o;
  o.valid = true;
  o.d_offset_x = 0.01;
  o.d_amplitude_y = -0.02;
  o.d_phase_shift_deg = 0.5;
  c.set_online(o);
  set.online = o;
  for (double t : {25.0, 55.0, 85.0}) {
    const SensorParams truth = set.params_at(t);
    EXPECT_NEAR(truth.phase_shift_deg(), set.eol_params_at(t).phase_shift_deg() + 0.5, 1e-12);
    for (int i = 0; i < 360; i += 11) {
      const XY s = simulate_xy(truth, i * kRadPerDeg);
      EXPECT_NEAR(wrap_deg(c.apply(s.x, s.y, t).angle_deg - i), 0.0, 1e-7);
    }
  }
}

// A harmonic of order n gives angle error of order n±1 (1% → about 0.57°); the angle-domain series
// derived from the signal harmonics removes it.
TEST(calib_apply, HarmonicCorrectionRemovesHarmonicError) {
  SensorParams p = make_params(3.0);
  p.harmonics[3] = {0.02 * p.amplitude_x, 0.0, 0.0, -0.02 * p.amplitude_y};
  SensorParams five = p;
  five.clear_harmonics();
  const test::AngleError without = test::calibration_error(p, five, false);
  const test::AngleError with = test::calibration_error(p, p, false);
  std::printf("[calib test] 2%% 3rd harmonic: peak %.4f° uncorrected, %.2e° corrected\n", without.peak_deg,
              with.peak_deg);
  EXPECT_GT(without.peak_deg, 0.9);
  EXPECT_LT(with.peak_deg, without.peak_deg / 100.0);
  CalibrationSet off;
  off.points.push_back({25.0, p});
  off.harmonic_correction = false;
  EXPECT_FALSE(Corrector::create(off)->harmonic_correction());
  EXPECT_TRUE(Corrector::create(CalibrationSet{{{25.0, p}}, {}, 0.0, {}, true})->harmonic_correction());
}

TEST(calib_apply, ApplyDoesNotAllocate) {
  CalibrationSet set;
  SensorParams p = make_params(3.0);
  p.harmonics[2] = {0.01, 0.0, 0.0, 0.01};
  set.points.push_back({25.0, p});
  set.points.push_back({85.0, make_params(2.0)});
  Corrector c = Corrector::create(set).value();
  double sum = 0.0;
  const long before = g_allocations.load();
  for (int i = 0; i < 10000; ++i) {
    const AngleSample a = c.apply(std::cos(i * 0.01), std::sin(i * 0.01), 25.0 + (i % 60));
    sum += a.angle_rad;
  }
  c.set_online(OnlineState{true, 30.0, 0.01, 0.0, 0.0, 0.0, 0.1, 1.0, 1});
  const long after = g_allocations.load();
  EXPECT_EQ(after, before);
  EXPECT_TRUE(std::isfinite(sum));
}

// The gateway's per-sample check for samples at the ADC rails: inline, no allocation; at or within
// 0.1 % of the range of a rail, per channel; NaN is not a rail sample.
TEST(calib_saturation, RailDetectorFlagsSamplesAtOrNearTheRails) {
  const RailDetector int16;  // X_RAW / Y_RAW of the shipped DBC
  const RailDetector twelve_bit(AdcRange{-2048.0, 2047.0}, AdcRange{0.0, 4095.0});
  const std::pair<double, double> samples[] = {{32767.0, 0.0},   {0.0, -32768.0},  {32702.0, 0.0}, {32701.0, 0.0},
                                               {-32703.0, 0.0},  {-32702.0, 32701.0}, {NAN, 0.0},  {1e9, 0.0}};
  const bool want[] = {true, true, true, false, true, false, false, true};
  const std::pair<double, double> adc_samples[] = {{2047.0, 2000.0}, {0.0, 0.0}, {0.0, 2000.0}, {-2045.0, 2000.0}};
  const bool want_adc[] = {true, true, false, true};  // y at its lower rail; within 4.1 counts of −2048
  bool got[8] = {}, got_adc[4] = {};
  const long before = g_allocations.load();
  for (int i = 0; i < 8; ++i) got[i] = int16.at_rail(samples[i].first, samples[i].second);
  for (int i = 0; i < 4; ++i) got_adc[i] = twelve_bit.at_rail(adc_samples[i].first, adc_samples[i].second);
  const long after = g_allocations.load();
  EXPECT_EQ(after, before);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(got[i], want[i]) << samples[i].first << ", " << samples[i].second;
  for (int i = 0; i < 4; ++i) EXPECT_EQ(got_adc[i], want_adc[i]) << adc_samples[i].first << ", " << adc_samples[i].second;
}

}  // namespace
}  // namespace anglegw::calib
