#include "anglegw/gateway/rate_estimator.hpp"

#include <gtest/gtest.h>

#include <cstdint>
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

}  // namespace
}  // namespace anglegw::gateway
