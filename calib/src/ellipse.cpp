// Conic algebra and the batch ellipse fits (conic least squares, Halíř–Flusser).
#include <anglegw/calib/design.hpp>
#include <anglegw/calib/ellipse.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace anglegw::calib {

namespace {
CalibError fail(CalibStatus s, std::string m) { return CalibError{s, std::move(m)}; }
}  // namespace

Result<SensorParams, CalibError> conic_to_params(const Conic& q, double phase_y_deg) {
  // Centre: ∇(A x² + B y² + C xy + D x + E y) = 0.
  const double det = 4.0 * q.a * q.b - q.c * q.c;
  if (!std::isfinite(det) || !(det > 0.0))
    return unexpected(fail(CalibStatus::kInvalidEllipse, "conic is not an ellipse (4AB − C² <= 0)"));
  const double x0 = (q.c * q.e - 2.0 * q.b * q.d) / det;
  const double y0 = (q.c * q.d - 2.0 * q.a * q.e) / det;
  // A x'² + B y'² + C x'y' = F' about the centre.
  const double f = 1.0 - (q.a * x0 * x0 + q.b * y0 * y0 + q.c * x0 * y0 + q.d * x0 + q.e * y0);
  if (!std::isfinite(f) || f == 0.0) return unexpected(fail(CalibStatus::kInvalidEllipse, "conic is degenerate"));
  const double a = q.a / f, b = q.b / f, c = q.c / f;
  if (!(a > 0.0) || !(b > 0.0)) return unexpected(fail(CalibStatus::kInvalidEllipse, "conic is an imaginary ellipse"));
  // (x'/Ax)² + (y'/Ay)² − 2 sin Δφ (x'/Ax)(y'/Ay) = cos² Δφ
  const double s = -c / (2.0 * std::sqrt(a * b));
  const double cos2 = 1.0 - s * s;
  if (!(cos2 > 0.0)) return unexpected(fail(CalibStatus::kInvalidEllipse, "conic is a degenerate ellipse"));
  SensorParams p;
  p.offset_x = x0;
  p.offset_y = y0;
  p.amplitude_x = 1.0 / std::sqrt(a * cos2);
  p.amplitude_y = 1.0 / std::sqrt(b * cos2);
  p.phase_y_deg = phase_y_deg;
  p.phase_x_deg = phase_y_deg - std::asin(s) * kDegPerRad;
  return p;
}

Conic params_to_conic(const SensorParams& p) noexcept {
  const double d = p.phase_shift_deg() * kRadPerDeg;
  const double s = std::sin(d), c2 = std::cos(d) * std::cos(d);
  const double a = 1.0 / (p.amplitude_x * p.amplitude_x * c2);
  const double b = 1.0 / (p.amplitude_y * p.amplitude_y * c2);
  const double c = -2.0 * s / (p.amplitude_x * p.amplitude_y * c2);
  const double ox = p.offset_x, oy = p.offset_y;
  const double k = 1.0 - (a * ox * ox + b * oy * oy + c * ox * oy);
  Conic q;
  q.a = a / k;
  q.b = b / k;
  q.c = c / k;
  q.d = (-2.0 * a * ox - c * oy) / k;
  q.e = (-2.0 * b * oy - c * ox) / k;
  return q;
}

namespace {

template <typename Sample>
AngleHistogram angles_on_impl(std::span<const Sample> samples, const SensorParams& p) {
  AngleHistogram h;
  const double d = p.phase_shift_deg() * kRadPerDeg;
  const double ts = std::tan(d), ic = 1.0 / std::cos(d);
  for (const Sample& s : samples) {
    const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
    h.add(std::atan2(y1, x1 * ic - y1 * ts) * kDegPerRad);
  }
  return h;
}

template <typename Sample>
double geometric_noise_sigma_impl(std::span<const Sample> samples, const SensorParams& p, std::size_t fitted_parameters) {
  if (samples.size() <= fitted_parameters) return 0.0;
  // F = x1² + y1² − 2·sinΔφ·x1·y1 − cos²Δφ = 0 on the ellipse; distance ≈ F/|∇F|.
  const double d = p.phase_shift_deg() * kRadPerDeg;
  const double s = std::sin(d), c2 = std::cos(d) * std::cos(d);
  double ss = 0.0;
  for (const Sample& q : samples) {
    const double x1 = (q.x - p.offset_x) / p.amplitude_x, y1 = (q.y - p.offset_y) / p.amplitude_y;
    const double f = x1 * x1 + y1 * y1 - 2.0 * s * x1 * y1 - c2;
    const double gx = 2.0 * (x1 - s * y1) / p.amplitude_x, gy = 2.0 * (y1 - s * x1) / p.amplitude_y;
    const double g2 = gx * gx + gy * gy;
    if (g2 > 0.0) ss += f * f / g2;
  }
  return std::sqrt(ss / static_cast<double>(samples.size() - fitted_parameters));
}

template <typename Sample>
Result<EllipseFit, CalibError> fit_ellipse_impl(std::span<const Sample> samples, const EllipseFitOptions& options) {
  const std::size_t n = samples.size();
  if (n < 5) return unexpected(fail(CalibStatus::kTooFewPoints, "an ellipse fit needs at least 5 samples"));
  double mx = 0.0, my = 0.0;
  for (const Sample& s : samples) {
    if (!std::isfinite(s.x) || !std::isfinite(s.y))
      return unexpected(fail(CalibStatus::kInvalidInput, "a sample is NaN or infinite"));
    if (std::fabs(s.x) > 1e15 || std::fabs(s.y) > 1e15)
      return unexpected(fail(CalibStatus::kInvalidInput, "a sample is out of range (|value| > 1e15)"));
    mx += s.x;
    my += s.y;
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double ss = 0.0;
  for (const Sample& s : samples) ss += (s.x - mx) * (s.x - mx) + (s.y - my) * (s.y - my);
  const double scale = std::sqrt(ss / static_cast<double>(n));
  if (!(scale > 0.0) || !(scale > 1e-12 * std::max(std::fabs(mx), std::fabs(my))))
    return unexpected(fail(CalibStatus::kDegenerate, "samples are constant"));
  const double inv = 1.0 / scale;

  EllipseFit out;
  out.sample_count = n;
  Conic q;
  if (options.method == EllipseMethod::kConicLeastSquares) {
    Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> rhs = Eigen::Matrix<double, 5, 1>::Zero();
    for (const Sample& s : samples) {
      const double u = (s.x - mx) * inv, v = (s.y - my) * inv;
      Eigen::Matrix<double, 5, 1> h;
      h << u * u, v * v, u * v, u, v;
      m.selfadjointView<Eigen::Upper>().rankUpdate(h);
      rhs += h;
    }
    m = m.selfadjointView<Eigen::Upper>();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(m, Eigen::EigenvaluesOnly);
    const double lo = es.eigenvalues()(0), hi = es.eigenvalues()(4);
    out.condition = lo > 0.0 ? hi / lo : INFINITY;
    if (!(out.condition < options.max_condition))
      return unexpected(fail(CalibStatus::kIllConditioned, "normal equations are singular or ill-conditioned"));
    const Eigen::Matrix<double, 5, 1> w = m.ldlt().solve(rhs);
    q = {w(0), w(1), w(2), w(3), w(4)};
  } else {
    // Halíř–Flusser: a u² + b uv + c v² + d u + e v + f = 0 with 4ac − b² = 1.
    Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(), s3 = Eigen::Matrix3d::Zero();
    for (const Sample& s : samples) {
      const double u = (s.x - mx) * inv, v = (s.y - my) * inv;
      const Eigen::Vector3d d1(u * u, u * v, v * v), d2(u, v, 1.0);
      s1 += d1 * d1.transpose();
      s2 += d1 * d2.transpose();
      s3 += d2 * d2.transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(s3);
    const double smin = svd.singularValues()(2);
    out.condition = smin > 0.0 ? svd.singularValues()(0) / smin : INFINITY;
    if (!(out.condition < options.max_condition))
      return unexpected(fail(CalibStatus::kIllConditioned, "scatter matrix is singular or ill-conditioned"));
    const Eigen::Matrix3d t = -s3.inverse() * s2.transpose();
    const Eigen::Matrix3d m = s1 + s2 * t;
    Eigen::Matrix3d mm;
    mm.row(0) = m.row(2) / 2.0;
    mm.row(1) = -m.row(1);
    mm.row(2) = m.row(0) / 2.0;
    const Eigen::EigenSolver<Eigen::Matrix3d> es(mm);
    int best = -1;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d v = es.eigenvectors().col(i).real();
      if (std::fabs(es.eigenvalues()(i).imag()) > 1e-9 * (1.0 + std::fabs(es.eigenvalues()(i).real()))) continue;
      if (4.0 * v(0) * v(2) - v(1) * v(1) > 0.0) best = i;
    }
    if (best < 0) return unexpected(fail(CalibStatus::kInvalidEllipse, "no ellipse-specific solution"));
    const Eigen::Vector3d a1 = es.eigenvectors().col(best).real();
    const Eigen::Vector3d a2 = t * a1;
    if (!(std::fabs(a2(2)) > 0.0)) return unexpected(fail(CalibStatus::kInvalidEllipse, "ellipse passes through the centroid"));
    const double k = -1.0 / a2(2);
    q = {a1(0) * k, a1(2) * k, a1(1) * k, a2(0) * k, a2(1) * k};
  }
  auto pu = conic_to_params(q, options.phase_y_deg);
  if (!pu) return unexpected(pu.error());
  SensorParams p = *pu;
  p.offset_x = mx + scale * p.offset_x;
  p.offset_y = my + scale * p.offset_y;
  p.amplitude_x *= scale;
  p.amplitude_y *= scale;
  if (validate(p) != CalibStatus::kOk)
    return unexpected(fail(CalibStatus::kInvalidEllipse, "fitted ellipse is not a valid sensor"));
  const AngleHistogram angles = angles_on_impl(samples, p);
  out.coverage_deg = angles.coverage_deg();
  out.distinct_angles = angles.distinct_angles();
  if (out.coverage_deg < options.min_coverage_deg) {
    char buf[120];
    std::snprintf(buf, sizeof buf, "samples cover %.1f° of the ellipse (need %.0f°)", out.coverage_deg,
                  options.min_coverage_deg);
    return unexpected(fail(CalibStatus::kInsufficientCoverage, buf));
  }
  // A few clusters of samples (a table that rested at 3 or 4 angles) leave the conic undetermined:
  // any fit through them is as good as another.
  if (out.distinct_angles < options.min_distinct_angles) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the samples lie at %zu distinct angles (1° apart) on the fitted ellipse; an ellipse needs at least "
                  "%zu (5 parameters and one to check them)",
                  out.distinct_angles, options.min_distinct_angles);
    return unexpected(fail(CalibStatus::kTooFewPoints, buf));
  }
  out.noise_sigma = geometric_noise_sigma_impl(samples, p, 5);
  const DesignBound unit = reference_free_design_bound(p, angles, 1.0);
  const double a = std::sqrt(p.amplitude_x * p.amplitude_y);
  out.design_factor = unit.determined ? unit.design_factor(1.0, a) : INFINITY;
  out.crb_arc_rms_deg = unit.arc_rms_rad * out.noise_sigma * kDegPerRad;
  out.crb_turn_rms_deg = unit.turn_rms_rad * out.noise_sigma * kDegPerRad;
  if (std::string why = design_refusal(out.design_factor, options.max_design_factor, out.distinct_angles,
                                       out.coverage_deg, "samples", "ellipse");
      !why.empty())
    return unexpected(fail(CalibStatus::kIllConditioned, std::move(why)));
  const double d = p.phase_shift_deg() * kRadPerDeg;
  const double ts = std::tan(d), ic = 1.0 / std::cos(d);
  double rr = 0.0;
  for (const Sample& s : samples) {
    const double x1 = (s.x - p.offset_x) / p.amplitude_x, y1 = (s.y - p.offset_y) / p.amplitude_y;
    const double x3 = x1 * ic - y1 * ts;
    const double e = std::sqrt(x3 * x3 + y1 * y1) - 1.0;
    rr += e * e;
  }
  out.residual_rms = std::sqrt(rr / static_cast<double>(n));
  out.params = p;
  return out;
}

}  // namespace

AngleHistogram angles_on(std::span<const XY> samples, const SensorParams& p) { return angles_on_impl(samples, p); }
AngleHistogram angles_on(std::span<const EolSample> samples, const SensorParams& p) { return angles_on_impl(samples, p); }
double coverage_deg(std::span<const XY> samples, const SensorParams& p) { return angles_on_impl(samples, p).coverage_deg(); }
double geometric_noise_sigma(std::span<const XY> samples, const SensorParams& p, std::size_t fitted_parameters) {
  return geometric_noise_sigma_impl(samples, p, fitted_parameters);
}
double geometric_noise_sigma(std::span<const EolSample> samples, const SensorParams& p, std::size_t fitted_parameters) {
  return geometric_noise_sigma_impl(samples, p, fitted_parameters);
}
Result<EllipseFit, CalibError> fit_ellipse(std::span<const XY> samples, const EllipseFitOptions& options) {
  return fit_ellipse_impl(samples, options);
}
Result<EllipseFit, CalibError> fit_ellipse(std::span<const EolSample> samples, const EllipseFitOptions& options) {
  return fit_ellipse_impl(samples, options);
}

}  // namespace anglegw::calib
