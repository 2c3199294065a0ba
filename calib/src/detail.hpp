#pragma once
// Internal helpers shared by apply.cpp and online.cpp: temperature interpolation and online deltas.
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/model.hpp>

#include <cstddef>

namespace anglegw::calib::detail {

struct Interp {
  std::size_t i0 = 0, i1 = 0;
  double w = 0.0;  // weight of i1
};

// Neighbours of t in an ascending table; clamps outside the range (and for NaN).
template <typename GetT>
Interp locate(std::size_t count, GetT temperature_of, double t) noexcept {
  Interp r;
  if (count <= 1 || !(t > temperature_of(0))) return r;
  if (t >= temperature_of(count - 1)) {
    r.i0 = r.i1 = count - 1;
    return r;
  }
  std::size_t k = 1;
  while (k < count - 1 && temperature_of(k) <= t) ++k;
  r.i0 = k - 1;
  r.i1 = k;
  const double t0 = temperature_of(k - 1);
  const double t1 = temperature_of(k);
  r.w = t1 > t0 ? (t - t0) / (t1 - t0) : 0.0;
  return r;
}

inline double lerp(double a, double b, double w) noexcept { return a + (b - a) * w; }

inline SensorParams blend(const SensorParams& a, const SensorParams& b, double w) noexcept {
  if (w == 0.0) return a;
  SensorParams p = a;
  p.offset_x = lerp(a.offset_x, b.offset_x, w);
  p.offset_y = lerp(a.offset_y, b.offset_y, w);
  p.amplitude_x = lerp(a.amplitude_x, b.amplitude_x, w);
  p.amplitude_y = lerp(a.amplitude_y, b.amplitude_y, w);
  p.phase_y_deg = a.phase_y_deg + wrap_deg(b.phase_y_deg - a.phase_y_deg) * w;
  const double shift = a.phase_shift_deg() + wrap_deg(b.phase_shift_deg() - a.phase_shift_deg()) * w;
  p.phase_x_deg = p.phase_y_deg - shift;
  for (std::size_t h = 0; h < p.harmonics.size(); ++h) {
    p.harmonics[h].x_cos = lerp(a.harmonics[h].x_cos, b.harmonics[h].x_cos, w);
    p.harmonics[h].x_sin = lerp(a.harmonics[h].x_sin, b.harmonics[h].x_sin, w);
    p.harmonics[h].y_cos = lerp(a.harmonics[h].y_cos, b.harmonics[h].y_cos, w);
    p.harmonics[h].y_sin = lerp(a.harmonics[h].y_sin, b.harmonics[h].y_sin, w);
  }
  return p;
}

inline void add_online(SensorParams& p, const OnlineState& o) noexcept {
  if (!o.valid) return;
  p.offset_x += o.d_offset_x;
  p.offset_y += o.d_offset_y;
  p.amplitude_x += o.d_amplitude_x;
  p.amplitude_y += o.d_amplitude_y;
  p.phase_x_deg -= o.d_phase_shift_deg;  // Δφ = φy − φx grows by d: φx shrinks, the zero φy stays
}

// Sorted fixed-size copy of a set's points; returns the count (at most kMaxTemperaturePoints).
std::size_t sorted_points(const CalibrationSet& set, std::array<TemperaturePoint, kMaxTemperaturePoints>& out);

inline SensorParams eol_at(const std::array<TemperaturePoint, kMaxTemperaturePoints>& pts, std::size_t count,
                           double t) noexcept {
  if (count == 0) return SensorParams{};
  const Interp ip = locate(count, [&](std::size_t i) { return pts[i].temperature_c; }, t);
  return blend(pts[ip.i0].params, pts[ip.i1].params, ip.w);
}

}  // namespace anglegw::calib::detail
