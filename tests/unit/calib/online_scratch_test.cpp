// Online adaptation from scratch and after a step, on signals from an independent generator
// (tests/support/independent_bench.hpp): no store, any sensor the model allows (|Δφ| <= 45°,
// offsets <= 50 % of A, amplitude ratio 0.5–2), constant rotation and ±1.5-turn steering sweeps.
#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/online.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "calib_sim.hpp"
#include "bench_calib.hpp"
#include "independent_bench.hpp"

namespace anglegw::calib {
namespace {

namespace bench = anglegw::test::bench;

bench::Sensor sensor(double ox, double oy, double ax, double ay, double shift_deg, double phase_y_deg = 7.0) {
  bench::Sensor s;
  s.ox = ox;
  s.oy = oy;
  s.ax = ax;
  s.ay = ay;
  s.phy_deg = phase_y_deg;
  s.phx_deg = phase_y_deg - shift_deg;
  return s;
}

CalibrationSet set_of(const SensorParams& p) {
  CalibrationSet set;
  set.points.push_back({25.0, p});
  return set;
}

// Feeds samples of angle(i) (degrees) for i in [from, to); calls `each` after every sample.
struct Feeder {
  bench::Sensor truth;
  double sigma;
  std::mt19937_64 rng;
  std::normal_distribution<double> g{0.0, 1.0};
  Feeder(const bench::Sensor& s, double noise, std::uint64_t seed) : truth(s), sigma(noise), rng(seed) {}
  template <typename Est>
  void run(Est& est, const std::function<double(std::size_t)>& angle_deg, std::size_t from, std::size_t to,
           const std::function<void(std::size_t)>& each = {}) {
    for (std::size_t i = from; i < to; ++i) {
      double x, y;
      bench::signals(truth, angle_deg(i) * bench::kDeg, x, y);
      (void)est.add(x + sigma * g(rng), y + sigma * g(rng), 25.0);
      if (each) each(i);
    }
  }
};

// Calibration error (constant removed: the zero is unobservable without a reference) of the
// estimator's active parameters against the truth, over a turn.
template <typename Est>
double error_deg(const Est& est, const bench::Sensor& truth) {
  return test::calibration_error(bench::sensor_params(truth), est.params(), true, 720).rms_deg;
}

// The reference-free Cramér–Rao bound of one turn of n equally spaced samples for this sensor (a very
// eccentric sensor's is up to 1.4× the circle's 2σ/(A√N)), computed independently.
double exact_bound_deg(const bench::Sensor& truth, double sigma, std::size_t n) {
  std::vector<double> angles;
  for (std::size_t i = 0; i < n; i += 8) angles.push_back(360.0 * static_cast<double>(i) / static_cast<double>(n));
  // Every 8th angle with 8× the information: the same Fisher matrix for a smooth design.
  return bench::free_design_bound_deg(truth, angles, sigma / std::sqrt(8.0), bench::arc(0.0, 360.0), bench::calibrated_deg);
}

// What the gateway makes of a sensor without a store: offsets 0, amplitudes the first sample's radius.
CalibrationSet guess_from_first_sample(const bench::Sensor& truth, double start_deg) {
  double x, y;
  bench::signals(truth, start_deg * bench::kDeg, x, y);
  SensorParams p;
  p.amplitude_x = p.amplitude_y = std::hypot(x, y);
  return set_of(p);
}

// Seen: with no store RLS did not engage for |Δφ| >= 12° or offsets of 30 % of A (CALIB_SOURCE NONE,
// 5–11.5° RMS error published as valid), and reached 2× the bound in a median 1.45 turns (max 2.2)
// where it engaged.
TEST(calib_rls_scratch, EngagesOnAnySensorTheModelAllowsWithinOneAndAHalfTurns) {
  const double sigma = 1e-3;
  const std::size_t n = 4096;
  const std::uint64_t seed0 = 21000;
  std::printf("[scratch] seeds %llu + k; sigma/A %g, N %zu per turn; bound: this sensor's (reference-free, one turn)\n",
              static_cast<unsigned long long>(seed0), sigma, n);
  std::mt19937_64 starts(seed0);
  std::uniform_real_distribution<double> start_of(0.0, 360.0);
  std::vector<double> accepted_turns, within_turns, ratios;
  int k = 0, failures = 0, late = 0;
  double ratio2 = 0.0;
  for (double shift : {-45.0, -20.0, 0.0, 20.0, 45.0}) {
    for (double ratio : {0.5, 1.0, 2.0}) {
      for (int dir = -1; dir < 4; ++dir) {
        const double ax = std::sqrt(ratio), ay = 1.0 / std::sqrt(ratio);  // A = √(Ax·Ay) = 1
        const double ox = dir < 0 ? 0.0 : 0.5 * std::cos(dir * bench::kPi / 2 + 0.3);
        const double oy = dir < 0 ? 0.0 : 0.5 * std::sin(dir * bench::kPi / 2 + 0.3);
        const bench::Sensor truth = sensor(ox, oy, ax, ay, shift);
        const double bound = exact_bound_deg(truth, sigma, n);
        const double start = start_of(starts);
        RlsOptions o;
        o.from_scratch = true;
        RlsConicEstimator est(guess_from_first_sample(truth, start), o);
        Feeder feed(truth, sigma, seed0 + static_cast<std::uint64_t>(k++));
        double first = -1.0, within = -1.0, first_error = 0.0;
        const auto angle = [&](std::size_t i) { return start + 360.0 * static_cast<double>(i) / n; };
        feed.run(est, angle, 0, n * 3 / 2, [&](std::size_t i) {
          if (!est.state().valid) return;
          const double turns = static_cast<double>(i + 1) / n;
          if (first < 0.0) {
            first = turns;
            first_error = error_deg(est, truth);  // the first estimate accepted is already close
          }
          if (within < 0.0 && (i % 64) == 0 && error_deg(est, truth) <= 2.0 * bound) within = turns;
        });
        const double e = est.state().valid ? error_deg(est, truth) : INFINITY;
        ratios.push_back(e / bound);
        ratio2 += (e / bound) * (e / bound);
        if (!(first_error <= 4.0 * bound)) ++failures;  // an estimate accepted while still far off
        if (!(e <= 2.0 * bound)) ++late;
        if (!(e <= 2.0 * bound) || !(first_error <= 4.0 * bound))
          std::printf("  shift %+.0f ratio %.1f offset (%+.2f, %+.2f): valid %d, first after %.2f turns (%.2f× bound), "
                      "%.2f× bound after 1.5 turns\n",
                      shift, ratio, ox, oy, est.state().valid, first, first_error / bound, e / bound);
        if (first > 0.0) accepted_turns.push_back(first);
        within_turns.push_back(within > 0.0 ? within : INFINITY);
      }
    }
  }
  std::sort(accepted_turns.begin(), accepted_turns.end());
  std::sort(within_turns.begin(), within_turns.end());
  std::sort(ratios.begin(), ratios.end());
  ASSERT_EQ(accepted_turns.size(), static_cast<std::size_t>(k)) << "every sensor engages";
  std::printf("[scratch] %d sensors: first estimate after %.2f–%.2f turns (median %.2f); within 2× the bound after "
              "median %.2f turns, 95 %% %.2f; after 1.5 turns: ratio median %.2f, 95 %% %.2f, max %.2f, RMS %.2f; "
              "%d beyond 2×\n",
              k, accepted_turns.front(), accepted_turns.back(), accepted_turns[accepted_turns.size() / 2],
              within_turns[within_turns.size() / 2], within_turns[within_turns.size() * 95 / 100],
              ratios[ratios.size() / 2], ratios[ratios.size() * 95 / 100], ratios.back(),
              std::sqrt(ratio2 / k), late);
  EXPECT_EQ(failures, 0);
  EXPECT_LE(late, k * 5 / 100);  // >= 95 % within 2× the bound 1.5 turns from scratch
  EXPECT_LT(std::sqrt(ratio2 / k), 1.5);
}

// Beyond what the model allows (offsets of 80 % of A, Δφ 60°): never accepted, so never published as valid.
TEST(calib_rls_scratch, RefusesWhatTheModelDoesNotAllow) {
  for (const bench::Sensor& truth : {sensor(0.8, 0.0, 1.0, 1.0, 5.0), sensor(0.1, 0.0, 1.0, 1.0, 60.0),
                                     sensor(0.0, 0.1, 1.6, 0.6, 5.0)}) {
    RlsOptions o;
    o.from_scratch = true;
    RlsConicEstimator est(guess_from_first_sample(truth, 0.0), o);
    Feeder feed(truth, 1e-3, 21500);
    feed.run(est, [](std::size_t i) { return 0.1 * static_cast<double>(i); }, 0, 3 * 3600);
    EXPECT_FALSE(est.state().valid) << truth.ox << " " << truth.phy_deg - truth.phx_deg;
    EXPECT_EQ(est.last_update().status, CalibStatus::kOutOfBounds);
  }
}

// The step test of the bench: a 2 %·A offset step at a random time, random direction. Seen: on
// ±1.5-turn steering sweeps only 5 of 10 trials were back within 2× the bound 1.5 turns later.
// Goal: >= 95 % of trials, on sweeps as on constant rotation.
TEST(calib_rls, RecoversFromAnOffsetStepOnSweepsAndConstantRotation) {
  const double sigma = 1e-3;
  const std::size_t n = 4096;  // samples per turn of travel (sweeps: on average)
  constexpr int kTrials = 60;
  for (bool sweep : {false, true}) {
    const std::uint64_t seed0 = sweep ? 22000 : 22500;
    std::printf("[step] %s, seeds %llu + k, k < %d\n", sweep ? "±1.5-turn sweeps" : "constant rotation",
                static_cast<unsigned long long>(seed0), kTrials);
    std::mt19937_64 rng(seed0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int within = 0;
    std::vector<double> ratios;
    for (int k = 0; k < kTrials; ++k) {
      const bench::Sensor truth = sensor(0.03, -0.02, 1.04, 0.96, 2.0 * (u(rng) - 0.5) * 5.0, 360.0 * u(rng) - 180.0);
      // Sweep: θ = c + 540°·sin(2πi/P); a period travels 6 turns, so P = 6n samples.
      const double c = 360.0 * u(rng), phase = u(rng);
      const auto angle = [&](std::size_t i) {
        const double t = static_cast<double>(i) / static_cast<double>(n);
        return sweep ? c + 540.0 * std::sin(2.0 * bench::kPi * (t / 6.0 + phase)) : c + 360.0 * t;
      };
      RlsConicEstimator est(set_of(bench::sensor_params(truth)));
      Feeder feed(truth, sigma, seed0 + 1 + static_cast<std::uint64_t>(k));
      const auto step_at = static_cast<std::size_t>((3.0 + 3.0 * u(rng)) * static_cast<double>(n));
      feed.run(est, angle, 0, step_at);
      const double d = 2.0 * bench::kPi * u(rng);
      bench::Sensor stepped = truth;
      stepped.ox += 0.02 * std::cos(d);
      stepped.oy += 0.02 * std::sin(d);
      feed.truth = stepped;
      // 1.5 turns of travel after the step; the bound is that of the last turn's samples (what the
      // memory can hold: a sweep's speed varies).
      double travelled = 0.0;
      std::size_t i = step_at, last_turn = 0;
      double last = angle(i);
      while (travelled < 540.0) {
        feed.run(est, angle, i, i + 1);
        ++i;
        travelled += std::fabs(angle(i) - last);
        last = angle(i);
        last_turn += travelled > 180.0 ? 1 : 0;
      }
      const double bound = crb_reference_free_rad(sigma, 1.0, last_turn) * kDegPerRad;
      const double e = error_deg(est, stepped);
      ratios.push_back(e / bound);
      within += e <= 2.0 * bound ? 1 : 0;
    }
    std::sort(ratios.begin(), ratios.end());
    std::printf("[step] %s: %d of %d within 2× the bound 1.5 turns after the step; ratio median %.2f, 90 %% %.2f, "
                "max %.2f\n",
                sweep ? "sweeps" : "constant rotation", within, kTrials, ratios[ratios.size() / 2],
                ratios[ratios.size() * 9 / 10], ratios.back());
    EXPECT_GE(within, kTrials * 95 / 100) << (sweep ? "sweeps" : "constant rotation");
  }
}

// Seen: minmax did not engage from scratch at 20 % offsets.
TEST(calib_minmax_scratch, EngagesFromScratch) {
  for (const bench::Sensor& truth : {sensor(0.2, -0.2, 1.0, 1.0, 10.0), sensor(-0.45, 0.2, 1.3, 0.8, -40.0),
                                     sensor(0.0, 0.5, 0.7, 1.4, 30.0)}) {
    MinMaxOptions o;
    o.from_scratch = true;
    MinMaxEstimator est(guess_from_first_sample(truth, 30.0), o);
    Feeder feed(truth, 1e-3, 23000);
    feed.run(est, [](std::size_t i) { return 30.0 + 0.1 * static_cast<double>(i); }, 0, 3 * 3600);
    ASSERT_TRUE(est.state().valid) << truth.ox << " " << truth.phy_deg - truth.phx_deg;
    // The seed's method sees the noise peaks: about 0.5·σ/A·(a few) — far from the degrees of no calibration.
    EXPECT_LT(error_deg(est, truth), 0.2);
  }
}

// Seen: minmax shrank a Δφ of 60° to 59.91° (0.15 %), more than the documented window factor.
TEST(calib_minmax, LargePhaseShiftIsNotShrunk) {
  for (double shift : {60.0, -60.0, 30.0}) {
    const bench::Sensor truth = sensor(0.01, -0.01, 1.02, 0.98, shift);
    SensorParams eol = bench::sensor_params(truth);
    eol.phase_x_deg += shift > 0 ? 1.0 : -1.0;  // EOL 1° off
    MinMaxOptions o;
    o.blend = 1.0;
    MinMaxEstimator est(set_of(eol), o);
    Feeder feed(truth, 1e-5, 23500);
    feed.run(est, [](std::size_t i) { return 0.05 * static_cast<double>(i); }, 0, 3 * 7200);
    ASSERT_TRUE(est.state().valid);
    std::printf("[minmax] Δφ %.1f° estimated %.4f°\n", shift, est.params().phase_shift_deg());
    EXPECT_NEAR(est.params().phase_shift_deg(), shift, 0.005);
  }
}

}  // namespace
}  // namespace anglegw::calib
