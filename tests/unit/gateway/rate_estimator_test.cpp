#include "anglegw/gateway/rate_estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <deque>
#include <random>

namespace anglegw::gateway {
namespace {

TEST(RateEstimator, ZeroUntilTwoSamples) {
  RateEstimator rate;
  EXPECT_EQ(rate.add(0, 10.0), 0.0);
  EXPECT_NEAR(rate.add(1'000'000, 10.5), 500.0, 1e-6);
}

TEST(RateEstimator, RecoversConstantRateThroughNoise) {
  constexpr std::uint64_t kSeed = 42;
  std::mt19937_64 generator(kSeed);
  std::uniform_real_distribution<double> noise(-0.01, 0.01);
  RateEstimator rate(20'000'000);
  double last = 0.0;
  for (int k = 0; k < 1000; ++k) {
    const std::int64_t t = std::int64_t{k} * 1'000'000;  // 1 kHz
    last = rate.add(t, 123.0 * static_cast<double>(k) * 1e-3 + noise(generator));
  }
  EXPECT_NEAR(last, 123.0, 2.0) << "seed " << kSeed;
}

TEST(RateEstimator, WindowForgetsOldMotion) {
  RateEstimator rate(10'000'000);
  for (int k = 0; k <= 100; ++k) rate.add(std::int64_t{k} * 1'000'000, 1.0 * k);
  for (int k = 101; k <= 130; ++k) rate.add(std::int64_t{k} * 1'000'000, 100.0);
  EXPECT_NEAR(rate.rate_deg_s(), 0.0, 1e-9);
}

TEST(RateEstimator, TimeGoingBackwardsRestarts) {
  RateEstimator rate;
  rate.add(10'000'000, 5.0);
  rate.add(11'000'000, 6.0);
  EXPECT_EQ(rate.add(1'000'000, 0.0), 0.0);
}

// The slope straight from its definition, over the samples the estimator's window holds: at most
// kCapacity of the newest, none older than the window but always two.
double reference_slope(const std::deque<std::pair<std::int64_t, double>>& samples, std::int64_t window_ns) {
  std::size_t count = std::min(samples.size(), RateEstimator::kCapacity);
  const std::int64_t newest = samples.back().first;
  while (count > 2 && newest - samples[samples.size() - count].first > window_ns) --count;
  if (count < 2) return 0.0;
  long double st = 0, sa = 0, stt = 0, sta = 0;
  for (std::size_t k = samples.size() - count; k < samples.size(); ++k) {
    const long double t = static_cast<long double>(samples[k].first - newest) * 1e-9L;
    const long double a = static_cast<long double>(samples[k].second) - samples.back().second;
    st += t;
    sa += a;
    stt += t * t;
    sta += t * a;
  }
  const long double n = static_cast<long double>(count);
  const long double denominator = n * stt - st * st;
  return denominator > 0 ? static_cast<double>((n * sta - st * sa) / denominator) : 0.0;
}

// The running sums agree with the definition over ten minutes of 1 kHz input (jittered clock,
// multi-turn angles, bursts of samples at one time, a window wider than the ring, time going
// backwards): no drift from adding and removing samples.
TEST(RateEstimator, RunningSumsMatchTheDefinitionOverALongRun) {
  constexpr std::uint64_t kSeed = 20261214;
  std::mt19937_64 generator(kSeed);
  std::uniform_int_distribution<std::int64_t> jitter_ns(-300'000, 300'000);
  std::normal_distribution<double> step_deg(0.0, 2.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const std::int64_t window_ns : {std::int64_t{20'000'000}, std::int64_t{1'000'000'000}}) {
    RateEstimator rate(window_ns);
    std::deque<std::pair<std::int64_t, double>> samples;
    std::int64_t clock_ns = 5'000'000'000;
    double angle_deg = 3000.0;
    double worst = 0.0;
    for (int k = 0; k < 600'000; ++k) {
      const double u = unit(generator);
      if (u < 1e-5) {
        clock_ns -= 50'000'000;  // time went backwards: both start again
        samples.clear();
      } else if (u > 0.01) {  // else a second sample at the same time
        clock_ns += 1'000'000 + jitter_ns(generator);
      }
      angle_deg += step_deg(generator);
      samples.emplace_back(clock_ns, angle_deg);
      if (samples.size() > RateEstimator::kCapacity) samples.pop_front();
      const double got = rate.add(clock_ns, angle_deg);
      const double expected = reference_slope(samples, window_ns);
      const double error = std::fabs(got - expected) / std::max(1.0, std::fabs(expected));
      worst = std::max(worst, error);
      ASSERT_LT(error, 1e-8) << "sample " << k << ", window " << window_ns << " ns, seed " << kSeed << ": got " << got
                             << ", expected " << expected;
    }
    std::printf("window %lld ns: worst relative error %.3g (seed %llu)\n", static_cast<long long>(window_ns), worst,
                static_cast<unsigned long long>(kSeed));
  }
}

}  // namespace
}  // namespace anglegw::gateway
