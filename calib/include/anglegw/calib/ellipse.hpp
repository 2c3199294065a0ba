#pragma once
// Batch ellipse fit for logs without reference angles (offsets, amplitudes, Δφ; the zero is
// unobservable and taken from `phase_y_deg`).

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
};

struct EllipseFit {
  SensorParams params;
  double coverage_deg = 0.0;
  double residual_rms = 0.0;  // RMS of (r − 1), r the corrected radius of the samples
  double condition = 0.0;     // of the normalised normal equations
  std::size_t sample_count = 0;
};

// At least 5 samples. Errors: kTooFewPoints, kInvalidInput, kDegenerate, kIllConditioned,
// kInvalidEllipse, kInsufficientCoverage.
Result<EllipseFit, CalibError> fit_ellipse(std::span<const XY> samples, const EllipseFitOptions& options = {});

// Arc covered by the samples as seen from the ellipse of `params`: 360° minus the largest gap between
// consecutive corrected angles. Used by fit_ellipse and the online estimators.
[[nodiscard]] double coverage_deg(std::span<const XY> samples, const SensorParams& params);

}  // namespace anglegw::calib
