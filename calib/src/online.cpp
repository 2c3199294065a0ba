// Online (reference-free) estimators: the seed's min/max + 45/135/225/315° method, and sector-equalised
// recursive least squares on the Heydemann conic.
#include <anglegw/calib/ellipse.hpp>
#include <anglegw/calib/online.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "detail.hpp"

namespace anglegw::calib {

namespace {

struct Absolute {  // the observable parameters
  double ox, oy, ax, ay, shift_deg;
};

Absolute absolute_of(const SensorParams& p) {
  return {p.offset_x, p.offset_y, p.amplitude_x, p.amplitude_y, wrap_deg(p.phase_shift_deg())};
}

double clamp_step(double value, double previous, double limit) {
  return std::clamp(value, previous - limit, previous + limit);
}

// Turns a new absolute estimate into an accepted OnlineState: deviation bounds relative to EOL at
// temperature_c (reject), step bounds relative to the previous state (clamp), IIR blending.
CalibStatus accept(const Absolute& est, const SensorParams& eol, double temperature_c, const OnlineBounds& b,
                   double blend, double quality, OnlineState& state) {
  const double a = std::sqrt(eol.amplitude_x * eol.amplitude_y);
  const Absolute e = absolute_of(eol);
  const double dox = est.ox - e.ox, doy = est.oy - e.oy;
  const double dax = est.ax - e.ax, day = est.ay - e.ay;
  const double dsh = wrap_deg(est.shift_deg - e.shift_deg);
  if (std::fabs(dox) > b.max_offset_dev * a || std::fabs(doy) > b.max_offset_dev * a ||
      std::fabs(dax) > b.max_amplitude_dev * e.ax || std::fabs(day) > b.max_amplitude_dev * e.ay ||
      std::fabs(dsh) > b.max_phase_dev_deg)
    return CalibStatus::kOutOfBounds;
  OnlineState prev = state;
  if (!prev.valid) prev = OnlineState{};  // start from the EOL values
  OnlineState s = state;
  const double w = std::clamp(blend, 0.0, 1.0);
  s.d_offset_x = clamp_step(detail::lerp(prev.d_offset_x, dox, w), prev.d_offset_x, b.max_offset_step * a);
  s.d_offset_y = clamp_step(detail::lerp(prev.d_offset_y, doy, w), prev.d_offset_y, b.max_offset_step * a);
  s.d_amplitude_x =
      clamp_step(detail::lerp(prev.d_amplitude_x, dax, w), prev.d_amplitude_x, b.max_amplitude_step * e.ax);
  s.d_amplitude_y =
      clamp_step(detail::lerp(prev.d_amplitude_y, day, w), prev.d_amplitude_y, b.max_amplitude_step * e.ay);
  s.d_phase_shift_deg =
      clamp_step(detail::lerp(prev.d_phase_shift_deg, dsh, w), prev.d_phase_shift_deg, b.max_phase_step_deg);
  s.valid = true;
  s.temperature_c = temperature_c;
  s.quality = quality;
  s.updates = state.updates + 1;
  state = s;
  return CalibStatus::kOk;
}

// Re-expresses a delta taken at one temperature for the EOL set at another: the delta is kept as is.
SensorParams active(const std::array<TemperaturePoint, kMaxTemperaturePoints>& pts, std::size_t count, double t,
                    const OnlineState& s) {
  SensorParams p = detail::eol_at(pts, count, t);
  detail::add_online(p, s);
  return p;
}

constexpr double kQuadrants[4] = {45.0, 135.0, -135.0, -45.0};

}  // namespace

void detail::SectorMap::refresh(const std::array<TemperaturePoint, kMaxTemperaturePoints>& base,
                                std::size_t base_count, double t, const OnlineState& state) noexcept {
  if (current && temperature_c == t) return;
  const SensorParams p = active(base, base_count, t, state);
  const double dphi = wrap_deg(p.phase_shift_deg()) * kRadPerDeg;
  offset_x = p.offset_x;
  offset_y = p.offset_y;
  inv_amplitude_x = 1.0 / p.amplitude_x;
  inv_amplitude_y = 1.0 / p.amplitude_y;
  tan_shift = std::tan(dphi);
  inv_cos_shift = 1.0 / std::cos(dphi);
  temperature_c = t;
  current = true;
}

// ---------------------------------------------------------------------------------------- min/max

MinMaxEstimator::MinMaxEstimator(const CalibrationSet& base, const MinMaxOptions& options)
    : options_(options), state_(base.online) {
  base_count_ = detail::sorted_points(base, base_);
  if (base_count_ > 0) last_temperature_c_ = base_[0].temperature_c;
  start_window();
}

void MinMaxEstimator::start_window() noexcept {
  x_min_ = y_min_ = INFINITY;
  x_max_ = y_max_ = -INFINITY;
  t_min_ = INFINITY;
  t_max_ = -INFINITY;
  t_sum_ = 0.0;
  n_ = 0;
  m_sum_ = {};
  m_n_ = {};
  sector_mask_ = 0;
}

void MinMaxEstimator::reset() noexcept { start_window(); }

SensorParams MinMaxEstimator::params() const noexcept { return active(base_, base_count_, last_temperature_c_, state_); }

OnlineUpdate MinMaxEstimator::add(double x, double y, double temperature_c) noexcept {
  OnlineUpdate u;
  if (!std::isfinite(x) || !std::isfinite(y) || base_count_ == 0) {
    u.status = CalibStatus::kInvalidInput;
    return u;
  }
  if (std::isfinite(temperature_c)) last_temperature_c_ = temperature_c;
  const double t = last_temperature_c_;
  if (n_ > 0 && (std::max(t_max_, t) - std::min(t_min_, t) > options_.temperature_gate_c)) {
    start_window();
    u.status = CalibStatus::kTemperatureUnstable;
  }
  t_min_ = std::min(t_min_, t);
  t_max_ = std::max(t_max_, t);
  t_sum_ += t;
  ++n_;
  x_min_ = std::min(x_min_, x);
  x_max_ = std::max(x_max_, x);
  y_min_ = std::min(y_min_, y);
  y_max_ = std::max(y_max_, y);
  map_.refresh(base_, base_count_, t, state_);
  const double x1 = (x - map_.offset_x) * map_.inv_amplitude_x, y1 = (y - map_.offset_y) * map_.inv_amplitude_y;
  // Raw normalised angle (no orthogonality correction): M = |(x1, y1)| is extremal at exactly 45°, 135°, ...
  const double psi = fast_atan2(y1, x1) * kDegPerRad;
  const int sector = std::clamp(static_cast<int>((psi + 180.0) / 10.0), 0, 35);
  sector_mask_ |= std::uint64_t{1} << sector;
  for (std::size_t q = 0; q < 4; ++q) {
    if (std::fabs(wrap_deg(psi - kQuadrants[q])) <= options_.quadrant_window_deg) {
      m_sum_[q] += std::sqrt(x1 * x1 + y1 * y1);
      ++m_n_[q];
    }
  }
  constexpr std::uint64_t kAll = (std::uint64_t{1} << 36) - 1;
  u.coverage_deg = 10.0 * static_cast<double>(__builtin_popcountll(sector_mask_));
  if (sector_mask_ != kAll || m_n_[0] == 0 || m_n_[1] == 0 || m_n_[2] == 0 || m_n_[3] == 0) {
    return u;  // kPending, or kTemperatureUnstable when the window was just restarted
  }
  // A full turn: offsets and amplitudes from the extremes, Δφ from the quadrant magnitudes.
  const double m45 = 0.5 * (m_sum_[0] / m_n_[0] + m_sum_[2] / m_n_[2]);   // 45° and 225°
  const double m135 = 0.5 * (m_sum_[1] / m_n_[1] + m_sum_[3] / m_n_[3]);  // 135° and 315°
  Absolute est;
  est.ox = 0.5 * (x_max_ + x_min_);
  est.oy = 0.5 * (y_max_ + y_min_);
  est.ax = 0.5 * (x_max_ - x_min_);
  est.ay = 0.5 * (y_max_ - y_min_);
  est.shift_deg = 2.0 * std::atan2(m45 - m135, m45 + m135) * kDegPerRad;
  const double mismatch = 0.5 * (std::fabs(m_sum_[0] / m_n_[0] - m_sum_[2] / m_n_[2]) +
                                 std::fabs(m_sum_[1] / m_n_[1] - m_sum_[3] / m_n_[3]));
  const double quality = std::exp(-mismatch / 0.01);
  const double tmean = t_sum_ / static_cast<double>(n_);
  const SensorParams eol = detail::eol_at(base_, base_count_, tmean);
  u.status = accept(est, eol, tmean, options_.bounds, options_.blend, quality, state_);
  u.updated = u.status == CalibStatus::kOk;
  if (u.updated) map_.current = false;  // the state moved: the map follows
  u.quality = quality;
  start_window();
  return u;
}

// ---------------------------------------------------------------------------------------- RLS conic

RlsConicEstimator::RlsConicEstimator(const CalibrationSet& base, const RlsOptions& options)
    : options_(options), state_(base.online) {
  options_.sectors = std::clamp<std::size_t>(options_.sectors, 8, kMaxSectors);
  base_count_ = detail::sorted_points(base, base_);
  if (base_count_ > 0) {
    last_temperature_c_ = base_[0].temperature_c;
    const SensorParams& p = base_[0].params;
    norm_ox_ = p.offset_x;
    norm_oy_ = p.offset_y;
    norm_scale_ = std::sqrt(p.amplitude_x * p.amplitude_y);
    if (!(norm_scale_ > 0.0) || !std::isfinite(norm_scale_)) norm_scale_ = 1.0;
  }
  reset();
}

void RlsConicEstimator::reset() noexcept {
  for (Sector& s : sectors_) s = Sector{};
  fresh_sectors_ = 0;
  last_sector_ = kMaxSectors;
  t_n_ = 0;
  t_sum_ = 0.0;
}

void RlsConicEstimator::count_fresh_sectors() noexcept {
  fresh_sectors_ = 0;
  for (std::size_t i = 0; i < options_.sectors; ++i) fresh_sectors_ += sectors_[i].fresh ? 1 : 0;
}

SensorParams RlsConicEstimator::params() const noexcept {
  return active(base_, base_count_, last_temperature_c_, state_);
}

OnlineUpdate RlsConicEstimator::add(double x, double y, double temperature_c) noexcept {
  OnlineUpdate u;
  if (!std::isfinite(x) || !std::isfinite(y) || base_count_ == 0) {
    u.status = CalibStatus::kInvalidInput;
    return u;
  }
  if (std::isfinite(temperature_c)) last_temperature_c_ = temperature_c;
  const double t = last_temperature_c_;
  if (t_n_ > 0 && (std::max(t_max_, t) - std::min(t_min_, t) > options_.temperature_gate_c)) {
    reset();  // statistics from another temperature would mix: start again
    u.status = CalibStatus::kTemperatureUnstable;
  }
  if (t_n_ == 0) t_min_ = t_max_ = t;
  t_min_ = std::min(t_min_, t);
  t_max_ = std::max(t_max_, t);
  t_sum_ += t;
  ++t_n_;

  // Sector from the corrected angle with the active parameters.
  sector_map_.refresh(base_, base_count_, t, state_);
  const detail::SectorMap& map = sector_map_;
  const double x1 = (x - map.offset_x) * map.inv_amplitude_x, y1 = (y - map.offset_y) * map.inv_amplitude_y;
  const double x3 = x1 * map.inv_cos_shift - y1 * map.tan_shift;
  const double psi = fast_atan2(y1, x3);
  const std::size_t ns = options_.sectors;
  std::size_t k = static_cast<std::size_t>((psi + kPi) / (2.0 * kPi) * static_cast<double>(ns));
  if (k >= ns) k = ns - 1;
  Sector& s = sectors_[k];
  if (k != last_sector_) {
    // Arm every sector at least two away; entering an armed sector starts a new pass there.
    for (std::size_t i = 0; i < ns; ++i) {
      const std::size_t d = i > k ? i - k : k - i;
      if (std::min(d, ns - d) >= 2) sectors_[i].armed = true;
    }
    if (s.armed) {  // a new pass through this sector: forget the previous ones
      const double f = std::clamp(options_.forgetting, 0.0, 1.0);
      for (double& v : s.hh) v *= f;
      for (double& v : s.h) v *= f;
      s.w *= f;
      s.n = 0;
      s.armed = false;
    }
    last_sector_ = k;
  }
  const double uu = (x - norm_ox_) / norm_scale_, vv = (y - norm_oy_) / norm_scale_;
  const double h[5] = {uu * uu, vv * vv, uu * vv, uu, vv};
  std::size_t idx = 0;
  for (std::size_t i = 0; i < 5; ++i)
    for (std::size_t j = i; j < 5; ++j) s.hh[idx++] += h[i] * h[j];
  for (std::size_t i = 0; i < 5; ++i) s.h[i] += h[i];
  s.w += 1.0;
  ++s.n;
  if (!s.fresh && s.n >= options_.min_samples_per_sector) {
    s.fresh = true;
    ++fresh_sectors_;
  }

  u.coverage_deg = 360.0 * static_cast<double>(fresh_sectors_) / static_cast<double>(ns);
  if (u.coverage_deg + 1e-9 < options_.min_update_coverage_deg) {
    if (u.status != CalibStatus::kTemperatureUnstable) u.status = CalibStatus::kPending;
    return u;
  }
  const OnlineUpdate r = try_update();
  count_fresh_sectors();
  if (r.updated) sector_map_.current = false;  // the state moved: the sector map follows
  u.status = r.status;
  u.updated = r.updated;
  u.quality = r.quality;
  u.predicted_error_deg = r.predicted_error_deg;
  last_ = u;
  return u;
}

namespace {

struct ConicSolution {
  CalibStatus status = CalibStatus::kOk;
  Conic conic;
  double total = 0.0;   // weighted samples
  double radial = 0.0;  // radial residual RMS (relative)
};

}  // namespace

OnlineUpdate RlsConicEstimator::try_update() noexcept {
  OnlineUpdate u;
  const std::size_t ns = options_.sectors;
  // Arc with data: 360° minus the longest run of empty sectors (circular).
  std::size_t longest = 0, run = 0;
  for (std::size_t i = 0; i < 2 * ns; ++i) {
    if (sectors_[i % ns].w > 0.0) {
      run = 0;
    } else {
      run = std::min(run + 1, ns);
      longest = std::max(longest, run);
    }
  }
  u.coverage_deg = 360.0 * static_cast<double>(ns - longest) / static_cast<double>(ns);
  const double tmean = t_sum_ / static_cast<double>(t_n_);
  t_n_ = 0;
  t_sum_ = 0.0;
  if (u.coverage_deg < options_.min_coverage_deg) {
    for (Sector& s : sectors_) s.fresh = false;
    u.status = CalibStatus::kInsufficientCoverage;
    return u;
  }
  // No sector weighs more than the median sector: R = Σ S_s·f_s, b = Σ h_s·f_s, f_s = min(w_s, cap)/w_s.
  // Dwelling in one sector cannot wind up the fit, and a sector holding a few samples of a pass that
  // has just begun is not over-weighted (its samples count as much as anyone's).
  auto solve = [&](bool fresh_only) {
    ConicSolution r;
    std::array<double, kMaxSectors> ws{};
    std::size_t nw = 0;
    for (std::size_t k = 0; k < ns; ++k)
      if (sectors_[k].w > 0.0 && (!fresh_only || sectors_[k].fresh)) ws[nw++] = sectors_[k].w;
    if (nw < 5) {
      r.status = CalibStatus::kInsufficientCoverage;
      return r;
    }
    std::nth_element(ws.begin(), ws.begin() + static_cast<std::ptrdiff_t>(nw / 2),
                     ws.begin() + static_cast<std::ptrdiff_t>(nw));
    const double cap = ws[nw / 2];
    Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
    for (std::size_t k = 0; k < ns; ++k) {
      const Sector& s = sectors_[k];
      if (!(s.w > 0.0) || (fresh_only && !s.fresh)) continue;
      const double iw = std::min(s.w, cap) / s.w;
      std::size_t idx = 0;
      for (int i = 0; i < 5; ++i)
        for (int j = i; j < 5; ++j) {
          m(i, j) += s.hh[idx] * iw;
          m(j, i) = m(i, j);
          ++idx;
        }
      for (int i = 0; i < 5; ++i) b(i) += s.h[static_cast<std::size_t>(i)] * iw;
      r.total += std::min(s.w, cap);
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(m, Eigen::EigenvaluesOnly);
    const double lo = es.eigenvalues()(0), hi = es.eigenvalues()(4);
    if (!(lo > 0.0 && hi / lo < options_.max_condition)) {
      r.status = CalibStatus::kIllConditioned;
      return r;
    }
    const Eigen::Matrix<double, 5, 1> w = m.ldlt().solve(b);
    // Algebraic residual per weighted sample: wᵀRw − 2wᵀb + Σweights; the radial residual is about half.
    const double rss = std::max(0.0, w.dot(m * w) - 2.0 * w.dot(b) + r.total);
    r.radial = 0.5 * std::sqrt(rss / r.total);
    r.conic = {w(0), w(1), w(2), w(3), w(4)};
    return r;
  };
  auto to_absolute = [&](const ConicSolution& c, Absolute& est) {
    auto pu = conic_to_params(c.conic, 0.0);
    if (!pu) return false;
    est.ox = norm_ox_ + norm_scale_ * pu->offset_x;
    est.oy = norm_oy_ + norm_scale_ * pu->offset_y;
    est.ax = norm_scale_ * pu->amplitude_x;
    est.ay = norm_scale_ * pu->amplitude_y;
    est.shift_deg = wrap_deg(pu->phase_shift_deg());
    return std::isfinite(est.ox + est.oy + est.ax + est.ay + est.shift_deg) && std::fabs(est.shift_deg) < 90.0;
  };
  ConicSolution all = solve(false);
  Absolute est{};
  if (all.status != CalibStatus::kOk) {
    for (Sector& s : sectors_) s.fresh = false;
    u.status = all.status;
    return u;
  }
  if (!to_absolute(all, est)) {
    for (Sector& s : sectors_) s.fresh = false;
    u.status = CalibStatus::kInvalidEllipse;
    return u;
  }
  // Change detection: the sectors refreshed since the last update (>= 270°) alone give a second fit;
  // when it disagrees with the full fit by more than 6× its predicted error, the stale sectors hold
  // data from before a change (offset step, magnet shift): they are dropped.
  ConicSolution fresh = solve(true);
  Absolute fest{};
  if (fresh.status == CalibStatus::kOk && to_absolute(fresh, fest)) {
    const double a = std::sqrt(est.ax * est.ay);
    const double diff = std::max({std::fabs(fest.ox - est.ox) / a, std::fabs(fest.oy - est.oy) / a,
                                  std::fabs(fest.ax - est.ax) / a, std::fabs(fest.ay - est.ay) / a,
                                  std::fabs(fest.shift_deg - est.shift_deg) * kRadPerDeg});
    const double noise = 2.0 * fresh.radial / std::sqrt(fresh.total);
    if (diff > 6.0 * noise) {
      est = fest;
      all = fresh;
      for (Sector& s : sectors_)
        if (!s.fresh) s = Sector{};
    }
  }
  for (Sector& s : sectors_) s.fresh = false;
  u.predicted_error_deg = 2.0 * all.radial / std::sqrt(all.total) * kDegPerRad;
  u.quality = (u.coverage_deg / 360.0) * std::exp(-u.predicted_error_deg / 0.1);
  const SensorParams eol = detail::eol_at(base_, base_count_, tmean);
  u.status = accept(est, eol, tmean, options_.bounds, 1.0, u.quality, state_);
  u.updated = u.status == CalibStatus::kOk;
  return u;
}

}  // namespace anglegw::calib
