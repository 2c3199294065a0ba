#pragma once
// How well the angles a calibration was sampled at determine the model: the arc they cover, how
// many distinct angles they hold, and the Cramér–Rao bound of the calibration error for exactly
// these angles (the Fisher information of the actual design, not of N samples spread over a
// turn). crb.hpp gives the closed forms of a uniform turn, which these reduce to.
//
// Calibration error at θ, to first order: the estimated model passes through the ray of the
// centred sample, so δθ = −(d × δm)/(d × d'), with d = m(θ) − O the centred model, d' = dm/dθ,
// δm = J(θ)·δp and a × b = a_x·b_y − a_y·b_x. Its variance is gᵀ·F⁻¹·g with g = ∂θ/∂p and F the
// Fisher information of the samples (docs/calibration.md §5).

#include <anglegw/calib/model.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace anglegw::calib {

// Sample angles at 0.05° resolution: counts per bin over [0°, 360°). Fixed size (28 KiB), so a
// design of any number of samples costs the same to analyse.
class AngleHistogram {
 public:
  static constexpr std::size_t kBins = 7200;
  static constexpr double kBinDeg = 360.0 / static_cast<double>(kBins);

  void add(double angle_deg, std::uint32_t count = 1) noexcept;
  [[nodiscard]] std::uint64_t total() const noexcept { return total_; }
  [[nodiscard]] std::uint32_t count(std::size_t bin) const noexcept { return counts_[bin]; }
  [[nodiscard]] static double centre_deg(std::size_t bin) noexcept {
    return (static_cast<double>(bin) + 0.5) * kBinDeg;
  }
  // 360° minus the largest empty gap (at bin resolution); 0 without samples.
  [[nodiscard]] double coverage_deg() const noexcept;
  // A full turn: the largest gap is no wider than twice the usual gap between neighbouring angles
  // (a grid of stepping positions), or 5°. Else a partial arc: what lies beyond is extrapolated.
  [[nodiscard]] bool full_turn() const noexcept;
  // Whether angle_deg lies on the covered arc: anywhere on a full turn, else outside the largest gap.
  [[nodiscard]] bool on_covered_arc(double angle_deg) const noexcept;
  // Distinct angles at `resolution_deg` (occupied bins of that width; 1° by default).
  [[nodiscard]] std::size_t distinct_angles(double resolution_deg = 1.0) const noexcept;

 private:
  void find_gap() const noexcept;
  std::array<std::uint32_t, kBins> counts_{};
  std::uint64_t total_ = 0;
  mutable bool gap_known_ = false, full_turn_ = false;
  mutable std::size_t gap_first_ = 0, gap_bins_ = 0;  // largest run of empty bins (circular)
};

// The refusal of a fit whose design factor exceeds max_factor (0: never refused): empty when
// accepted, else "the <samples> (N distinct angles, X° covered) do not determine the <model>: ...".
[[nodiscard]] std::string design_refusal(double factor, double max_factor, std::size_t distinct_angles,
                                         double coverage_deg, std::string_view samples, std::string_view model);

// Bit h set: harmonic order h is part of the model (h = 2..kMaxHarmonicOrder).
[[nodiscard]] std::uint32_t harmonic_orders_of(const SensorParams& params) noexcept;

struct DesignBound {
  bool determined = false;    // the Fisher information is invertible (else the bounds are infinite)
  double arc_rms_rad = 0.0;   // RMS over the covered arc of the calibration error's standard deviation
  double turn_rms_rad = 0.0;  // the same over a full turn (extrapolation beyond the arc included)
  double condition = 0.0;     // of the (column-equilibrated) Fisher matrix
  // arc_rms_rad in units of one sample's angle noise σ/A: above 1 the calibration is less certain
  // than a single raw sample (an ill-conditioned design).
  [[nodiscard]] double design_factor(double sigma, double amplitude) const noexcept {
    return sigma > 0.0 ? arc_rms_rad * amplitude / sigma : 0.0;
  }
};

// With reference angles: the 6 parameters (offsets, amplitudes, φx, φy) plus the harmonic orders
// in `harmonic_orders` (both coefficients of both channels each), white noise σ per channel.
// `remove_constant`: the constant part of the error is removed (as for a zero set elsewhere).
[[nodiscard]] DesignBound reference_design_bound(const SensorParams& params, std::uint32_t harmonic_orders,
                                                 const AngleHistogram& angles, double sigma,
                                                 bool remove_constant = false);

// Without reference: offsets, amplitudes and Δφ of the ellipse, each sample's angle a nuisance
// parameter (only the component of the noise across the ellipse informs the shape); the constant
// (the unobservable zero) removed.
[[nodiscard]] DesignBound reference_free_design_bound(const SensorParams& params, const AngleHistogram& angles,
                                                      double sigma);

}  // namespace anglegw::calib
