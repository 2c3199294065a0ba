// Calibration engine microbenchmarks: apply path (ns/sample) with a same-run std::atan2 baseline and
// the ratio, and estimator throughput (samples per second). Figures, not assertions.
//
//   calib_bench [--benchmark_filter=...]
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/ellipse.hpp>
#include <anglegw/calib/eol.hpp>
#include <anglegw/calib/model.hpp>
#include <anglegw/calib/online.hpp>

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <random>
#include <vector>

using namespace anglegw::calib;

namespace {

SensorParams sensor(bool harmonics) {
  SensorParams p;
  p.offset_x = 0.03;
  p.offset_y = -0.02;
  p.amplitude_x = 1.05;
  p.amplitude_y = 0.95;
  p.phase_y_deg = 12.0;
  p.phase_x_deg = 9.0;
  if (harmonics) p.harmonics[3] = {0.02, 0.0, 0.0, -0.02};
  return p;
}

// 4096 samples at random angles (random order defeats branch prediction of the octant logic).
struct Inputs {
  std::vector<double> x, y;
  explicit Inputs(const SensorParams& p, std::size_t n = 4096) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-kPi, kPi);
    std::normal_distribution<double> g(0.0, 1e-3);
    for (std::size_t i = 0; i < n; ++i) {
      const XY s = simulate_xy(p, u(rng));
      x.push_back(s.x + g(rng));
      y.push_back(s.y + g(rng));
    }
  }
};

Corrector make_corrector(bool harmonics, ArctanMethod m, bool two_points = false) {
  CalibrationSet set;
  set.points.push_back({25.0, sensor(harmonics)});
  if (two_points) set.points.push_back({85.0, sensor(harmonics)});
  CorrectorOptions o;
  o.arctan = m;
  return Corrector::create(set, o).value();
}

// Baseline: std::atan2 alone on the same inputs.
void BM_std_atan2_baseline(benchmark::State& state) {
  const Inputs in(sensor(false));
  const std::size_t n = in.x.size();
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(std::atan2(in.y[i], in.x[i]));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_std_atan2_baseline);

void BM_fast_atan2(benchmark::State& state) {
  const Inputs in(sensor(false));
  const std::size_t n = in.x.size();
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(fast_atan2(in.y[i], in.x[i]));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_fast_atan2);

// arg0: harmonics (0/1), arg1: arctan (0 fast, 1 std), arg2: temperature changes every sample (0/1)
void BM_apply(benchmark::State& state) {
  const bool harmonics = state.range(0) != 0;
  const ArctanMethod m = state.range(1) == 0 ? ArctanMethod::kFast : ArctanMethod::kStd;
  const bool vary_t = state.range(2) != 0;
  const Inputs in(sensor(harmonics));
  Corrector c = make_corrector(harmonics, m, vary_t);
  const std::size_t n = in.x.size();
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) {
      const double t = vary_t ? 25.0 + static_cast<double>(i & 63) : 25.0;
      benchmark::DoNotOptimize(c.apply(in.x[i], in.y[i], t));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * n));
}
BENCHMARK(BM_apply)
    ->ArgNames({"harmonics", "std_atan2", "vary_T"})
    ->Args({0, 0, 0})
    ->Args({0, 1, 0})
    ->Args({1, 0, 0})
    ->Args({1, 1, 0})
    ->Args({0, 0, 1});

// Per-sample ns of apply over std::atan2 measured in the same process (the ratio).
void BM_apply_ratio_vs_std_atan2(benchmark::State& state) {
  const Inputs in(sensor(false));
  Corrector c = make_corrector(false, ArctanMethod::kFast);
  const std::size_t n = in.x.size();
  double t_apply = 0.0, t_atan = 0.0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(c.apply(in.x[i], in.y[i], 25.0));
    auto t1 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(std::atan2(in.y[i], in.x[i]));
    auto t2 = std::chrono::steady_clock::now();
    t_apply += std::chrono::duration<double, std::nano>(t1 - t0).count();
    t_atan += std::chrono::duration<double, std::nano>(t2 - t1).count();
  }
  const double per = static_cast<double>(state.iterations() * n);
  state.counters["apply_ns"] = t_apply / per;
  state.counters["std_atan2_ns"] = t_atan / per;
  state.counters["ratio"] = t_apply / t_atan;
}
BENCHMARK(BM_apply_ratio_vs_std_atan2);

std::vector<EolSample> eol_turn(std::size_t n) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 1e-3);
  std::vector<EolSample> s;
  for (std::size_t i = 0; i < n; ++i) {
    const double ref = 360.0 * static_cast<double>(i) / static_cast<double>(n);
    const XY xy = simulate_xy(sensor(false), ref * kRadPerDeg);
    s.push_back({ref, xy.x + g(rng), xy.y + g(rng)});
  }
  return s;
}

void BM_fit_nllsq(benchmark::State& state) {
  const auto s = eol_turn(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(fit_nllsq(s));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
}
BENCHMARK(BM_fit_nllsq)->Arg(360)->Arg(4096)->Unit(benchmark::kMillisecond);

void BM_fit_dft(benchmark::State& state) {
  const auto s = eol_turn(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(fit_dft(s));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * s.size()));
}
BENCHMARK(BM_fit_dft)->Arg(360)->Arg(4096)->Unit(benchmark::kMillisecond);

void BM_fit_ellipse(benchmark::State& state) {
  std::vector<XY> xy;
  for (const EolSample& e : eol_turn(4096)) xy.push_back({e.x, e.y});
  EllipseFitOptions o;
  o.method = state.range(0) == 0 ? EllipseMethod::kConicLeastSquares : EllipseMethod::kHalirFlusser;
  for (auto _ : state) benchmark::DoNotOptimize(fit_ellipse(xy, o));
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * xy.size()));
}
BENCHMARK(BM_fit_ellipse)->ArgName("halir_flusser")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

template <typename Est>
void online_bench(benchmark::State& state) {
  const auto s = eol_turn(4096);
  CalibrationSet set;
  set.points.push_back({25.0, sensor(false)});
  Est est(set);
  std::size_t i = 0;
  for (auto _ : state) {
    const EolSample& e = s[i];
    benchmark::DoNotOptimize(est.add(e.x, e.y, 25.0));
    i = i + 1 == s.size() ? 0 : i + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
void BM_online_rls_add(benchmark::State& state) { online_bench<RlsConicEstimator>(state); }
void BM_online_minmax_add(benchmark::State& state) { online_bench<MinMaxEstimator>(state); }
BENCHMARK(BM_online_rls_add);
BENCHMARK(BM_online_minmax_add);

void BM_corrector_create(benchmark::State& state) {
  CalibrationSet set;
  set.points.push_back({25.0, sensor(state.range(0) != 0)});
  for (auto _ : state) benchmark::DoNotOptimize(Corrector::create(set));
}
BENCHMARK(BM_corrector_create)->ArgName("harmonics")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
