// EOL estimators with reference angles: Levenberg–Marquardt (any spacing) and DFT (one equally spaced turn).
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/design.hpp>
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

// The model of one sample: parameter vector p (scaled units: Ox, Oy, Ax, Ay, φx, φy, then xc, xs, yc,
// ys of each harmonic order in `orders`, ascending) and its Jacobian rows.
struct Model {
  std::vector<int> orders;  // harmonic orders in the model (each >= 2)
  [[nodiscard]] int size() const { return 6 + 4 * static_cast<int>(orders.size()); }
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
    for (std::size_t k = 0; k < orders.size(); ++k) {
      const int h = orders[k];
      const double ch = std::cos(h * theta), sh = std::sin(h * theta);
      const int b = 6 + 4 * static_cast<int>(k);
      mx += p(b) * ch + p(b + 1) * sh;
      my += p(b + 2) * ch + p(b + 3) * sh;
      jx[b] = ch;
      jx[b + 1] = sh;
      jy[b + 2] = ch;
      jy[b + 3] = sh;
    }
  }
};

// Levenberg–Marquardt on the samples (scaled by 1/scale); memory independent of their number.
struct LmFit {
  Eigen::VectorXd p;
  Eigen::MatrixXd jtj;  // at the solution
  double rss = 0.0, peak = 0.0;
  int iterations = 0;
};

class NllsqProblem {
 public:
  NllsqProblem(std::span<const EolSample> samples, double scale) : samples_(samples), inv_scale_(1.0 / scale) {}

  // The model is linear in (O, A·cos φ, A·sin φ, harmonics): its normal equations, accumulated
  // sample by sample, give the start. Fails when the angles do not determine it.
  Result<Eigen::VectorXd, CalibError> initial_guess(const Model& model) const {
    const int cols = 1 + 2 + 2 * static_cast<int>(model.orders.size());
    Eigen::MatrixXd gtg = Eigen::MatrixXd::Zero(cols, cols);
    Eigen::VectorXd gx = Eigen::VectorXd::Zero(cols), gy = Eigen::VectorXd::Zero(cols), row(cols);
    for (const EolSample& s : samples_) {
      const double t = s.reference_deg * kRadPerDeg;
      row(0) = 1.0;
      row(1) = std::cos(t);
      row(2) = std::sin(t);
      for (std::size_t k = 0; k < model.orders.size(); ++k) {
        row(3 + 2 * static_cast<int>(k)) = std::cos(model.orders[k] * t);
        row(4 + 2 * static_cast<int>(k)) = std::sin(model.orders[k] * t);
      }
      gtg.selfadjointView<Eigen::Upper>().rankUpdate(row);
      gx += row * (s.x * inv_scale_);
      gy += row * (s.y * inv_scale_);
    }
    gtg = gtg.selfadjointView<Eigen::Upper>();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gtg);
    if (!(es.eigenvalues()(0) > 1e-12 * es.eigenvalues()(cols - 1)))
      return unexpected(fail(CalibStatus::kDegenerate, "reference angles do not determine the model (rank deficient)"));
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(gtg);
    const Eigen::VectorXd lx = ldlt.solve(gx), ly = ldlt.solve(gy);
    Eigen::VectorXd p(model.size());
    // x = Ox + a cos θ + b sin θ, a = Ax cos φx, b = −Ax sin φx;  y = Oy + c cos θ + d sin θ, c = Ay sin φy, d = Ay cos φy
    p(0) = lx(0);
    p(1) = ly(0);
    p(2) = std::hypot(lx(1), lx(2));
    p(3) = std::hypot(ly(1), ly(2));
    p(4) = std::atan2(-lx(2), lx(1));
    p(5) = std::atan2(ly(1), ly(2));
    for (std::size_t k = 0; k < model.orders.size(); ++k) {
      const int b = 6 + 4 * static_cast<int>(k), c = 3 + 2 * static_cast<int>(k);
      p(b) = lx(c);
      p(b + 1) = lx(c + 1);
      p(b + 2) = ly(c);
      p(b + 3) = ly(c + 1);
    }
    if (!(p(2) > 1e-9) || !(p(3) > 1e-9))
      return unexpected(fail(CalibStatus::kDegenerate, "a signal has no sinusoidal component (constant samples?)"));
    return p;
  }

  void build(const Model& model, const Eigen::VectorXd& q, Eigen::MatrixXd& jtj, Eigen::VectorXd& jtr, double& rss,
             double& peak) const {
    const int np = model.size();
    jx_.resize(static_cast<std::size_t>(np));
    jy_.resize(static_cast<std::size_t>(np));
    jtj.setZero(np, np);
    jtr.setZero(np);
    rss = 0.0;
    peak = 0.0;
    Eigen::Map<Eigen::VectorXd> vx(jx_.data(), np), vy(jy_.data(), np);
    for (const EolSample& s : samples_) {
      double mx = 0.0, my = 0.0;
      model.eval(q, s.reference_deg * kRadPerDeg, mx, my, jx_.data(), jy_.data());
      const double rx = s.x * inv_scale_ - mx, ry = s.y * inv_scale_ - my;
      jtj.selfadjointView<Eigen::Upper>().rankUpdate(vx);
      jtj.selfadjointView<Eigen::Upper>().rankUpdate(vy);
      jtr += vx * rx + vy * ry;
      rss += rx * rx + ry * ry;
      peak = std::max({peak, std::fabs(rx), std::fabs(ry)});
    }
    jtj = jtj.selfadjointView<Eigen::Upper>();
  }

  Result<LmFit, CalibError> solve(const Model& model, Eigen::VectorXd p, const NllsqOptions& options) const {
    LmFit f;
    Eigen::VectorXd jtr;
    build(model, p, f.jtj, jtr, f.rss, f.peak);
    double lambda = 1e-3;
    bool converged = false;
    int it = 0;
    for (; it < options.max_iterations; ++it) {
      Eigen::MatrixXd a = f.jtj;
      a.diagonal() += lambda * f.jtj.diagonal().cwiseMax(1e-12);
      const Eigen::VectorXd step = a.ldlt().solve(jtr);
      const Eigen::VectorXd q = p + step;
      Eigen::MatrixXd jtj2;
      Eigen::VectorXd jtr2;
      double rss2 = 0.0, peak2 = 0.0;
      build(model, q, jtj2, jtr2, rss2, peak2);
      if (std::isfinite(rss2) && rss2 <= f.rss) {
        const double drop = f.rss - rss2;
        p = q;
        f.jtj = std::move(jtj2);
        jtr = std::move(jtr2);
        f.rss = rss2;
        f.peak = peak2;
        lambda = std::max(lambda * 0.1, 1e-12);
        if (step.norm() <= options.tolerance * (p.norm() + options.tolerance) || drop <= options.tolerance * f.rss) {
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
    f.p = std::move(p);
    f.iterations = it;
    return f;
  }

 private:
  std::span<const EolSample> samples_;
  double inv_scale_;
  mutable std::vector<double> jx_, jy_;
};

// Wald statistic of harmonic order k of the model, per channel (the larger of x and y): under "no
// such harmonic" each is χ² with 2 degrees of freedom, whatever the coverage (the covariance knows
// how the arc correlates the terms with the rest).
double harmonic_significance(const Eigen::MatrixXd& cov, const Eigen::VectorXd& p, std::size_t k) {
  const int b = 6 + 4 * static_cast<int>(k);
  double best = 0.0;
  for (int c = 0; c < 2; ++c) {
    const Eigen::Matrix2d block = cov.block<2, 2>(b + 2 * c, b + 2 * c);
    const Eigen::Vector2d v = p.segment<2>(b + 2 * c);
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(block);
    if (ldlt.info() != Eigen::Success || !(block.determinant() > 0.0)) continue;
    best = std::max(best, v.dot(ldlt.solve(v)));
  }
  return best;
}

Eigen::MatrixXd covariance_of(const LmFit& f, double sigma2) {
  const int np = static_cast<int>(f.jtj.rows());
  return f.jtj.ldlt().solve(Eigen::MatrixXd::Identity(np, np)) * sigma2;
}

Eigen::VectorXd without_order(const Eigen::VectorXd& p, std::size_t k) {
  const int b = 6 + 4 * static_cast<int>(k);
  Eigen::VectorXd q(p.size() - 4);
  q.head(b) = p.head(b);
  q.tail(p.size() - b - 4) = p.tail(p.size() - b - 4);
  return q;
}

std::string orders_text(const std::vector<int>& orders) {
  std::string s;
  for (int h : orders) s += (s.empty() ? "" : ", ") + std::to_string(h);
  return s;
}

// The reference angles' histogram, coverage and distinct angles.
AngleHistogram histogram_of(std::span<const EolSample> samples) {
  AngleHistogram h;
  for (const EolSample& s : samples) h.add(s.reference_deg);
  return h;
}

// The bound of the design for the fitted model, and the refusal of an ill-conditioned one.
Result<void, CalibError> design_check(const AngleHistogram& angles, const SensorParams& params, double max_factor,
                                      EolResult& r) {
  const DesignBound unit = reference_design_bound(params, harmonic_orders_of(params), angles, 1.0);
  const double a = std::sqrt(params.amplitude_x * params.amplitude_y);
  r.design_factor = unit.determined ? unit.design_factor(1.0, a) : INFINITY;
  r.crb_arc_rms_deg = unit.arc_rms_rad * r.noise_sigma * kDegPerRad;
  r.crb_turn_rms_deg = unit.turn_rms_rad * r.noise_sigma * kDegPerRad;
  if (std::string why = design_refusal(r.design_factor, max_factor, r.distinct_angles, r.coverage_deg,
                                       "reference angles", "model");
      !why.empty())
    return unexpected(fail(CalibStatus::kIllConditioned, std::move(why)));
  return {};
}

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
  const AngleHistogram angles = histogram_of(samples);
  const double cov = angles.coverage_deg();
  if (cov < options.min_coverage_deg)
    return unexpected(fail(CalibStatus::kInsufficientCoverage,
                           format("reference angles cover %.1f° (need %.0f°)", cov, options.min_coverage_deg)));
  // One angle to spare per channel beyond the 2K + 1 terms of each: else nothing checks the model.
  const std::size_t distinct = angles.distinct_angles();
  if (distinct < static_cast<std::size_t>(2 * order + 2))
    return unexpected(fail(CalibStatus::kTooFewPoints,
                           "the reference angles hold " + std::to_string(distinct) + " distinct angles (1° apart); " +
                               (order == 1 ? std::string("the model needs at least 4")
                                           : "harmonics up to order " + std::to_string(order) + " need at least " +
                                                 std::to_string(2 * order + 2))));

  Model model;
  for (int h = 2; h <= order; ++h) model.orders.push_back(h);
  const NllsqProblem problem(samples, scale);
  auto start = problem.initial_guess(model);
  if (!start) return unexpected(start.error());
  auto fit = problem.solve(model, std::move(start.value()), options);
  if (!fit) return unexpected(fit.error());
  const int n = static_cast<int>(samples.size());
  const auto sigma2_of = [&](const LmFit& f, const Model& m) {
    const int dof = 2 * n - m.size();
    return dof > 0 ? f.rss / dof : 0.0;
  };

  // Keep a harmonic order only while it is significant for the angles actually seen: drop the least
  // significant one below the gate, refit, again (on a partial arc the terms correlate).
  std::vector<std::string> warnings;
  std::vector<int> dropped;
  std::vector<double> dropped_chi2;
  const double gate2 = options.harmonic_gate_sigma * options.harmonic_gate_sigma;
  while (options.harmonic_gate_sigma > 0.0 && !model.orders.empty()) {
    const Eigen::MatrixXd c = covariance_of(*fit, sigma2_of(*fit, model));
    std::size_t weakest = 0;
    double weakest_chi2 = INFINITY;
    for (std::size_t k = 0; k < model.orders.size(); ++k) {
      const double chi2 = harmonic_significance(c, fit->p, k);
      if (chi2 < weakest_chi2) {
        weakest_chi2 = chi2;
        weakest = k;
      }
    }
    if (weakest_chi2 > gate2) break;
    dropped.push_back(model.orders[weakest]);
    dropped_chi2.push_back(weakest_chi2);
    Eigen::VectorXd p = without_order(fit->p, weakest);
    model.orders.erase(model.orders.begin() + static_cast<std::ptrdiff_t>(weakest));
    fit = problem.solve(model, std::move(p), options);
    if (!fit) return unexpected(fit.error());
  }

  EolResult r;
  r.method = "nllsq";
  r.sample_count = samples.size();
  r.harmonic_order = model.orders.empty() ? 1 : model.orders.back();
  r.iterations = fit->iterations;
  r.coverage_deg = cov;
  r.distinct_angles = distinct;
  r.dropped_harmonics = dropped;
  const Eigen::VectorXd& p = fit->p;
  SensorParams& sp = r.params;
  sp.offset_x = p(0) * scale;
  sp.offset_y = p(1) * scale;
  sp.amplitude_x = p(2) * scale;
  sp.amplitude_y = p(3) * scale;
  sp.phase_x_deg = p(4) * kDegPerRad;
  sp.phase_y_deg = p(5) * kDegPerRad;
  for (std::size_t k = 0; k < model.orders.size(); ++k) {
    const int b = 6 + 4 * static_cast<int>(k);
    HarmonicTerm& t = sp.harmonics[static_cast<std::size_t>(model.orders[k])];
    t = {p(b) * scale, p(b + 1) * scale, p(b + 2) * scale, p(b + 3) * scale};
  }
  normalise_phases(sp);
  const double sigma2 = sigma2_of(*fit, model);
  r.noise_sigma = std::sqrt(sigma2) * scale;
  r.residual_rms = std::sqrt(fit->rss / (2.0 * n)) * scale;
  r.residual_peak = fit->peak * scale;
  const Eigen::MatrixXd c = covariance_of(*fit, sigma2);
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
  if (auto checked = design_check(angles, sp, options.max_design_factor, r); !checked) return unexpected(checked.error());
  if (!dropped.empty() && !angles.full_turn()) {
    std::string chi;
    for (double v : dropped_chi2) chi += (chi.empty() ? "" : ", ") + format("%.1f", v);
    warnings.push_back(format("reference angles cover %.0f° of a turn: ", cov) + "harmonics " + orders_text(dropped) +
                       " dropped, not significant on this arc (χ² " + chi + format(" <= %.0f)", gate2));
  }
  if (!angles.full_turn()) {
    warnings.push_back(format("outside the covered %.0f° the calibration is extrapolated: bound %.2g° over a turn", cov,
                              r.crb_turn_rms_deg) +
                       format(" against %.2g° over the arc", r.crb_arc_rms_deg) +
                       (model.orders.empty() ? "" : "; harmonics " + orders_text(model.orders) + " fitted on the arc only"));
  }
  r.warnings = std::move(warnings);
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
  const AngleHistogram angles = histogram_of(samples);
  r.coverage_deg = 360.0;
  r.distinct_angles = angles.distinct_angles();
  if (auto checked = design_check(angles, p, 0.0, r); !checked) return unexpected(checked.error());
  angle_errors(samples, r);
  return r;
}

}  // namespace anglegw::calib
