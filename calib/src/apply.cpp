// Apply path, fast arctangent, temperature table and the harmonic correction table.
#include <anglegw/calib/apply.hpp>

#include "detail.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace anglegw::calib {

namespace {

using detail::blend;
using detail::Interp;
using detail::lerp;
using detail::locate;
using detail::add_online;

constexpr double kTanPi8 = 0.41421356237309504880;  // tan(π/8)
constexpr double kPi2 = kPi / 2.0;
constexpr double kPi4 = kPi / 4.0;
// atan(u) ≈ u·P(u²) on |u| <= tan(π/8): near-minimax (Lawson-weighted least squares, long double),
// worst-case error 1.2e-10 rad in double evaluation (tests/unit/calib/apply_test.cpp sweeps it).
constexpr double kAtanC0 = 9.999999962705563812180e-01;
constexpr double kAtanC1 = -3.333327110579937499252e-01;
constexpr double kAtanC2 = 1.999702312918944980576e-01;
constexpr double kAtanC3 = -1.422416060545666075991e-01;
constexpr double kAtanC4 = 1.048059503665643810185e-01;
constexpr double kAtanC5 = -5.837788835533966990538e-02;

// 5-parameter corrected angle ψ of the noise-free signals of p (harmonics included) at θ.
double corrected_angle(const SensorParams& p, double ts, double ic, double theta) {
  const XY s = simulate_xy(p, theta);
  const double x1 = (s.x - p.offset_x) / p.amplitude_x;
  const double y1 = (s.y - p.offset_y) / p.amplitude_y;
  return std::atan2(y1, x1 * ic - y1 * ts);
}

// Angle-domain correction table: c(ψ_j) = θ − (ψ_j − φy) where ψ(θ) = ψ_j, ψ_j = −π + 2πj/size,
// j = 0..size. θ is found by the fixed-point iteration θ ← θ − (ψ(θ) − ψ_j), a contraction while the
// harmonic angle error changes slower than the angle (|dc/dψ| < 1).
void fill_table(const SensorParams& p, std::size_t size, double* out) {
  const double d = wrap_deg(p.phase_shift_deg()) * kRadPerDeg;
  const double ts = std::tan(d), ic = 1.0 / std::cos(d);
  const double phy = p.phase_y_deg * kRadPerDeg;
  for (std::size_t j = 0; j <= size; ++j) {
    const double psi = -kPi + 2.0 * kPi * static_cast<double>(j) / static_cast<double>(size);
    double theta = psi - phy;
    for (int it = 0; it < 60; ++it) {
      const double r = wrap_rad(corrected_angle(p, ts, ic, theta) - psi);
      theta -= r;
      if (std::fabs(r) < 1e-15) break;
    }
    out[j] = wrap_rad(theta - (psi - phy));
  }
}

}  // namespace

std::size_t detail::sorted_points(const CalibrationSet& set, std::array<TemperaturePoint, kMaxTemperaturePoints>& out) {
  const std::size_t n = std::min(set.points.size(), kMaxTemperaturePoints);
  for (std::size_t i = 0; i < n; ++i) out[i] = set.points[i];
  std::stable_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n),
                   [](const TemperaturePoint& a, const TemperaturePoint& b) { return a.temperature_c < b.temperature_c; });
  return n;
}

const char* to_string(SampleStatus status) noexcept {
  switch (status) {
    case SampleStatus::kOk: return "ok";
    case SampleStatus::kInvalidInput: return "invalid input";
    case SampleStatus::kRadiusLow: return "radius low";
    case SampleStatus::kRadiusHigh: return "radius high";
  }
  return "unknown";
}

SensorParams CalibrationSet::eol_params_at(double temperature_c) const {
  if (points.empty()) return SensorParams{};
  std::vector<const TemperaturePoint*> sorted;
  sorted.reserve(points.size());
  for (const TemperaturePoint& p : points) sorted.push_back(&p);
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const TemperaturePoint* a, const TemperaturePoint* b) { return a->temperature_c < b->temperature_c; });
  const Interp ip = locate(sorted.size(), [&](std::size_t i) { return sorted[i]->temperature_c; }, temperature_c);
  return blend(sorted[ip.i0]->params, sorted[ip.i1]->params, ip.w);
}

SensorParams CalibrationSet::params_at(double temperature_c) const {
  SensorParams p = eol_params_at(temperature_c);
  add_online(p, online);
  return p;
}

double fast_atan2(double y, double x) noexcept {
  const double ax = std::fabs(x);
  const double ay = std::fabs(y);
  const bool swap = ay > ax;
  const double num = swap ? ax : ay;
  const double den = swap ? ay : ax;
  if (den == 0.0) return 0.0;
  const bool big = num > den * kTanPi8;
  const double u = big ? (num - den) / (num + den) : num / den;
  const double s = u * u;
  // Estrin's scheme: shorter dependency chain than Horner.
  const double s2 = s * s;
  const double p01 = kAtanC0 + kAtanC1 * s;
  const double p23 = kAtanC2 + kAtanC3 * s;
  const double p45 = kAtanC4 + kAtanC5 * s;
  const double p = p01 + s2 * (p23 + s2 * p45);
  double a = u * p + (big ? kPi4 : 0.0);
  a = swap ? kPi2 - a : a;
  a = x < 0.0 ? kPi - a : a;
  return y < 0.0 ? -a : a;
}

AngleSample Corrector::evaluate(double x, double y) const noexcept {
  const Coefficients& c = coef_;
  AngleSample out;
  if (!std::isfinite(x) || !std::isfinite(y)) return out;  // kInvalidInput, zeros
  const double x1 = (x - c.offset_x) * c.inv_amplitude_x;
  const double y1 = (y - c.offset_y) * c.inv_amplitude_y;
  const double x3 = x1 * c.inv_cos_shift - y1 * c.tan_shift;
  const double y3 = y1;
  const double r2 = x3 * x3 + y3 * y3;
  if (!std::isfinite(r2)) {  // overflow of huge inputs
    out.radius = std::numeric_limits<double>::infinity();
    out.status = SampleStatus::kRadiusHigh;
    return out;
  }
  const double r = std::sqrt(r2);
  const double psi = arctan_ == ArctanMethod::kFast ? fast_atan2(y3, x3) : std::atan2(y3, x3);
  double angle = psi - c.zero_rad;
  if (table_size_ > 0) {
    const double pos = (psi + kPi) * (static_cast<double>(table_size_) / (2.0 * kPi));
    std::size_t i = static_cast<std::size_t>(pos);
    if (i >= table_size_) i = table_size_ - 1;
    const double f = pos - static_cast<double>(i);
    const double* t0 = tables_.data() + c.table0 + i;
    const double* t1 = tables_.data() + c.table1 + i;
    const double c0 = t0[0] + f * (t0[1] - t0[0]);
    const double c1 = t1[0] + f * (t1[1] - t1[0]);
    angle += c0 + c.table_w * (c1 - c0);
  }
  if (angle > kPi) angle -= 2.0 * kPi;
  if (angle > kPi) angle -= 2.0 * kPi;
  if (angle <= -kPi) angle += 2.0 * kPi;
  if (angle <= -kPi) angle += 2.0 * kPi;
  out.angle_rad = angle;
  out.angle_deg = angle * kDegPerRad;
  out.radius = r;
  out.status = r < band_.min ? SampleStatus::kRadiusLow : (r > band_.max ? SampleStatus::kRadiusHigh : SampleStatus::kOk);
  return out;
}

Result<Corrector, CalibError> Corrector::create(const CalibrationSet& set, const CorrectorOptions& options) {
  if (set.points.empty()) return unexpected(CalibError{CalibStatus::kTooFewPoints, "calibration set has no points"});
  if (set.points.size() > kMaxTemperaturePoints)
    return unexpected(CalibError{CalibStatus::kInvalidInput, "calibration set has more than 16 temperature points"});
  if (!(set.radius_band.min >= 0.0 && set.radius_band.min < set.radius_band.max))
    return unexpected(CalibError{CalibStatus::kInvalidInput, "radius band must satisfy 0 <= min < max"});
  if (!std::isfinite(set.zero_offset_deg))
    return unexpected(CalibError{CalibStatus::kInvalidInput, "zero offset is not finite"});
  Corrector c;
  std::vector<TemperaturePoint> sorted = set.points;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const TemperaturePoint& a, const TemperaturePoint& b) { return a.temperature_c < b.temperature_c; });
  int top = 1;
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    if (!std::isfinite(sorted[i].temperature_c))
      return unexpected(CalibError{CalibStatus::kInvalidInput, "temperature of a point is not finite"});
    if (i > 0 && sorted[i].temperature_c == sorted[i - 1].temperature_c)
      return unexpected(CalibError{CalibStatus::kInvalidInput, "two points at the same temperature"});
    const CalibStatus st = validate(sorted[i].params);
    if (st != CalibStatus::kOk)
      return unexpected(CalibError{st, "invalid parameters at " + std::to_string(sorted[i].temperature_c) + " °C"});
    top = std::max(top, sorted[i].params.highest_harmonic());
  }
  c.table_size_ = set.harmonic_correction && top >= 2 ? std::max<std::size_t>(options.correction_table_size, 16) : 0;
  if (c.table_size_ > 0) c.tables_.assign(sorted.size() * (c.table_size_ + 1), 0.0);
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    c.points_[i].temperature_c = sorted[i].temperature_c;
    c.points_[i].params = sorted[i].params;
    if (c.table_size_ > 0) fill_table(sorted[i].params, c.table_size_, c.tables_.data() + i * (c.table_size_ + 1));
  }
  c.point_count_ = sorted.size();
  c.online_ = set.online;
  c.zero_offset_deg_ = set.zero_offset_deg;
  c.band_ = set.radius_band;
  c.arctan_ = options.arctan;
  c.cached_temperature_c_ = sorted.front().temperature_c;
  c.compute(c.cached_temperature_c_, c.coef_);
  return c;
}

double Corrector::table_temperature_c(double temperature_c) const noexcept {
  if (point_count_ == 0) return temperature_c;
  const double lo = points_[0].temperature_c, hi = points_[point_count_ - 1].temperature_c;
  if (!std::isfinite(temperature_c)) return lo;  // as locate(): NaN takes the first point
  return std::clamp(temperature_c, lo, hi);
}

SensorParams Corrector::params_at(double temperature_c) const noexcept {
  const Interp ip = locate(point_count_, [&](std::size_t i) { return points_[i].temperature_c; }, temperature_c);
  SensorParams p = blend(points_[ip.i0].params, points_[ip.i1].params, ip.w);
  add_online(p, online_);
  return p;
}

void Corrector::compute(double temperature_c, Coefficients& out) const noexcept {
  const Interp ip = locate(point_count_, [&](std::size_t i) { return points_[i].temperature_c; }, temperature_c);
  const SensorParams& a = points_[ip.i0].params;
  const SensorParams& b = points_[ip.i1].params;
  const double w = ip.w;
  double ox = lerp(a.offset_x, b.offset_x, w);
  double oy = lerp(a.offset_y, b.offset_y, w);
  double amx = lerp(a.amplitude_x, b.amplitude_x, w);
  double amy = lerp(a.amplitude_y, b.amplitude_y, w);
  const double phy = a.phase_y_deg + wrap_deg(b.phase_y_deg - a.phase_y_deg) * w;
  double shift = wrap_deg(a.phase_shift_deg()) + wrap_deg(b.phase_shift_deg() - a.phase_shift_deg()) * w;
  if (online_.valid) {
    ox += online_.d_offset_x;
    oy += online_.d_offset_y;
    amx += online_.d_amplitude_x;
    amy += online_.d_amplitude_y;
    shift += online_.d_phase_shift_deg;
  }
  const double shift_rad = shift * kRadPerDeg;
  out.offset_x = ox;
  out.offset_y = oy;
  out.inv_amplitude_x = 1.0 / amx;
  out.inv_amplitude_y = 1.0 / amy;
  out.tan_shift = std::tan(shift_rad);
  out.inv_cos_shift = 1.0 / std::cos(shift_rad);
  out.zero_rad = wrap_rad((phy + zero_offset_deg_) * kRadPerDeg);
  out.table0 = ip.i0 * (table_size_ + 1);
  out.table1 = ip.i1 * (table_size_ + 1);
  out.table_w = w;
}

void Corrector::prepare(double temperature_c) noexcept {
  if (temperature_c == cached_temperature_c_ || !std::isfinite(temperature_c)) return;
  cached_temperature_c_ = temperature_c;
  compute(temperature_c, coef_);
}

AngleSample Corrector::apply(double x, double y, double temperature_c) noexcept {
  prepare(temperature_c);
  return evaluate(x, y);
}

AngleSample Corrector::apply(double x, double y) noexcept {
  return evaluate(x, y);
}

void Corrector::set_online(const OnlineState& online) noexcept {
  online_ = online;
  compute(cached_temperature_c_, coef_);
}

void Corrector::set_zero_offset_deg(double zero_offset_deg) noexcept {
  if (!std::isfinite(zero_offset_deg)) return;
  zero_offset_deg_ = zero_offset_deg;
  compute(cached_temperature_c_, coef_);
}

void Corrector::set_radius_band(RadiusBand band) noexcept { band_ = band; }

}  // namespace anglegw::calib
