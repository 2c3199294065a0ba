#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/model.hpp>

#include <cmath>

namespace anglegw::calib {

int SensorParams::highest_harmonic() const noexcept {
  for (int h = kMaxHarmonicOrder; h >= 2; --h) {
    const HarmonicTerm& t = harmonics[static_cast<std::size_t>(h)];
    if (t.x_cos != 0.0 || t.x_sin != 0.0 || t.y_cos != 0.0 || t.y_sin != 0.0) return h;
  }
  return 1;
}

XY simulate_xy(const SensorParams& p, double theta_rad) noexcept {
  XY out;
  out.x = p.amplitude_x * std::cos(theta_rad + p.phase_x_deg * kRadPerDeg) + p.offset_x;
  out.y = p.amplitude_y * std::sin(theta_rad + p.phase_y_deg * kRadPerDeg) + p.offset_y;
  const int top = p.highest_harmonic();
  if (top >= 2) {
    const double c1 = std::cos(theta_rad);
    const double s1 = std::sin(theta_rad);
    double ck = c1;
    double sk = s1;
    for (int h = 2; h <= top; ++h) {
      const double cn = ck * c1 - sk * s1;
      const double sn = sk * c1 + ck * s1;
      ck = cn;
      sk = sn;
      const HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(h)];
      out.x += t.x_cos * ck + t.x_sin * sk;
      out.y += t.y_cos * ck + t.y_sin * sk;
    }
  }
  return out;
}

Error to_error(const CalibError& error) {
  return {error.status == CalibStatus::kIoError ? ErrorKind::kIo : ErrorKind::kBadData, error.message};
}

const char* to_string(CalibStatus status) noexcept {
  switch (status) {
    case CalibStatus::kOk: return "ok";
    case CalibStatus::kPending: return "pending";
    case CalibStatus::kTooFewPoints: return "too few points";
    case CalibStatus::kInsufficientCoverage: return "insufficient coverage";
    case CalibStatus::kBadSpacing: return "bad spacing";
    case CalibStatus::kInvalidInput: return "invalid input";
    case CalibStatus::kDegenerate: return "degenerate";
    case CalibStatus::kIllConditioned: return "ill-conditioned";
    case CalibStatus::kInvalidEllipse: return "invalid ellipse";
    case CalibStatus::kNotConverged: return "not converged";
    case CalibStatus::kOutOfBounds: return "out of bounds";
    case CalibStatus::kTemperatureUnstable: return "temperature unstable";
    case CalibStatus::kIoError: return "I/O error";
    case CalibStatus::kCorrupt: return "corrupt";
    case CalibStatus::kNotFound: return "not found";
  }
  return "unknown";
}

CalibStatus validate(const SensorParams& p) noexcept {
  const double v[] = {p.offset_x, p.offset_y, p.amplitude_x, p.amplitude_y, p.phase_x_deg, p.phase_y_deg};
  for (double d : v)
    if (!std::isfinite(d)) return CalibStatus::kInvalidInput;
  for (const HarmonicTerm& t : p.harmonics)
    if (!std::isfinite(t.x_cos) || !std::isfinite(t.x_sin) || !std::isfinite(t.y_cos) || !std::isfinite(t.y_sin))
      return CalibStatus::kInvalidInput;
  if (!(p.amplitude_x > 0.0) || !(p.amplitude_y > 0.0)) return CalibStatus::kDegenerate;
  if (std::fabs(p.phase_x_deg) > 360.0 || std::fabs(p.phase_y_deg) > 360.0) return CalibStatus::kInvalidInput;
  if (std::fabs(wrap_deg(p.phase_shift_deg())) >= 90.0) return CalibStatus::kDegenerate;
  return CalibStatus::kOk;
}

double wrap_deg(double a) noexcept {
  if (a > -180.0 && a <= 180.0) return a;
  double r = std::remainder(a, 360.0);  // [-180, 180]
  if (r <= -180.0) r += 360.0;
  return r;
}

double wrap_rad(double a) noexcept {
  if (a > -kPi && a <= kPi) return a;
  double r = std::remainder(a, 2.0 * kPi);
  if (r <= -kPi) r += 2.0 * kPi;
  return r;
}

double crb_reference_rad(double sigma, double amplitude, std::size_t n) noexcept {
  return std::sqrt(3.0) * sigma / (amplitude * std::sqrt(static_cast<double>(n)));
}
double crb_reference_no_constant_rad(double sigma, double amplitude, std::size_t n) noexcept {
  return std::sqrt(2.0) * sigma / (amplitude * std::sqrt(static_cast<double>(n)));
}
double crb_reference_free_rad(double sigma, double amplitude, std::size_t n) noexcept {
  return 2.0 * sigma / (amplitude * std::sqrt(static_cast<double>(n)));
}

std::vector<HarmonicInfo> harmonic_info(const SensorParams& params) {
  std::vector<HarmonicInfo> out;
  for (int h = 2; h <= kMaxHarmonicOrder; ++h) {
    const HarmonicTerm& t = params.harmonics[static_cast<std::size_t>(h)];
    if (t.x_cos == 0.0 && t.x_sin == 0.0 && t.y_cos == 0.0 && t.y_sin == 0.0) continue;
    HarmonicInfo i;
    i.order = h;
    // x_cos·cos hθ + x_sin·sin hθ = ax·cos(hθ + φ);  y_cos·cos hθ + y_sin·sin hθ = ay·sin(hθ + φ)
    i.amplitude_x = std::hypot(t.x_cos, t.x_sin);
    i.phase_x_deg = std::atan2(-t.x_sin, t.x_cos) * kDegPerRad;
    i.amplitude_y = std::hypot(t.y_cos, t.y_sin);
    i.phase_y_deg = std::atan2(t.y_cos, t.y_sin) * kDegPerRad;
    i.amplitude = std::sqrt(0.5 * (i.amplitude_x * i.amplitude_x + i.amplitude_y * i.amplitude_y));
    i.phase_deg = i.phase_x_deg;
    out.push_back(i);
  }
  return out;
}

}  // namespace anglegw::calib
