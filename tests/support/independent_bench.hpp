#pragma once
// An EOL bench and a turning sensor written independently of the simulator (sim/) and of the
// calibration model code (calib::simulate_xy): what `anglegw simulate` cannot produce — partial
// arcs, a few distinct angles, a reference encoder that sends only cyclically plus on arrival,
// clipping at the int16 rails, steering sweeps — and the exact Cramér–Rao bound of the samples
// actually taken (Fisher information of the design, computed here by numerical differentiation).
//
// Everything is seeded (std::mt19937_64 with the seed printed by the caller) and deterministic.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include <Eigen/Dense>

namespace anglegw::test::bench {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;

// x = ox + ax·cos(θ + φx) + Σ (xc_h cos hθ + xs_h sin hθ),  y = oy + ay·sin(θ + φy) + Σ (...)
struct Sensor {
  double ox = 150.0, oy = -90.0, ax = 10000.0, ay = 9800.0, phx_deg = 0.0, phy_deg = 1.0;
  std::array<std::array<double, 4>, 6> harm{};  // [h] = {xc, xs, yc, ys}, h = 2..5
  [[nodiscard]] double amplitude() const { return std::sqrt(ax * ay); }
};

inline void signals(const Sensor& s, double theta_rad, double& x, double& y) {
  x = s.ox + s.ax * std::cos(theta_rad + s.phx_deg * kDeg);
  y = s.oy + s.ay * std::sin(theta_rad + s.phy_deg * kDeg);
  for (int h = 2; h <= 5; ++h) {
    const auto& c = s.harm[static_cast<std::size_t>(h)];
    x += c[0] * std::cos(h * theta_rad) + c[1] * std::sin(h * theta_rad);
    y += c[2] * std::cos(h * theta_rad) + c[3] * std::sin(h * theta_rad);
  }
}

struct Sample {
  std::int64_t t_ns = 0;
  double x = 0.0, y = 0.0;  // as the ECU sends them (rounded, clipped)
  double truth_deg = 0.0;   // true angle, unwrapped
  bool clipped = false;
  bool moving = false;  // stepping table between positions
};

struct Reference {
  std::int64_t t_ns = 0;
  double angle_deg = 0.0;  // [0, 360)
  bool in_position = false;
};

struct Log {
  std::vector<Sample> samples;
  std::vector<Reference> references;
};

struct Adc {
  double sigma = 3.0;       // white noise per channel, counts
  bool round = true;        // integer codes
  double min = -32768.0, max = 32767.0;  // rails
};

inline double wrap360(double a) {
  double r = std::fmod(a, 360.0);
  return r < 0.0 ? r + 360.0 : r;
}

// Samples at `rate_hz` of the angle profile angle_deg(t) for `duration_s`.
inline std::vector<Sample> sample_profile(const Sensor& s, const std::function<double(double)>& angle_deg,
                                          double duration_s, double rate_hz, const Adc& adc, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Sample> out;
  const auto n = static_cast<std::size_t>(std::floor(duration_s * rate_hz));
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    Sample o;
    o.t_ns = static_cast<std::int64_t>(std::llround(t * 1e6)) * 1000;
    o.truth_deg = angle_deg(t);
    double x = 0.0, y = 0.0;
    signals(s, o.truth_deg * kDeg, x, y);
    x += adc.sigma * g(rng);
    y += adc.sigma * g(rng);
    if (adc.round) {
      x = std::round(x);
      y = std::round(y);
    }
    o.clipped = x <= adc.min || x >= adc.max || y <= adc.min || y >= adc.max;
    o.x = std::clamp(x, adc.min, adc.max);
    o.y = std::clamp(y, adc.min, adc.max);
    out.push_back(o);
  }
  return out;
}

// A continuous table from start_deg over span_deg at speed_deg_s; REF_ANGLE every cycle_ms
// (REF_IN_POSITION = 0), the angle as it is at the frame's time.
inline Log continuous_arc(const Sensor& s, double start_deg, double span_deg, double speed_deg_s, const Adc& adc,
                          std::uint64_t seed, double rate_hz = 1000.0, double cycle_ms = 10.0) {
  Log log;
  const double duration = span_deg / speed_deg_s;
  const auto angle = [&](double t) { return start_deg + speed_deg_s * t; };
  log.samples = sample_profile(s, angle, duration, rate_hz, adc, seed);
  for (double t = 0.0; t <= duration + 1e-9; t += cycle_ms * 1e-3) {
    Reference r;
    r.t_ns = static_cast<std::int64_t>(std::llround(t * 1e6)) * 1000;
    r.angle_deg = wrap360(angle(t));
    log.references.push_back(r);
  }
  return log;
}

// The reference encoder of a stepping table.
struct Encoder {
  double cycle_ms = 10.0;      // cyclic REF_ANGLE
  double phase_ms = 3.7;       // of the cyclic grid against the table's schedule
  bool on_arrival = true;      // an extra frame on reaching each position (REF_IN_POSITION = 1)
  bool on_departure = false;   // an extra frame when the table starts moving (what real encoders omit)
};

// A stepping table visiting `angles_deg` in order (then again, `turns` times), resting dwell_s at
// each and moving move_s between them on a smooth (raised-cosine) profile, always forward.
inline Log stepping(const Sensor& s, const std::vector<double>& angles_deg, double dwell_s, double move_s, int turns,
                    const Adc& adc, const Encoder& enc, std::uint64_t seed, double rate_hz = 1000.0) {
  // Unwrapped targets: each one ahead of the previous.
  std::vector<double> target;
  double last = angles_deg.front();
  for (int k = 0; k < turns; ++k) {
    for (double a : angles_deg) {
      double u = a;
      if (!target.empty()) {
        while (u <= last) u += 360.0;
        while (u - last > 360.0) u -= 360.0;
      }
      target.push_back(u);
      last = u;
    }
  }
  const double slot = dwell_s + move_s;
  const double duration = slot * static_cast<double>(target.size());
  // Position i: rest on [i·slot, i·slot + dwell), then move to i+1.
  const auto angle = [&](double t) {
    const auto i = std::min<std::size_t>(static_cast<std::size_t>(t / slot), target.size() - 1);
    const double tau = t - static_cast<double>(i) * slot;
    if (tau < dwell_s || i + 1 >= target.size()) return target[i];
    const double f = 0.5 - 0.5 * std::cos(kPi * (tau - dwell_s) / move_s);
    return target[i] + (target[i + 1] - target[i]) * f;
  };
  const auto resting = [&](double t) {
    const auto i = std::min<std::size_t>(static_cast<std::size_t>(t / slot), target.size() - 1);
    return t - static_cast<double>(i) * slot < dwell_s || i + 1 >= target.size();
  };
  Log log;
  log.samples = sample_profile(s, angle, duration, rate_hz, adc, seed);
  for (Sample& o : log.samples) o.moving = !resting(static_cast<double>(o.t_ns) * 1e-9);
  auto add_ref = [&](double t) {
    Reference r;
    r.t_ns = static_cast<std::int64_t>(std::llround(t * 1e6)) * 1000;
    r.angle_deg = wrap360(angle(t));
    r.in_position = resting(t);
    log.references.push_back(r);
  };
  std::vector<double> times;
  for (double t = enc.phase_ms * 1e-3; t < duration; t += enc.cycle_ms * 1e-3) times.push_back(t);
  for (std::size_t i = 0; i < target.size(); ++i) {
    const double arrive = static_cast<double>(i) * slot;
    if (enc.on_arrival) times.push_back(arrive + 1e-6);
    if (enc.on_departure && i + 1 < target.size()) times.push_back(arrive + dwell_s);
  }
  std::sort(times.begin(), times.end());
  for (double t : times) add_ref(t);
  return log;
}

// Evenly spaced angles: n positions from start_deg, step_deg apart.
inline std::vector<double> positions(int n, double start_deg, double step_deg) {
  std::vector<double> a;
  for (int i = 0; i < n; ++i) a.push_back(wrap360(start_deg + step_deg * i));
  return a;
}

// ------------------------------------------------------------------------------------------
// Bounds for the design actually sampled: the 6-parameter model (ox, oy, ax, ay, φx, φy) with
// reference angles, white noise σ per channel. The calibrated angle's sensitivity to the
// parameters comes from `calibrated_deg(params, x, y)` (the product's apply, passed in by the
// test), differentiated numerically; the Fisher information from the model above, also
// numerically. Returns the RMS over `eval_deg` of the calibration error's standard deviation.

using Params6 = std::array<double, 6>;  // ox, oy, ax, ay, φx (deg), φy (deg)

inline Params6 params_of(const Sensor& s) { return {s.ox, s.oy, s.ax, s.ay, s.phx_deg, s.phy_deg}; }
inline Sensor sensor_of(const Params6& p) {
  Sensor s;
  s.ox = p[0];
  s.oy = p[1];
  s.ax = p[2];
  s.ay = p[3];
  s.phx_deg = p[4];
  s.phy_deg = p[5];
  return s;
}

// ∂(x, y)/∂p at angle a (degrees) by central differences, for the first K parameters.
template <int K>
Eigen::Matrix<double, 2, K> model_jacobian(const Params6& p0, const double (&steps)[K], double a_deg) {
  Eigen::Matrix<double, 2, K> j;
  for (int k = 0; k < K; ++k) {
    Params6 hi = p0, lo = p0;
    hi[static_cast<std::size_t>(k)] += steps[k];
    lo[static_cast<std::size_t>(k)] -= steps[k];
    double xh, yh, xl, yl;
    signals(sensor_of(hi), a_deg * kDeg, xh, yh);
    signals(sensor_of(lo), a_deg * kDeg, xl, yl);
    j(0, k) = (xh - xl) / (2.0 * steps[k]);
    j(1, k) = (yh - yl) / (2.0 * steps[k]);
  }
  return j;
}

// ∂(calibrated angle)/∂p at the noise-free sample of angle a, for the first K parameters.
template <int K>
Eigen::Matrix<double, K, 1> angle_gradient(const Sensor& truth, const double (&steps)[K], double a_deg,
                                           const std::function<double(const Params6&, double, double)>& calibrated) {
  const Params6 p0 = params_of(truth);
  double x, y;
  signals(truth, a_deg * kDeg, x, y);
  Eigen::Matrix<double, K, 1> g;
  for (int k = 0; k < K; ++k) {
    Params6 hi = p0, lo = p0;
    hi[static_cast<std::size_t>(k)] += steps[k];
    lo[static_cast<std::size_t>(k)] -= steps[k];
    g(k) = std::remainder(calibrated(hi, x, y) - calibrated(lo, x, y), 360.0) / (2.0 * steps[k]);
  }
  return g;
}

inline double design_bound_deg(const Sensor& truth, const std::vector<double>& sample_deg, double sigma,
                               const std::vector<double>& eval_deg,
                               const std::function<double(const Params6&, double, double)>& calibrated_deg,
                               bool remove_constant = false) {
  const Params6 p0 = params_of(truth);
  const double steps[6] = {1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3, 1e-3};
  Eigen::Matrix<double, 6, 6> fisher = Eigen::Matrix<double, 6, 6>::Zero();
  for (double a : sample_deg) {
    const Eigen::Matrix<double, 2, 6> j = model_jacobian(p0, steps, a);
    fisher += j.transpose() * j;
  }
  fisher /= sigma * sigma;
  const Eigen::Matrix<double, 6, 6> cov = fisher.inverse();
  // Sensitivity of the calibrated angle to the estimated parameters, at each evaluation angle.
  std::vector<Eigen::Matrix<double, 6, 1>> g;
  for (double a : eval_deg) g.push_back(angle_gradient(truth, steps, a, calibrated_deg));
  Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
  for (const auto& gi : g) mean += gi / static_cast<double>(g.size());
  double sum = 0.0;
  for (const auto& gi : g) {
    const Eigen::Matrix<double, 6, 1> d = remove_constant ? Eigen::Matrix<double, 6, 1>(gi - mean) : gi;
    sum += d.dot(cov * d);
  }
  return std::sqrt(sum / static_cast<double>(g.size()));
}

// The same without a reference: the angles of the samples are unknown (nuisance parameters), so
// only the noise across the curve informs the shape (ox, oy, ax, ay, φx with φy fixed: the zero is
// unobservable); the constant part of the error is removed.
inline double free_design_bound_deg(const Sensor& truth, const std::vector<double>& sample_deg, double sigma,
                                    const std::vector<double>& eval_deg,
                                    const std::function<double(const Params6&, double, double)>& calibrated_deg) {
  const Params6 p0 = params_of(truth);
  const double steps[5] = {1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3 * truth.ax, 1e-3};
  Eigen::Matrix<double, 5, 5> fisher = Eigen::Matrix<double, 5, 5>::Zero();
  for (double a : sample_deg) {
    const Eigen::Matrix<double, 2, 5> j = model_jacobian(p0, steps, a);
    double x1, y1, x2, y2;
    signals(truth, (a + 1e-4) * kDeg, x1, y1);
    signals(truth, (a - 1e-4) * kDeg, x2, y2);
    Eigen::Vector2d t(x1 - x2, y1 - y2);
    t.normalize();
    const Eigen::Matrix2d across = Eigen::Matrix2d::Identity() - t * t.transpose();
    fisher += j.transpose() * across * j;
  }
  fisher /= sigma * sigma;
  const Eigen::Matrix<double, 5, 5> cov = fisher.inverse();
  std::vector<Eigen::Matrix<double, 5, 1>> g;
  Eigen::Matrix<double, 5, 1> mean = Eigen::Matrix<double, 5, 1>::Zero();
  for (double a : eval_deg) {
    g.push_back(angle_gradient(truth, steps, a, calibrated_deg));
    mean += g.back() / static_cast<double>(eval_deg.size());
  }
  double sum = 0.0;
  for (const auto& gi : g) {
    const Eigen::Matrix<double, 5, 1> d = gi - mean;
    sum += d.dot(cov * d);
  }
  return std::sqrt(sum / static_cast<double>(g.size()));
}

// Evaluation angles: every 0.5° of [start, start + span).
inline std::vector<double> arc(double start_deg, double span_deg) {
  std::vector<double> a;
  for (double v = 0.0; v < span_deg; v += 0.5) a.push_back(start_deg + v);
  return a;
}

// RMS and peak of calibrated − true over `eval_deg` on noise-free signals (optionally the mean removed).
struct ArcError {
  double rms_deg = 0.0, peak_deg = 0.0;
};
inline ArcError arc_error(const Sensor& truth, const std::vector<double>& eval_deg,
                          const std::function<double(double, double)>& calibrated_deg, bool remove_mean = false) {
  std::vector<double> e;
  double mean = 0.0;
  for (double a : eval_deg) {
    double x, y;
    signals(truth, a * kDeg, x, y);
    e.push_back(std::remainder(calibrated_deg(x, y) - a, 360.0));
    mean += e.back() / static_cast<double>(eval_deg.size());
  }
  ArcError r;
  for (double v : e) {
    const double d = remove_mean ? v - mean : v;
    r.rms_deg += d * d / static_cast<double>(e.size());
    r.peak_deg = std::max(r.peak_deg, std::fabs(d));
  }
  r.rms_deg = std::sqrt(r.rms_deg);
  return r;
}

}  // namespace anglegw::test::bench
