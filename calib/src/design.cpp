// Design analysis: covered arc, distinct angles and the Cramér–Rao bound of the actual sample angles.
#include <anglegw/calib/design.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace anglegw::calib {

namespace {

double wrap360(double a) {
  double r = std::fmod(a, 360.0);
  if (r < 0.0) r += 360.0;
  return r >= 360.0 ? 0.0 : r;
}

// The model at θ: its Jacobian rows (parameter order: Ox, Oy, Ax, Ay, φx, φy, then xc, xs, yc, ys of
// each order in the mask), the centred model d = m − O and its derivative d' = dm/dθ.
struct Point {
  Eigen::VectorXd jx, jy;
  double dx = 0.0, dy = 0.0, tx = 0.0, ty = 0.0;
};

int parameter_count(std::uint32_t orders) { return 6 + 4 * __builtin_popcount(orders); }

void evaluate(const SensorParams& p, std::uint32_t orders, double theta, Point& out) {
  const int n = parameter_count(orders);
  out.jx.setZero(n);
  out.jy.setZero(n);
  const double px = p.phase_x_deg * kRadPerDeg, py = p.phase_y_deg * kRadPerDeg;
  const double cx = std::cos(theta + px), sx = std::sin(theta + px);
  const double cy = std::cos(theta + py), sy = std::sin(theta + py);
  out.jx(0) = 1.0;
  out.jy(1) = 1.0;
  out.jx(2) = cx;
  out.jy(3) = sy;
  out.jx(4) = -p.amplitude_x * sx;
  out.jy(5) = p.amplitude_y * cy;
  out.dx = p.amplitude_x * cx;
  out.dy = p.amplitude_y * sy;
  out.tx = -p.amplitude_x * sx;
  out.ty = p.amplitude_y * cy;
  int k = 6;
  // cos hθ, sin hθ by the angle-addition recurrence, up to the highest order in play.
  const int top = std::max(p.highest_harmonic(), orders == 0 ? 1 : 31 - __builtin_clz(orders));
  const double c1 = std::cos(theta), s1 = std::sin(theta);
  double ch = c1, sh = s1;
  for (int h = 2; h <= top; ++h) {
    const HarmonicTerm& t = p.harmonics[static_cast<std::size_t>(h)];
    const double next_c = ch * c1 - sh * s1;
    sh = sh * c1 + ch * s1;
    ch = next_c;
    out.dx += t.x_cos * ch + t.x_sin * sh;
    out.dy += t.y_cos * ch + t.y_sin * sh;
    out.tx += h * (-t.x_cos * sh + t.x_sin * ch);
    out.ty += h * (-t.y_cos * sh + t.y_sin * ch);
    if ((orders & (1u << h)) == 0) continue;
    out.jx(k) = ch;
    out.jx(k + 1) = sh;
    out.jy(k + 2) = ch;
    out.jy(k + 3) = sh;
    k += 4;
  }
}

// g = ∂θ/∂p = −(d × J)/(d × d'), restricted to the first `n` parameters.
void sensitivity(const Point& pt, int n, Eigen::VectorXd& g) {
  const double cross = pt.dx * pt.ty - pt.dy * pt.tx;
  g.noalias() = (pt.dy * pt.jx.head(n) - pt.dx * pt.jy.head(n)) / cross;
}

// Covariance (σ² = 1) from the Fisher matrix, equilibrated; false when singular.
bool invert(const Eigen::MatrixXd& fisher, Eigen::MatrixXd& cov, double& condition) {
  const Eigen::Index n = fisher.rows();
  Eigen::VectorXd scale(n);
  for (Eigen::Index i = 0; i < n; ++i) scale(i) = fisher(i, i) > 0.0 ? 1.0 / std::sqrt(fisher(i, i)) : 0.0;
  if ((scale.array() == 0.0).any()) {
    condition = INFINITY;
    return false;
  }
  const Eigen::MatrixXd eq = scale.asDiagonal() * fisher * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(eq);
  const double lo = es.eigenvalues()(0), hi = es.eigenvalues()(n - 1);
  condition = lo > 0.0 ? hi / lo : INFINITY;
  if (!(lo > 1e-13 * hi)) return false;
  const Eigen::MatrixXd inv = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                              es.eigenvectors().transpose();
  cov = scale.asDiagonal() * inv * scale.asDiagonal();
  return true;
}

// RMS over the evaluation angles (every degree; on the arc, and over a whole turn) of the error's
// standard deviation. `gradient(theta, g)` fills g.
template <typename Gradient>
void evaluate_bound(const AngleHistogram& angles, const Eigen::MatrixXd& cov, bool remove_constant, Gradient&& gradient,
                    DesignBound& out) {
  constexpr int kPoints = 360;
  const Eigen::Index n = cov.rows();
  Eigen::VectorXd g(n), cg(n);
  const bool full = angles.full_turn();
  for (int pass = 0; pass < (full ? 1 : 2); ++pass) {
    const bool arc_only = pass == 0 && !full;
    double sum = 0.0;
    int count = 0;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < kPoints; ++i) {
      const double deg = (i + 0.5) * 360.0 / kPoints;
      if (arc_only && !angles.on_covered_arc(deg)) continue;
      gradient(deg * kRadPerDeg, g);
      cg.noalias() = cov * g;
      sum += g.dot(cg);
      mean += g;
      ++count;
    }
    if (count == 0) continue;
    mean /= count;
    double var = sum / count;
    if (remove_constant) var -= mean.dot(cov * mean);
    const double rms = std::sqrt(std::max(0.0, var));
    if (full) out.arc_rms_rad = out.turn_rms_rad = rms;
    else (arc_only ? out.arc_rms_rad : out.turn_rms_rad) = rms;
  }
}

// The bound from the (upper-triangle) Fisher information at σ = 1 and the gradient of the error.
template <typename Gradient>
DesignBound bound_of(Eigen::MatrixXd& fisher, double sigma, const AngleHistogram& angles, bool remove_constant,
                     Gradient&& gradient) {
  DesignBound out;
  fisher = fisher.selfadjointView<Eigen::Upper>();
  Eigen::MatrixXd cov;
  out.determined = sigma > 0.0 && invert(fisher, cov, out.condition);
  if (!out.determined) {
    out.arc_rms_rad = out.turn_rms_rad = INFINITY;
    return out;
  }
  cov *= sigma * sigma;
  evaluate_bound(angles, cov, remove_constant, gradient, out);
  return out;
}

}  // namespace

void AngleHistogram::add(double angle_deg, std::uint32_t count) noexcept {
  if (!std::isfinite(angle_deg) || count == 0) return;
  const auto bin = std::min(kBins - 1, static_cast<std::size_t>(wrap360(angle_deg) / kBinDeg));
  counts_[bin] += count;
  total_ += count;
  gap_known_ = false;
}

void AngleHistogram::find_gap() const noexcept {
  gap_known_ = true;
  gap_first_ = 0;
  gap_bins_ = kBins;
  full_turn_ = false;
  if (total_ == 0) return;
  // Every run of empty bins between occupied ones (circular): the largest, and the usual one.
  std::size_t start = 0;
  while (counts_[start] == 0) ++start;
  std::vector<std::size_t> gaps;
  std::size_t run = 0, best = 0, best_first = 0;
  for (std::size_t k = 1; k <= kBins; ++k) {
    const std::size_t i = (start + k) % kBins;
    if (counts_[i] == 0) {
      ++run;
      continue;
    }
    gaps.push_back(run + 1);  // from neighbour to neighbour
    if (run > best) {
      best = run;
      best_first = (i + kBins - run) % kBins;
    }
    run = 0;
  }
  gap_first_ = best_first;
  gap_bins_ = best;
  auto mid = gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2);
  std::nth_element(gaps.begin(), mid, gaps.end());
  const double usual_deg = static_cast<double>(*mid) * kBinDeg;
  full_turn_ = static_cast<double>(best + 1) * kBinDeg <= std::max(2.0 * usual_deg, 5.0);
}

double AngleHistogram::coverage_deg() const noexcept {
  if (!gap_known_) find_gap();
  return static_cast<double>(kBins - gap_bins_) * kBinDeg;
}

bool AngleHistogram::full_turn() const noexcept {
  if (!gap_known_) find_gap();
  return full_turn_;
}

bool AngleHistogram::on_covered_arc(double angle_deg) const noexcept {
  if (!gap_known_) find_gap();
  if (total_ == 0) return false;
  if (full_turn_) return true;
  const auto bin = std::min(kBins - 1, static_cast<std::size_t>(wrap360(angle_deg) / kBinDeg));
  const std::size_t into = (bin + kBins - gap_first_) % kBins;
  return into >= gap_bins_;
}

std::size_t AngleHistogram::distinct_angles(double resolution_deg) const noexcept {
  // Clusters: runs of samples with no gap of `resolution` between neighbours; a cluster spanning
  // w holds 1 + floor(w / resolution) distinct angles (a continuous arc of 200°: 201 at 1°).
  if (total_ == 0) return 0;
  const auto gap_bins = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(resolution_deg / kBinDeg)));
  std::size_t start = 0;
  while (counts_[start] == 0) ++start;
  // Begin after a gap so that no cluster wraps through the start.
  std::size_t origin = start;
  {
    std::size_t empty = 0;
    for (std::size_t k = 1; k <= kBins; ++k) {
      const std::size_t i = (start + kBins - k) % kBins;
      if (counts_[i] != 0) {
        if (empty >= gap_bins) break;
        empty = 0;
        origin = i;
      } else {
        ++empty;
      }
    }
  }
  std::size_t distinct = 0, first = origin, last = origin, empty = 0;
  for (std::size_t k = 1; k <= kBins; ++k) {
    const std::size_t i = (origin + k) % kBins;
    if (k == kBins || (counts_[i] != 0 && empty >= gap_bins)) {
      distinct += 1 + ((last + kBins - first) % kBins) / gap_bins;
      first = i;
    }
    if (k == kBins) break;
    if (counts_[i] != 0) {
      last = i;
      empty = 0;
    } else {
      ++empty;
    }
  }
  return std::min(distinct, static_cast<std::size_t>(360.0 / resolution_deg));
}

std::string design_refusal(double factor, double max_factor, std::size_t distinct_angles, double coverage_deg,
                           std::string_view samples, std::string_view model) {
  if (!(max_factor > 0.0) || factor <= max_factor) return {};
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "the %.*s (%zu distinct angles, %.0f° covered) do not determine the %.*s: its error would be %.3g× the "
                "noise of a single sample (ill-conditioned design)",
                static_cast<int>(samples.size()), samples.data(), distinct_angles, coverage_deg,
                static_cast<int>(model.size()), model.data(), factor);
  return buf;
}

std::uint32_t harmonic_orders_of(const SensorParams& params) noexcept {
  std::uint32_t orders = 0;
  for (int h = 2; h <= kMaxHarmonicOrder; ++h) {
    const HarmonicTerm& t = params.harmonics[static_cast<std::size_t>(h)];
    if (t.x_cos != 0.0 || t.x_sin != 0.0 || t.y_cos != 0.0 || t.y_sin != 0.0) orders |= 1u << h;
  }
  return orders;
}

DesignBound reference_design_bound(const SensorParams& params, std::uint32_t harmonic_orders,
                                   const AngleHistogram& angles, double sigma, bool remove_constant) {
  harmonic_orders &= ((1u << (kMaxHarmonicOrder + 1)) - 1u) & ~3u;
  const int n = parameter_count(harmonic_orders);
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(n, n);
  Point pt;
  for (std::size_t b = 0; b < AngleHistogram::kBins; ++b) {
    if (angles.count(b) == 0) continue;
    evaluate(params, harmonic_orders, AngleHistogram::centre_deg(b) * kRadPerDeg, pt);
    const double w = static_cast<double>(angles.count(b));
    fisher.selfadjointView<Eigen::Upper>().rankUpdate(pt.jx, w);
    fisher.selfadjointView<Eigen::Upper>().rankUpdate(pt.jy, w);
  }
  return bound_of(fisher, sigma, angles, remove_constant, [&](double theta, Eigen::VectorXd& g) {
    evaluate(params, harmonic_orders, theta, pt);
    sensitivity(pt, n, g);
  });
}

DesignBound reference_free_design_bound(const SensorParams& params, const AngleHistogram& angles, double sigma) {
  SensorParams p = params;
  p.clear_harmonics();
  constexpr int kShape = 5;  // Ox, Oy, Ax, Ay, φx (φy fixed: the zero is not observable)
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(kShape, kShape);
  Point pt;
  for (std::size_t b = 0; b < AngleHistogram::kBins; ++b) {
    if (angles.count(b) == 0) continue;
    evaluate(p, 0, AngleHistogram::centre_deg(b) * kRadPerDeg, pt);
    // Only the noise across the curve informs the shape: project out the tangent (the sample's angle).
    const double t2 = pt.tx * pt.tx + pt.ty * pt.ty;
    if (!(t2 > 0.0)) continue;
    const double nx = -pt.ty / std::sqrt(t2), ny = pt.tx / std::sqrt(t2);
    const Eigen::VectorXd jn = nx * pt.jx.head(kShape) + ny * pt.jy.head(kShape);
    fisher.selfadjointView<Eigen::Upper>().rankUpdate(jn, static_cast<double>(angles.count(b)));
  }
  return bound_of(fisher, sigma, angles, true, [&](double theta, Eigen::VectorXd& g) {
    evaluate(p, 0, theta, pt);
    sensitivity(pt, kShape, g);
  });
}

}  // namespace anglegw::calib
