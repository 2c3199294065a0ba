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

// Whether an estimate is a sensor the model allows (from scratch: nothing else to judge it by).
bool inside(const Absolute& est, const OnlineEnvelope& e) {
  const double a = std::sqrt(est.ax * est.ay);
  const double ratio = est.ax / est.ay;
  return a > 0.0 && std::fabs(est.ox) <= e.max_offset * a && std::fabs(est.oy) <= e.max_offset * a &&
         ratio <= e.max_amplitude_ratio && ratio * e.max_amplitude_ratio >= 1.0 &&
         std::fabs(est.shift_deg) <= e.max_phase_shift_deg;
}

// Turns a new absolute estimate into an accepted OnlineState: deviation bounds relative to EOL at
// temperature_c (reject) or, from scratch, the model's envelope; step bounds relative to the
// previous state (clamp) except for the first estimate from scratch; IIR blending.
struct Acceptance {
  const OnlineBounds* bounds = nullptr;
  const OnlineEnvelope* envelope = nullptr;  // from scratch: judge by the envelope, not the EOL guess
  bool first = false;                        // from scratch, nothing accepted yet: take it as it is
  double blend = 1.0;
  double step_scale = 1.0;  // the step limits are per half turn of new data: its fraction since the last update
};
CalibStatus accept(const Absolute& est, const SensorParams& eol, double temperature_c, const Acceptance& how,
                   double quality, OnlineState& state) {
  const OnlineBounds& b = *how.bounds;
  const double a = std::sqrt(eol.amplitude_x * eol.amplitude_y);
  const Absolute e = absolute_of(eol);
  const double dox = est.ox - e.ox, doy = est.oy - e.oy;
  const double dax = est.ax - e.ax, day = est.ay - e.ay;
  const double dsh = wrap_deg(est.shift_deg - e.shift_deg);
  if (how.envelope != nullptr) {
    if (!inside(est, *how.envelope)) return CalibStatus::kOutOfBounds;
  } else if (std::fabs(dox) > b.max_offset_dev * a || std::fabs(doy) > b.max_offset_dev * a ||
             std::fabs(dax) > b.max_amplitude_dev * e.ax || std::fabs(day) > b.max_amplitude_dev * e.ay ||
             std::fabs(dsh) > b.max_phase_dev_deg) {
    return CalibStatus::kOutOfBounds;
  }
  OnlineState prev = state;
  if (!prev.valid) prev = OnlineState{};  // start from the EOL values
  OnlineState s = state;
  if (how.first) {
    s.d_offset_x = dox;
    s.d_offset_y = doy;
    s.d_amplitude_x = dax;
    s.d_amplitude_y = day;
    s.d_phase_shift_deg = dsh;
  } else {
    // Steps are limited relative to the sensor's amplitude now (from scratch the guess means nothing).
    const double ref_a = how.envelope != nullptr ? std::sqrt(est.ax * est.ay) : a;
    const double ref_ax = how.envelope != nullptr ? est.ax : e.ax, ref_ay = how.envelope != nullptr ? est.ay : e.ay;
    const double w = std::clamp(how.blend, 0.0, 1.0), k = std::clamp(how.step_scale, 0.0, 1.0);
    s.d_offset_x = clamp_step(detail::lerp(prev.d_offset_x, dox, w), prev.d_offset_x, k * b.max_offset_step * ref_a);
    s.d_offset_y = clamp_step(detail::lerp(prev.d_offset_y, doy, w), prev.d_offset_y, k * b.max_offset_step * ref_a);
    s.d_amplitude_x =
        clamp_step(detail::lerp(prev.d_amplitude_x, dax, w), prev.d_amplitude_x, k * b.max_amplitude_step * ref_ax);
    s.d_amplitude_y =
        clamp_step(detail::lerp(prev.d_amplitude_y, day, w), prev.d_amplitude_y, k * b.max_amplitude_step * ref_ay);
    s.d_phase_shift_deg =
        clamp_step(detail::lerp(prev.d_phase_shift_deg, dsh, w), prev.d_phase_shift_deg, k * b.max_phase_step_deg);
  }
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
  if (options_.from_scratch && !state_.valid) scratch_stage_ = 0;
  else scratch_stage_ = 2;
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
  // The frame the sample is sorted in: the active parameters, or from scratch the window's own
  // bounding box (stage 0) and then the first window's extremes (stage 1).
  if (scratch_stage_ == 0) {
    scratch_map_.offset_x = 0.5 * (x_max_ + x_min_);
    scratch_map_.offset_y = 0.5 * (y_max_ + y_min_);
    scratch_map_.inv_amplitude_x = x_max_ > x_min_ ? 2.0 / (x_max_ - x_min_) : 1.0;
    scratch_map_.inv_amplitude_y = y_max_ > y_min_ ? 2.0 / (y_max_ - y_min_) : 1.0;
  } else if (scratch_stage_ == 2) {
    map_.refresh(base_, base_count_, t, state_);
  }
  const detail::SectorMap& map = scratch_stage_ == 2 ? map_ : scratch_map_;
  const double x1 = (x - map.offset_x) * map.inv_amplitude_x, y1 = (y - map.offset_y) * map.inv_amplitude_y;
  // Raw normalised angle (no orthogonality correction): M = |(x1, y1)| is extremal at exactly 45°, 135°, ...
  const double psi = fast_atan2(y1, x1) * kDegPerRad;
  const int sector = std::clamp(static_cast<int>((psi + 180.0) / 10.0), 0, 35);
  sector_mask_ |= std::uint64_t{1} << sector;
  if (scratch_stage_ > 0) {
    // A sample near ψq is brought to ψq through the polar form of the normalised ellipse,
    // M(ψ)²·(1 − sin Δφ·sin 2ψ) = cos² Δφ, with the frame's Δφ: averaging M over the window
    // instead would shrink a large Δφ (0.15 % at 60°).
    const double sine = map.tan_shift / map.inv_cos_shift;
    const double m2 = x1 * x1 + y1 * y1;
    for (std::size_t q = 0; q < 4; ++q) {
      if (std::fabs(wrap_deg(psi - kQuadrants[q])) > options_.quadrant_window_deg || !(m2 > 0.0)) continue;
      const double at_q = q % 2 == 0 ? 1.0 : -1.0;  // sin 2ψq
      m_sum_[q] += std::sqrt(m2 * (1.0 - sine * 2.0 * x1 * y1 / m2) / (1.0 - sine * at_q));
      ++m_n_[q];
    }
  }
  constexpr std::uint64_t kAll = (std::uint64_t{1} << 36) - 1;
  u.coverage_deg = 10.0 * static_cast<double>(__builtin_popcountll(sector_mask_));
  if (sector_mask_ != kAll) return u;  // kPending, or kTemperatureUnstable when the window was just restarted
  if (scratch_stage_ == 0) {
    // A turn about the bounding box: its extremes are the first frame.
    scratch_stage_ = 1;
    scratch_map_.tan_shift = 0.0;
    scratch_map_.inv_cos_shift = 1.0;
    start_window();
    return u;
  }
  if (m_n_[0] == 0 || m_n_[1] == 0 || m_n_[2] == 0 || m_n_[3] == 0) return u;
  const double mismatch = 0.5 * (std::fabs(m_sum_[0] / m_n_[0] - m_sum_[2] / m_n_[2]) +
                                 std::fabs(m_sum_[1] / m_n_[1] - m_sum_[3] / m_n_[3]));
  return complete_window(mismatch);
}

OnlineUpdate MinMaxEstimator::complete_window(double mismatch) noexcept {
  OnlineUpdate u;
  u.coverage_deg = 360.0;
  // A full turn: offsets and amplitudes from the extremes, Δφ from the quadrant magnitudes.
  const double m45 = 0.5 * (m_sum_[0] / m_n_[0] + m_sum_[2] / m_n_[2]);   // 45° and 225°
  const double m135 = 0.5 * (m_sum_[1] / m_n_[1] + m_sum_[3] / m_n_[3]);  // 135° and 315°
  Absolute est;
  est.ox = 0.5 * (x_max_ + x_min_);
  est.oy = 0.5 * (y_max_ + y_min_);
  est.ax = 0.5 * (x_max_ - x_min_);
  est.ay = 0.5 * (y_max_ - y_min_);
  est.shift_deg = 2.0 * std::atan2(m45 - m135, m45 + m135) * kDegPerRad;
  const double quality = std::exp(-mismatch / 0.01);
  const double tmean = t_sum_ / static_cast<double>(n_);
  const SensorParams eol = detail::eol_at(base_, base_count_, tmean);
  Acceptance how;
  how.bounds = &options_.bounds;
  how.envelope = options_.from_scratch ? &options_.envelope : nullptr;
  how.first = scratch_stage_ == 1;
  how.blend = how.first ? 1.0 : options_.blend;
  u.status = accept(est, eol, tmean, how, quality, state_);
  u.updated = u.status == CalibStatus::kOk;
  if (u.updated) {
    map_.current = false;  // the state moved: the map follows
    scratch_stage_ = 2;
  } else if (scratch_stage_ == 1) {
    // Not accepted: the next window is sorted in this window's frame.
    scratch_map_.offset_x = est.ox;
    scratch_map_.offset_y = est.oy;
    scratch_map_.inv_amplitude_x = 1.0 / est.ax;
    scratch_map_.inv_amplitude_y = 1.0 / est.ay;
  }
  u.quality = quality;
  start_window();
  return u;
}

// ---------------------------------------------------------------------------------------- RLS conic

namespace {

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;

// The 6×6 moment matrix Σ z·zᵀ of z = (u², v², uv, u, v, 1) from a sector's statistics.
template <typename Sector>
Matrix6 moments(const Sector& s) {
  Matrix6 m;
  std::size_t idx = 0;
  for (int i = 0; i < 5; ++i)
    for (int j = i; j < 5; ++j) {
      m(i, j) = m(j, i) = s.hh[idx];
      ++idx;
    }
  for (int i = 0; i < 5; ++i) m(i, 5) = m(5, i) = s.h[static_cast<std::size_t>(i)];
  m(5, 5) = s.w;
  return m;
}

// z about a new origin (a, b): z' = S·z for u' = u − a, v' = v − b, so the moments become S·M·Sᵀ and
// the conic can be fitted about any centre without revisiting the samples. The "= 1" form of the
// Heydemann conic is best conditioned about the ellipse's centre, and breaks down when the origin
// comes near the curve (a sensor with large offsets normalised by a guess).
Matrix6 shift_of(double a, double b) {
  Matrix6 s = Matrix6::Zero();
  s(0, 0) = 1.0;
  s(0, 3) = -2.0 * a;
  s(0, 5) = a * a;
  s(1, 1) = 1.0;
  s(1, 4) = -2.0 * b;
  s(1, 5) = b * b;
  s(2, 2) = 1.0;
  s(2, 3) = -b;
  s(2, 4) = -a;
  s(2, 5) = a * b;
  s(3, 3) = 1.0;
  s(3, 5) = -a;
  s(4, 4) = 1.0;
  s(4, 5) = -b;
  s(5, 5) = 1.0;
  return s;
}

struct ConicSolution {
  CalibStatus status = CalibStatus::kOk;
  Conic conic;          // about (a, b)
  double total = 0.0;   // weighted samples
  double radial = 0.0;  // radial residual RMS (relative)
  double sigma_e = 0.0; // algebraic residual RMS
};

}  // namespace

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
  first_estimate_ = options_.from_scratch && !state_.valid;
  reset();
}

void RlsConicEstimator::reset() noexcept {
  for (Sector& s : sectors_) s = Sector{};
  fresh_sectors_ = 0;
  last_sector_ = kMaxSectors;
  t_n_ = 0;
  t_sum_ = 0.0;
  // Everything is to be learnt again: every pass is kept until the memory holds a turn.
  mode_ = first_estimate_ ? Mode::kAcquiring : Mode::kReacquiring;
  legacy_valid_ = false;
}

void RlsConicEstimator::count_fresh_sectors() noexcept {
  fresh_sectors_ = 0;
  for (std::size_t i = 0; i < options_.sectors; ++i) fresh_sectors_ += sectors_[i].fresh ? 1 : 0;
}

SensorParams RlsConicEstimator::params() const noexcept {
  return active(base_, base_count_, last_temperature_c_, state_);
}

std::size_t RlsConicEstimator::sector_of(double x, double y) const noexcept {
  double psi = 0.0;
  if (mode_ == Mode::kAcquiring) {
    // No estimate yet: the angle about the bounding box of what was seen (its centre is the
    // ellipse's, its half-widths the amplitudes, once a turn was seen; any Δφ).
    const double hx = 0.5 * (box_x_max_ - box_x_min_), hy = 0.5 * (box_y_max_ - box_y_min_);
    if (!(hx > 0.0) || !(hy > 0.0)) return 0;
    psi = fast_atan2((y - 0.5 * (box_y_max_ + box_y_min_)) / hy, (x - 0.5 * (box_x_max_ + box_x_min_)) / hx);
  } else {
    const detail::SectorMap& map = sector_map_;
    const double x1 = (x - map.offset_x) * map.inv_amplitude_x, y1 = (y - map.offset_y) * map.inv_amplitude_y;
    psi = fast_atan2(y1, x1 * map.inv_cos_shift - y1 * map.tan_shift);
  }
  const std::size_t ns = options_.sectors;
  const auto k = static_cast<std::size_t>((psi + kPi) / (2.0 * kPi) * static_cast<double>(ns));
  return k >= ns ? ns - 1 : k;
}

void RlsConicEstimator::extend_trail(double x, double y) noexcept {
  const double step = 0.01 * std::hypot(box_x_max_ - box_x_min_, box_y_max_ - box_y_min_);
  if (std::isfinite(trail_x_) && std::hypot(x - trail_x_, y - trail_y_) < step) return;
  trail_x_ = x;
  trail_y_ = y;
  trail_[2 * trail_next_] = static_cast<float>(x);
  trail_[2 * trail_next_ + 1] = static_cast<float>(y);
  trail_next_ = (trail_next_ + 1) % kTrail;
  trail_count_ = std::min(trail_count_ + 1, kTrail);
}

bool RlsConicEstimator::trail_all_around(double ox, double oy, double ax, double ay, double shift_deg) const noexcept {
  const double d = shift_deg * kRadPerDeg, ts = std::tan(d), ic = 1.0 / std::cos(d);
  std::uint64_t mask = 0;
  for (std::size_t i = 0; i < trail_count_; ++i) {
    const double x1 = (trail_[2 * i] - ox) / ax, y1 = (trail_[2 * i + 1] - oy) / ay;
    const double psi = fast_atan2(y1, x1 * ic - y1 * ts) * kDegPerRad;
    mask |= std::uint64_t{1} << std::clamp(static_cast<int>((psi + 180.0) / 10.0), 0, 35);
  }
  return mask == (std::uint64_t{1} << 36) - 1;
}

void RlsConicEstimator::restart_from(std::size_t sector) noexcept {
  // The memory predates the change, the pass that showed it too (it began before): all of it goes.
  for (std::size_t i = 0; i < options_.sectors; ++i) {
    const bool armed = i != sector && sectors_[i].armed;
    sectors_[i] = Sector{};
    sectors_[i].armed = armed;
  }
  fresh_sectors_ = 0;
  mode_ = Mode::kReacquiring;
  legacy_valid_ = false;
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
  if (mode_ == Mode::kAcquiring) {
    box_x_min_ = std::min(box_x_min_, x);
    box_x_max_ = std::max(box_x_max_, x);
    box_y_min_ = std::min(box_y_min_, y);
    box_y_max_ = std::max(box_y_max_, y);
    extend_trail(x, y);
  } else {
    sector_map_.refresh(base_, base_count_, t, state_);
  }
  const std::size_t ns = options_.sectors;
  const std::size_t k = sector_of(x, y);
  Sector& s = sectors_[k];
  const double uu = (x - norm_ox_) / norm_scale_, vv = (y - norm_oy_) / norm_scale_;
  bool entered = false;
  if (k != last_sector_) {
    // Arm every sector at least two away; entering an armed sector starts a new pass there.
    for (std::size_t i = 0; i < ns; ++i) {
      const std::size_t d = i > k ? i - k : k - i;
      if (std::min(d, ns - d) >= 2) sectors_[i].armed = true;
    }
    if (s.armed) {
      // What the previous passes say under the last model, for the change test of this pass.
      s.old_w = 0.0;
      if (model_.valid && s.w > 0.0) {
        const Vector6 z = shift_of(model_.a, model_.b) * moments(s).col(5);
        double sum = -z(5);
        for (int i = 0; i < 5; ++i) sum += model_.w[static_cast<std::size_t>(i)] * z(i);
        s.old_mean_e = sum / s.w;
        s.old_w = s.w;
      }
      // A new pass forgets the previous ones, except while (re)learning: then every pass counts.
      const double f = mode_ == Mode::kTracking ? std::clamp(options_.forgetting, 0.0, 1.0) : 1.0;
      for (double& v : s.hh) v *= f;
      for (double& v : s.h) v *= f;
      s.w *= f;
      s.n = 0;
      s.sum_e = 0.0;
      s.armed = false;
      entered = true;  // updates are tried when a pass begins (not on jitter across a sector boundary)
      ++passes_since_accept_;
    }
    last_sector_ = k;
  }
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
  // Change: this pass's mean residual against the previous passes' (both under the last model, so
  // what the conic cannot model, harmonics, cancels).
  if (mode_ == Mode::kTracking && model_.valid && options_.change_sigma > 0.0) {
    s.sum_e += model_.residual(uu, vv);
    const double n_new = static_cast<double>(s.n), n_min = static_cast<double>(options_.change_min_samples);
    if (s.old_w >= n_min && n_new >= n_min) {
      const double diff = s.sum_e / n_new - s.old_mean_e;
      const double se = model_.sigma_e * std::sqrt(1.0 / n_new + 1.0 / s.old_w);
      if (std::fabs(diff) > options_.change_sigma * std::max(se, 1e-12)) {
        restart_from(k);
        u.change_detected = true;
      }
    }
  }

  const double fresh_deg = 360.0 * static_cast<double>(fresh_sectors_) / static_cast<double>(ns);
  u.coverage_deg = fresh_deg;
  bool attempt = false;
  if (mode_ == Mode::kTracking) {
    attempt = entered && fresh_deg + 1e-9 >= options_.min_update_coverage_deg;
  } else if (entered) {
    std::size_t with_data = 0;
    for (std::size_t i = 0; i < ns; ++i) with_data += sectors_[i].w > 0.0 ? 1 : 0;
    u.coverage_deg = 360.0 * static_cast<double>(with_data) / static_cast<double>(ns);
    attempt = u.coverage_deg + 1e-9 >= options_.first_update_coverage_deg;
  }
  if (!attempt) {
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
  if (!u.change_detected) u.coverage_deg = r.coverage_deg;
  last_ = u;
  return u;
}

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
  u.coverage_deg = legacy_valid_ ? 360.0 : 360.0 * static_cast<double>(ns - longest) / static_cast<double>(ns);
  const double tmean = t_n_ > 0 ? t_sum_ / static_cast<double>(t_n_) : last_temperature_c_;
  const auto finish = [&](CalibStatus status) {
    if (mode_ == Mode::kTracking)
      for (Sector& s : sectors_) s.fresh = false;
    u.status = status;
    return u;
  };
  if (u.coverage_deg < options_.min_coverage_deg) return finish(CalibStatus::kInsufficientCoverage);
  // The fit's centre: the bounding box's while acquiring, else the active parameters' offsets.
  double a = 0.0, b = 0.0;
  if (mode_ == Mode::kAcquiring) {
    a = (0.5 * (box_x_max_ + box_x_min_) - norm_ox_) / norm_scale_;
    b = (0.5 * (box_y_max_ + box_y_min_) - norm_oy_) / norm_scale_;
  } else {
    a = (sector_map_.offset_x - norm_ox_) / norm_scale_;
    b = (sector_map_.offset_y - norm_oy_) / norm_scale_;
  }
  // No sector weighs more than the median sector: M = Σ M_s·f_s, f_s = min(w_s, cap)/w_s. Dwelling in
  // one sector cannot wind up the fit, and a sector holding a few samples of a pass that has just
  // begun is not over-weighted (its samples count as much as anyone's).
  ConicSolution sol;
  Matrix6 fitted = Matrix6::Zero();
  {
    std::array<double, kMaxSectors> ws{};
    std::size_t nw = 0;
    for (std::size_t k = 0; k < ns; ++k)
      if (sectors_[k].w > 0.0) ws[nw++] = sectors_[k].w;
    if (nw < 5 && !legacy_valid_) return finish(CalibStatus::kInsufficientCoverage);
    double cap = 0.0;
    if (nw > 0) {
      std::nth_element(ws.begin(), ws.begin() + static_cast<std::ptrdiff_t>(nw / 2),
                       ws.begin() + static_cast<std::ptrdiff_t>(nw));
      // While acquiring, the bounding box's sectors are unequal slices of the turn: a looser cap.
      cap = ws[nw / 2] * (mode_ == Mode::kAcquiring ? 4.0 : 1.0);
    }
    Matrix6 m = Matrix6::Zero();
    for (std::size_t k = 0; k < ns; ++k) {
      const Sector& s = sectors_[k];
      if (!(s.w > 0.0)) continue;
      m += moments(s) * (std::min(s.w, cap) / s.w);
    }
    if (legacy_valid_) {
      std::size_t idx = 0;
      for (int i = 0; i < 6; ++i)
        for (int j = i; j < 6; ++j) {
          m(i, j) += legacy_[idx];
          if (i != j) m(j, i) += legacy_[idx];
          ++idx;
        }
    }
    fitted = m;
    const Matrix6 shift = shift_of(a, b);
    const Matrix6 mc = shift * m * shift.transpose();
    const Eigen::Matrix<double, 5, 5> r = mc.topLeftCorner<5, 5>();
    const Eigen::Matrix<double, 5, 1> rhs = mc.topRightCorner<5, 1>();
    sol.total = mc(5, 5);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(r, Eigen::EigenvaluesOnly);
    const double lo = es.eigenvalues()(0), hi = es.eigenvalues()(4);
    if (!(lo > 0.0 && hi / lo < options_.max_condition)) return finish(CalibStatus::kIllConditioned);
    const Eigen::Matrix<double, 5, 1> w = r.ldlt().solve(rhs);
    // Algebraic residual per weighted sample: wᵀRw − 2wᵀb + Σweights; the radial residual is about half.
    const double rss = std::max(0.0, w.dot(r * w) - 2.0 * w.dot(rhs) + sol.total);
    sol.sigma_e = std::sqrt(rss / sol.total);
    sol.radial = 0.5 * sol.sigma_e;
    sol.conic = {w(0), w(1), w(2), w(3), w(4)};
  }
  auto pu = conic_to_params(sol.conic, 0.0);
  Absolute est{};
  if (pu) {
    est.ox = norm_ox_ + norm_scale_ * (a + pu->offset_x);
    est.oy = norm_oy_ + norm_scale_ * (b + pu->offset_y);
    est.ax = norm_scale_ * pu->amplitude_x;
    est.ay = norm_scale_ * pu->amplitude_y;
    est.shift_deg = wrap_deg(pu->phase_shift_deg());
  }
  if (!pu || !std::isfinite(est.ox + est.oy + est.ax + est.ay + est.shift_deg) || !(std::fabs(est.shift_deg) < 90.0))
    return finish(CalibStatus::kInvalidEllipse);
  // From scratch, the first estimate must see a full turn on its own ellipse (the sectors of the first
  // turn were sorted in a frame that was still growing).
  if (mode_ == Mode::kAcquiring && !trail_all_around(est.ox, est.oy, est.ax, est.ay, est.shift_deg))
    return finish(CalibStatus::kInsufficientCoverage);
  for (Sector& s : sectors_) s.fresh = false;
  u.predicted_error_deg = 2.0 * sol.radial / std::sqrt(sol.total) * kDegPerRad;
  u.quality = (u.coverage_deg / 360.0) * std::exp(-u.predicted_error_deg / 0.1);
  const SensorParams eol = detail::eol_at(base_, base_count_, tmean);
  Acceptance how;
  how.bounds = &options_.bounds;
  how.envelope = options_.from_scratch ? &options_.envelope : nullptr;
  how.first = first_estimate_;
  how.step_scale = 2.0 * static_cast<double>(passes_since_accept_) / static_cast<double>(ns);  // a full step per half turn
  u.status = accept(est, eol, tmean, how, u.quality, state_);
  u.updated = u.status == CalibStatus::kOk;
  if (u.updated) {
    t_n_ = 0;
    t_sum_ = 0.0;
    first_estimate_ = false;
    passes_since_accept_ = 0;
    model_.valid = true;
    model_.w = {sol.conic.a, sol.conic.b, sol.conic.c, sol.conic.d, sol.conic.e};
    model_.a = a;
    model_.b = b;
    model_.sigma_e = sol.sigma_e;
    if (mode_ == Mode::kAcquiring) {
      // The sectors were sorted in the bounding box's frame: their sum carries on as one block, and
      // the sectors start again in the estimate's frame.
      std::size_t idx = 0;
      for (int i = 0; i < 6; ++i)
        for (int j = i; j < 6; ++j) legacy_[idx++] = fitted(i, j);
      legacy_valid_ = true;
      for (Sector& s : sectors_) s = Sector{};
      fresh_sectors_ = 0;
      mode_ = Mode::kTracking;
    } else if (u.coverage_deg >= 360.0 - 1e-9) {
      // Learnt: from now on a new pass replaces a sector's memory.
      mode_ = Mode::kTracking;
    }
  }
  if (legacy_valid_) {
    std::size_t with_data = 0;
    for (std::size_t k = 0; k < ns; ++k) with_data += sectors_[k].w > 0.0 ? 1 : 0;
    if (with_data == ns) legacy_valid_ = false;  // the estimate's own sectors hold a turn
  }
  return u;
}

}  // namespace anglegw::calib
