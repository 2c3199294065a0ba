#pragma once
// Synthetic data for the calib tests: the model of docs/calibration.md plus white noise, fixed seeds.
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/eol.hpp>
#include <anglegw/calib/model.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

namespace anglegw::calib::test {

// A typical sensor: offsets ~3% of A, 10% amplitude mismatch, the given Δφ = φy − φx.
inline SensorParams make_params(double shift_deg, double phase_y_deg = 3.0) {
  SensorParams p;
  p.offset_x = 0.03;
  p.offset_y = -0.02;
  p.amplitude_x = 1.05;
  p.amplitude_y = 0.95;
  p.phase_y_deg = phase_y_deg;
  p.phase_x_deg = phase_y_deg - shift_deg;
  return p;
}

struct Noise {
  explicit Noise(std::uint64_t seed, double sigma) : rng(seed), dist(0.0, 1.0), sigma_(sigma) {
    std::printf("[calib test] seed %llu sigma %g\n", static_cast<unsigned long long>(seed), sigma);
  }
  double operator()() { return sigma_ > 0.0 ? sigma_ * dist(rng) : 0.0; }
  std::mt19937_64 rng;
  std::normal_distribution<double> dist;
  double sigma_;
};

// n samples with reference angles start + span·i/n (equally spaced, span 360 = one turn).
inline std::vector<EolSample> eol_samples(const SensorParams& p, std::size_t n, Noise& noise, double start_deg = 0.0,
                                          double span_deg = 360.0) {
  std::vector<EolSample> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double ref = start_deg + span_deg * static_cast<double>(i) / static_cast<double>(n);
    const XY s = simulate_xy(p, ref * kRadPerDeg);
    out.push_back({ref, s.x + noise(), s.y + noise()});
  }
  return out;
}

inline std::vector<XY> xy_samples(const SensorParams& p, std::size_t n, Noise& noise, double start_deg = 0.0,
                                  double span_deg = 360.0) {
  std::vector<XY> out;
  for (const EolSample& s : eol_samples(p, n, noise, start_deg, span_deg)) out.push_back({s.x, s.y});
  return out;
}

// Calibration error of `est` against the truth `p`: RMS and peak over a turn of noise-free signals,
// with (remove_mean) or without the constant part.
struct AngleError {
  double rms_deg = 0.0, peak_deg = 0.0, mean_deg = 0.0;
};

inline AngleError calibration_error(const SensorParams& truth, const SensorParams& est, bool remove_mean,
                                    std::size_t m = 3600) {
  CalibrationSet set;
  set.points.push_back({25.0, est});
  set.radius_band = {0.0, 1e9};
  Corrector c = Corrector::create(set).value();
  std::vector<double> e(m);
  double mean = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    const double t = 2.0 * kPi * static_cast<double>(i) / static_cast<double>(m);
    const XY s = simulate_xy(truth, t);
    e[i] = wrap_deg(c.apply(s.x, s.y).angle_deg - t * kDegPerRad);
    mean += e[i];
  }
  mean /= static_cast<double>(m);
  AngleError r;
  r.mean_deg = mean;
  double ss = 0.0;
  for (double v : e) {
    const double d = remove_mean ? v - mean : v;
    ss += d * d;
    r.peak_deg = std::max(r.peak_deg, std::fabs(d));
  }
  r.rms_deg = std::sqrt(ss / static_cast<double>(m));
  return r;
}

}  // namespace anglegw::calib::test
