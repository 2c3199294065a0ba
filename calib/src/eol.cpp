// EOL estimators with reference angles: Levenberg–Marquardt (any spacing) and DFT (one equally spaced turn).
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/eol.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace anglegw::calib {

namespace {

constexpr double kMaxAbsInput = 1e15;

CalibError fail(CalibStatus s, std::string m) { return CalibError{s, std::move(m)}; }

// Finite and within a sane magnitude; returns the data scale (max |x|, |y|).
bool check_finite(std::span<const EolSample> samples, double& scale, std::string& why) {
  scale = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const EolSample& s = samples[i];
    if (!std::isfinite(s.reference_deg) || !std::isfinite(s.x) || !std::isfinite(s.y)) {
      why = "sample " + std::to_string(i) + " is NaN or infinite";
      return false;
    }
    if (std::fabs(s.x) > kMaxAbsInput || std::fabs(s.y) > kMaxAbsInput || std::fabs(s.reference_deg) > 1e9) {
      why = "sample " + std::to_string(i) + " is out of range (|value| > 1e15)";
      return false;
    }
    scale = std::max({scale, std::fabs(s.x), std::fabs(s.y)});
  }
  return true;
}

// 360° minus the largest gap between the sorted reference angles (mod 360°).
double reference_coverage_deg(std::span<const EolSample> samples) {
  std::vector<double> a;
  a.reserve(samples.size());
  for (const EolSample& s : samples) {
    double v = std::fmod(s.reference_deg, 360.0);
    if (v < 0.0) v += 360.0;
    a.push_back(v);
  }
  std::sort(a.begin(), a.end());
  if (a.empty()) return 0.0;
  double gap = a.front() + 360.0 - a.back();
  for (std::size_t i = 1; i < a.size(); ++i) gap = std::max(gap, a[i] - a[i - 1]);
  return 360.0 - gap;
}

void normalise_phases(SensorParams& p) {
  if (p.amplitude_x < 0.0) {
    p.amplitude_x = -p.amplitude_x;
    p.phase_x_deg += 180.0;
  }
  if (p.amplitude_y < 0.0) {
    p.amplitude_y = -p.amplitude_y;
    p.phase_y_deg += 180.0;
  }
  const double shift = wrap_deg(p.phase_y_deg - p.phase_x_deg);
  p.phase_y_deg = wrap_deg(p.phase_y_deg);
  p.phase_x_deg = p.phase_y_deg - shift;
}

// Angle error of the calibrated output at the samples (harmonic correction included).
void angle_errors(std::span<const EolSample> samples, EolResult& r) {
  CalibrationSet set;
  set.points.push_back({25.0, r.params});
  set.radius_band = {0.0, 1e300};
  auto corrector = Corrector::create(set);
  if (!corrector) return;
  double sum = 0.0, peak = 0.0;
  for (const EolSample& s : samples) {
    const AngleSample a = corrector->apply(s.x, s.y);
    const double e = std::fabs(wrap_deg(a.angle_deg - s.reference_deg));
    sum += e * e;
    peak = std::max(peak, e);
  }
  r.angle_error_rms_deg = std::sqrt(sum / static_cast<double>(samples.size()));
  r.angle_error_peak_deg = peak;
}

std::string format(const char* fmt, double a, double b = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}

// Model of one sample with parameter vector p (scaled units) and its Jacobian rows.
struct Model {
  int order;  // K
  [[nodiscard]] int size() const { return 6 + 4 * (order - 1); }
  void eval(const Eigen::VectorXd& p, double theta, double& mx, double& my, double* jx, double* jy) const {
    const double cx = std::cos(theta + p(4)), sx = std::sin(theta + p(4));
    const double cy = std::cos(theta + p(5)), sy = std::sin(theta + p(5));
    mx = p(0) + p(2) * cx;
    my = p(1) + p(3) * sy;
    const int n = size();
    for (int i = 0; i < n; ++i) jx[i] = jy[i] = 0.0;
    jx[0] = 1.0;
    jx[2] = cx;
    jx[4] = -p(2) * sx;
    jy[1] = 1.0;
    jy[3] = sy;
    jy[5] = p(3) * cy;
    for (int h = 2; h <= order; ++h) {
      const double ch = std::cos(h * theta), sh = std::sin(h * theta);
      const int b = 6 + 4 * (h - 2);
      mx += p(b) * ch + p(b + 1) * sh;
      my += p(b + 2) * ch + p(b + 3) * sh;
      jx[b] = ch;
      jx[b + 1] = sh;
      jy[b + 2] = ch;
      jy[b + 3] = sh;
    }
  }
};

}  // namespace

Result<EolResult, CalibError> fit_nllsq(std::span<const EolSample> samples, const NllsqOptions& options) {
  const int order = options.harmonic_order;
  if (order < 1 || order > kMaxHarmonicOrder)
    return unexpected(fail(CalibStatus::kInvalidInput, "harmonic order must be 1.." + std::to_string(kMaxHarmonicOrder)));
  const std::size_t need = std::max<std::size_t>(6, static_cast<std::size_t>(2 * order + 2));
  if (samples.size() < need)
    return unexpected(fail(CalibStatus::kTooFewPoints, "NLLSQ needs at least " + std::to_string(need) +
                                                           " samples, got " + std::to_string(samples.size())));
  double scale = 0.0;
  std::string why;
  if (!check_finite(samples, scale, why)) return unexpected(fail(CalibStatus::kInvalidInput, why));
  if (!(scale > 0.0)) return unexpected(fail(CalibStatus::kDegenerate, "all samples are zero"));
  const double cov = reference_coverage_deg(samples);
  if (cov < options.min_coverage_deg)
    return unexpected(fail(CalibStatus::kInsufficientCoverage,
                           format("reference angles cover %.1f° (need %.0f°)", cov, options.min_coverage_deg)));

  const Model model{order};
  const int np = model.size();
  const int n = static_cast<int>(samples.size());
  const double inv_scale = 1.0 / scale;

  // Initial guess: the model is linear in (O, A·cos φ, A·sin φ, harmonics): solve it exactly.
  Eigen::MatrixXd g(n, 2 * order + 1);
  Eigen::VectorXd bx(n), by(n);
  for (int i = 0; i < n; ++i) {
    const double t = samples[static_cast<std::size_t>(i)].reference_deg * kRadPerDeg;
    g(i, 0) = 1.0;
    for (int h = 1; h <= order; ++h) {
      g(i, 2 * h - 1) = std::cos(h * t);
      g(i, 2 * h) = std::sin(h * t);
    }
    bx(i) = samples[static_cast<std::size_t>(i)].x * inv_scale;
    by(i) = samples[static_cast<std::size_t>(i)].y * inv_scale;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(g);
  if (qr.rank() < g.cols())
    return unexpected(fail(CalibStatus::kDegenerate, "reference angles do not determine the model (rank deficient)"));
  const Eigen::VectorXd lx = qr.solve(bx), ly = qr.solve(by);
  Eigen::VectorXd p(np);
  // x = Ox + a cos θ + b sin θ, a = Ax cos φx, b = −Ax sin φx;  y = Oy + c cos θ + d sin θ, c = Ay sin φy, d = Ay cos φy
  p(0) = lx(0);
  p(1) = ly(0);
  p(2) = std::hypot(lx(1), lx(2));
  p(3) = std::hypot(ly(1), ly(2));
  p(4) = std::atan2(-lx(2), lx(1));
  p(5) = std::atan2(ly(1), ly(2));
  for (int h = 2; h <= order; ++h) {
    const int b = 6 + 4 * (h - 2);
    p(b) = lx(2 * h - 1);
    p(b + 1) = lx(2 * h);
    p(b + 2) = ly(2 * h - 1);
    p(b + 3) = ly(2 * h);
  }
  if (!(p(2) > 1e-9) || !(p(3) > 1e-9))
    return unexpected(fail(CalibStatus::kDegenerate, "a signal has no sinusoidal component (constant samples?)"));

  std::vector<double> jx(static_cast<std::size_t>(np)), jy(static_cast<std::size_t>(np));
  auto build = [&](const Eigen::VectorXd& q, Eigen::MatrixXd& jtj, Eigen::VectorXd& jtr, double& rss, double& peak) {
    jtj.setZero(np, np);
    jtr.setZero(np);
    rss = 0.0;
    peak = 0.0;
    Eigen::Map<Eigen::VectorXd> vx(jx.data(), np), vy(jy.data(), np);
    for (int i = 0; i < n; ++i) {
      const double t = samples[static_cast<std::size_t>(i)].reference_deg * kRadPerDeg;
      double mx = 0.0, my = 0.0;
      model.eval(q, t, mx, my, jx.data(), jy.data());
      const double rx = bx(i) - mx, ry = by(i) - my;
      jtj.selfadjointView<Eigen::Upper>().rankUpdate(vx);
      jtj.selfadjointView<Eigen::Upper>().rankUpdate(vy);
      jtr += vx * rx + vy * ry;
      rss += rx * rx + ry * ry;
      peak = std::max({peak, std::fabs(rx), std::fabs(ry)});
    }
    jtj = jtj.selfadjointView<Eigen::Upper>();
  };

  Eigen::MatrixXd jtj;
  Eigen::VectorXd jtr;
  double rss = 0.0, peak = 0.0;
  build(p, jtj, jtr, rss, peak);
  double lambda = 1e-3;
  int it = 0;
  bool converged = false;
  for (; it < options.max_iterations; ++it) {
    Eigen::MatrixXd a = jtj;
    a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-12);
    const Eigen::VectorXd step = a.ldlt().solve(jtr);
    const Eigen::VectorXd q = p + step;
    Eigen::MatrixXd jtj2;
    Eigen::VectorXd jtr2;
    double rss2 = 0.0, peak2 = 0.0;
    build(q, jtj2, jtr2, rss2, peak2);
    if (std::isfinite(rss2) && rss2 <= rss) {
      const double drop = rss - rss2;
      p = q;
      jtj = std::move(jtj2);
      jtr = std::move(jtr2);
      rss = rss2;
      peak = peak2;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (step.norm() <= options.tolerance * (p.norm() + options.tolerance) || drop <= options.tolerance * rss) {
        converged = true;
        ++it;
        break;
      }
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) {
        converged = step.norm() <= 1e-9 * p.norm();  // at the minimum: no step decreases the cost
        break;
      }
    }
  }
  if (!converged) return unexpected(fail(CalibStatus::kNotConverged, "Levenberg–Marquardt did not converge"));

  EolResult r;
  r.method = "nllsq";
  r.sample_count = samples.size();
  r.harmonic_order = order;
  r.iterations = it;
  SensorParams& sp = r.params;
  sp.offset_x = p(0) * scale;
  sp.offset_y = p(1) * scale;
  sp.amplitude_x = p(2) * scale;
  sp.amplitude_y = p(3) * scale;
  sp.phase_x_deg = p(4) * kDegPerRad;
  sp.phase_y_deg = p(5) * kDegPerRad;
  for (int h = 2; h <= order; ++h) {
    const int b = 6 + 4 * (h - 2);
    HarmonicTerm& t = sp.harmonics[static_cast<std::size_t>(h)];
    t = {p(b) * scale, p(b + 1) * scale, p(b + 2) * scale, p(b + 3) * scale};
  }
  normalise_phases(sp);
  const int dof = 2 * n - np;
  const double sigma2 = dof > 0 ? rss / dof : 0.0;
  r.noise_sigma = std::sqrt(sigma2) * scale;
  r.residual_rms = std::sqrt(rss / (2.0 * n)) * scale;
  r.residual_peak = peak * scale;
  const Eigen::MatrixXd c = jtj.ldlt().solve(Eigen::MatrixXd::Identity(np, np)) * sigma2;
  for (std::size_t i = 0; i < kEolParamCount; ++i) {
    const double si = i < 4 ? scale : 1.0;
    for (std::size_t j = 0; j < kEolParamCount; ++j) {
      const double sj = j < 4 ? scale : 1.0;
      r.covariance[i * kEolParamCount + j] = c(static_cast<int>(i), static_cast<int>(j)) * si * sj;
    }
    r.std_error[i] = std::sqrt(std::max(0.0, r.covariance[i * kEolParamCount + i]));
  }
  if (validate(sp) != CalibStatus::kOk)
    return unexpected(fail(CalibStatus::kDegenerate, "fitted parameters are not a valid sensor (|Δφ| >= 90°?)"));
  angle_errors(samples, r);
  return r;
}

Result<EolResult, CalibError> fit_dft(std::span<const EolSample> samples, const DftOptions& options) {
  const std::size_t n = samples.size();
  if (n < 4)
    return unexpected(fail(CalibStatus::kTooFewPoints, "DFT needs at least 4 samples, got " + std::to_string(n)));
  double scale = 0.0;
  std::string why;
  if (!check_finite(samples, scale, why)) return unexpected(fail(CalibStatus::kInvalidInput, why));
  const int allowed = std::min(kMaxHarmonicOrder, static_cast<int>((n - 2) / 2));
  int order = options.harmonic_order;
  std::vector<std::string> warnings;
  if (order < 0) {
    order = std::min(8, allowed);
    if (order < 8)
      warnings.push_back("N=" + std::to_string(n) + " allows harmonics up to order " + std::to_string(order) +
                         " only (N >= 2K+2); higher harmonics alias into the estimate");
  } else if (order == 0 || order > kMaxHarmonicOrder) {
    return unexpected(fail(CalibStatus::kInvalidInput, "harmonic order must be 1.." + std::to_string(kMaxHarmonicOrder)));
  } else if (order > allowed) {
    return unexpected(fail(CalibStatus::kTooFewPoints,
                           "harmonics up to order " + std::to_string(order) + " need N >= " +
                               std::to_string(2 * order + 2) + " samples, got " + std::to_string(n)));
  }

  // Equal spacing over exactly one turn: sort by angle mod 360° and check every step (and the closing one).
  std::vector<std::size_t> idx(n);
  std::vector<double> a(n);
  for (std::size_t i = 0; i < n; ++i) {
    idx[i] = i;
    double v = std::fmod(samples[i].reference_deg, 360.0);
    a[i] = v < 0.0 ? v + 360.0 : v;
  }
  std::sort(idx.begin(), idx.end(), [&](std::size_t l, std::size_t r) { return a[l] < a[r]; });
  const double step = 360.0 / static_cast<double>(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double d = k + 1 < n ? a[idx[k + 1]] - a[idx[k]] : a[idx[0]] + 360.0 - a[idx[n - 1]];
    if (std::fabs(d - step) > options.spacing_tolerance_deg) {
      return unexpected(fail(CalibStatus::kBadSpacing,
                             format("samples are not equally spaced over one turn: a step of %.4f°, expected 360°/N = "
                                    "%.4f° (less than a turn, a gap or a duplicate)",
                                    d, step)));
    }
  }

  const double inv_scale = scale > 0.0 ? 1.0 / scale : 1.0;
  const double nn = static_cast<double>(n);
  // C_k = (2/N) Σ s cos kθ, S_k = (2/N) Σ s sin kθ; k = 0 gives twice the mean.
  std::vector<double> cx(static_cast<std::size_t>(order + 1)), sx(cx.size()), cy(cx.size()), sy(cx.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double t = samples[i].reference_deg * kRadPerDeg;
    const double xv = samples[i].x * inv_scale, yv = samples[i].y * inv_scale;
    for (int k = 0; k <= order; ++k) {
      const double ck = std::cos(k * t), sk = std::sin(k * t);
      cx[static_cast<std::size_t>(k)] += xv * ck;
      sx[static_cast<std::size_t>(k)] += xv * sk;
      cy[static_cast<std::size_t>(k)] += yv * ck;
      sy[static_cast<std::size_t>(k)] += yv * sk;
    }
  }
  for (std::size_t k = 0; k < cx.size(); ++k) {
    cx[k] *= 2.0 / nn;
    sx[k] *= 2.0 / nn;
    cy[k] *= 2.0 / nn;
    sy[k] *= 2.0 / nn;
  }
  EolResult r;
  r.method = "dft";
  r.sample_count = n;
  r.warnings = std::move(warnings);
  SensorParams& p = r.params;
  p.offset_x = 0.5 * cx[0];
  p.offset_y = 0.5 * cy[0];
  // x1 = Ax cos(θ+φx) = Ax cos φx·cos θ − Ax sin φx·sin θ  →  C1x = Ax cos φx, S1x = −Ax sin φx
  // y1 = Ay sin(θ+φy) = Ay sin φy·cos θ + Ay cos φy·sin θ  →  C1y = Ay sin φy, S1y = Ay cos φy
  p.amplitude_x = std::hypot(cx[1], sx[1]);
  p.amplitude_y = std::hypot(cy[1], sy[1]);
  if (!(p.amplitude_x > 1e-9) || !(p.amplitude_y > 1e-9))
    return unexpected(fail(CalibStatus::kDegenerate, "a signal has no fundamental (constant samples?)"));
  p.phase_x_deg = std::atan2(-sx[1], cx[1]) * kDegPerRad;
  p.phase_y_deg = std::atan2(cy[1], sy[1]) * kDegPerRad;
  for (int h = 2; h <= order; ++h) p.harmonics[static_cast<std::size_t>(h)] = {cx[h], sx[h], cy[h], sy[h]};

  // Residuals of the full model up to K give σ; then drop insignificant harmonics.
  double rss = 0.0, peak = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const XY m = simulate_xy(p, samples[i].reference_deg * kRadPerDeg);
    const double rx = samples[i].x * inv_scale - m.x, ry = samples[i].y * inv_scale - m.y;
    rss += rx * rx + ry * ry;
    peak = std::max({peak, std::fabs(rx), std::fabs(ry)});
  }
  const double dof = 2.0 * nn - 2.0 * (2.0 * order + 1.0);
  const double sigma = dof > 0.0 ? std::sqrt(rss / dof) : 0.0;
  if (options.harmonic_threshold_sigma > 0.0) {
    const double limit = options.harmonic_threshold_sigma * sigma * std::sqrt(2.0 / nn);
    for (int h = 2; h <= order; ++h) {
      HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(h)];
      if (std::max(std::hypot(t.x_cos, t.x_sin), std::hypot(t.y_cos, t.y_sin)) <= limit) t = HarmonicTerm{};
    }
  }
  r.harmonic_order = order;
  // Back to raw units.
  p.offset_x *= scale;
  p.offset_y *= scale;
  p.amplitude_x *= scale;
  p.amplitude_y *= scale;
  for (HarmonicTerm& t : p.harmonics) t = {t.x_cos * scale, t.x_sin * scale, t.y_cos * scale, t.y_sin * scale};
  normalise_phases(p);
  r.noise_sigma = sigma * scale;
  r.residual_rms = std::sqrt(rss / (2.0 * nn)) * scale;
  r.residual_peak = peak * scale;
  // Orthogonal basis: Var(O) = σ²/N, Var(A) = 2σ²/N, Var(φ) = 2σ²/(N·A²), no cross terms.
  const double s2 = r.noise_sigma * r.noise_sigma;
  const double var[kEolParamCount] = {s2 / nn, s2 / nn, 2.0 * s2 / nn, 2.0 * s2 / nn,
                                      2.0 * s2 / (nn * p.amplitude_x * p.amplitude_x),
                                      2.0 * s2 / (nn * p.amplitude_y * p.amplitude_y)};
  for (std::size_t i = 0; i < kEolParamCount; ++i) {
    r.covariance[i * kEolParamCount + i] = var[i];
    r.std_error[i] = std::sqrt(var[i]);
  }
  if (validate(p) != CalibStatus::kOk)
    return unexpected(fail(CalibStatus::kDegenerate, "estimated parameters are not a valid sensor (|Δφ| >= 90°?)"));
  angle_errors(samples, r);
  return r;
}

}  // namespace anglegw::calib
