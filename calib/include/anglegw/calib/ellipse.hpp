#pragma once
// Batch ellipse fit for logs without reference angles (offsets, amplitudes, Δφ; the zero is
// unobservable and taken from `phase_y_deg`).

#include <anglegw/calib/design.hpp>
#include <anglegw/calib/eol.hpp>
#include <anglegw/calib/model.hpp>
#include <anglegw/common/result.hpp>

#include <cstddef>
#include <span>

namespace anglegw::calib {

// A·x² + B·y² + C·xy + D·x + E·y = 1 (the Heydemann form; the centre must not be on the origin side
// of the curve, which holds for any ellipse not passing through the origin).
struct Conic {
  double a = 0.0, b = 0.0, c = 0.0, d = 0.0, e = 0.0;
};

// Converts a conic to offsets, amplitudes and Δφ: φy = phase_y_deg, φx = φy − Δφ.
// kInvalidEllipse when the conic is not a real ellipse.
Result<SensorParams, CalibError> conic_to_params(const Conic& conic, double phase_y_deg = 0.0);
// The inverse (harmonics ignored).
[[nodiscard]] Conic params_to_conic(const SensorParams& params) noexcept;

enum class EllipseMethod : unsigned char {
  kConicLeastSquares,  // linear least squares on the Heydemann form
  kHalirFlusser,       // Fitzgibbon's ellipse-specific fit, Halíř–Flusser numerically stable form
};

struct EllipseFitOptions {
  EllipseMethod method = EllipseMethod::kConicLeastSquares;
  double min_coverage_deg = 180.0;  // kInsufficientCoverage below (largest-gap rule on the fitted ellipse)
  double phase_y_deg = 0.0;         // the zero to report (e.g. from the EOL set)
  double max_condition = 1e12;
  // The design: the samples' angles on the fitted ellipse must hold this many distinct angles
  // (1° apart; the conic has 5 parameters, one more checks it), and the Cramér–Rao bound over the
  // covered arc must stay below this many single-sample angle noises σ/A (0: never refused).
  std::size_t min_distinct_angles = 6;
  double max_design_factor = 1.0;
};

struct EllipseFit {
  SensorParams params;
  double coverage_deg = 0.0;
  double residual_rms = 0.0;  // RMS of (r − 1), r the corrected radius of the samples
  double condition = 0.0;     // of the normalised normal equations
  std::size_t sample_count = 0;
  // Per-channel noise σ from the samples' distances to the fitted ellipse (first-order geometric
  // distance F/|∇F|, N − 5 degrees of freedom), and the reference-free Cramér–Rao bound of these
  // samples' angles for it (constant removed), over the covered arc and over a turn.
  double noise_sigma = 0.0;
  std::size_t distinct_angles = 0;
  double crb_arc_rms_deg = 0.0;
  double crb_turn_rms_deg = 0.0;
  double design_factor = 0.0;
};

// At least 5 samples. Errors: kTooFewPoints (also: too few distinct angles), kInvalidInput,
// kDegenerate, kIllConditioned (also: a design that does not determine the ellipse),
// kInvalidEllipse, kInsufficientCoverage.
Result<EllipseFit, CalibError> fit_ellipse(std::span<const XY> samples, const EllipseFitOptions& options = {});
// The same on samples that carry a reference angle (ignored): no copy of a bench log's samples.
Result<EllipseFit, CalibError> fit_ellipse(std::span<const EolSample> samples, const EllipseFitOptions& options = {});

// Arc covered by the samples as seen from the ellipse of `params`: 360° minus the largest gap between
// consecutive corrected angles (at 0.05° resolution). Used by fit_ellipse and the online estimators.
[[nodiscard]] double coverage_deg(std::span<const XY> samples, const SensorParams& params);

// The corrected angles of the samples on the ellipse of `params` (harmonics ignored), as a histogram.
[[nodiscard]] AngleHistogram angles_on(std::span<const XY> samples, const SensorParams& params);
[[nodiscard]] AngleHistogram angles_on(std::span<const EolSample> samples, const SensorParams& params);

// Per-channel noise σ from the first-order geometric distances of the samples to the ellipse of
// `params`, with `fitted_parameters` degrees of freedom used.
[[nodiscard]] double geometric_noise_sigma(std::span<const XY> samples, const SensorParams& params,
                                           std::size_t fitted_parameters = 5);
[[nodiscard]] double geometric_noise_sigma(std::span<const EolSample> samples, const SensorParams& params,
                                           std::size_t fitted_parameters = 5);

}  // namespace anglegw::calib
