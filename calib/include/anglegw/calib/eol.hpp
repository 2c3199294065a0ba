#pragma once
// End-of-line estimators: samples with reference angles (a turntable or an encoder).
// Both estimate the absolute zero too (φx and φy), so that after calibration the output angle equals
// the reference angle. Parameters are returned in SensorParams (phases in degrees).

#include <anglegw/calib/model.hpp>
#include <anglegw/common/result.hpp>

#include <array>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace anglegw::calib {

struct EolSample {
  double reference_deg = 0.0;  // true angle from the reference
  double x = 0.0;
  double y = 0.0;
};

// Parameter order of covariance and std_error: offset_x, offset_y, amplitude_x, amplitude_y,
// phase_x, phase_y (phases in radians, so covariance entries are in raw units and radians).
inline constexpr std::size_t kEolParamCount = 6;

struct EolResult {
  SensorParams params;           // harmonics filled by DFT (and NLLSQ with harmonic_order > 1)
  std::string method;            // "nllsq" or "dft"
  std::size_t sample_count = 0;
  int harmonic_order = 1;        // highest harmonic order estimated (1 = fundamental only)
  std::array<double, kEolParamCount * kEolParamCount> covariance{};  // row-major
  std::array<double, kEolParamCount> std_error{};
  double noise_sigma = 0.0;            // per-axis noise σ estimated from the residuals (raw units)
  double residual_rms = 0.0;           // signal residual RMS over x and y (raw units)
  double residual_peak = 0.0;          // largest |signal residual| (raw units)
  double angle_error_rms_deg = 0.0;    // calibrated angle − reference at the samples, RMS
  double angle_error_peak_deg = 0.0;   // ... peak
  int iterations = 0;                  // LM iterations (0 for DFT)
  std::vector<std::string> warnings;   // e.g. "N=12 allows harmonics up to order 5 only"
};

struct NllsqOptions {
  int harmonic_order = 1;          // 1 = the 6-parameter model; up to kMaxHarmonicOrder
  int max_iterations = 100;
  double tolerance = 1e-12;        // relative step / cost change to stop
  double min_coverage_deg = 180.0; // reference angles must span at least this (largest gap rule)
};

// Levenberg–Marquardt fit of the model to arbitrary spaced samples (at least 6, and 2K+2 for K
// harmonics). Errors: kTooFewPoints, kInsufficientCoverage, kInvalidInput, kDegenerate, kNotConverged.
Result<EolResult, CalibError> fit_nllsq(std::span<const EolSample> samples, const NllsqOptions& options = {});

struct DftOptions {
  // Highest harmonic order to estimate: -1 = automatic (min(8, (N−2)/2)); an explicit K needs N >= 2K+2.
  int harmonic_order = -1;
  // Keep a harmonic order only when its amplitude exceeds this many standard errors (0 keeps all):
  // without it, every estimated harmonic adds noise to the correction.
  double harmonic_threshold_sigma = 4.0;
  double spacing_tolerance_deg = 0.05;  // allowed deviation of each step from 360°/N
};

// DFT over N equally spaced samples covering exactly one turn (any start, either direction).
// N >= 4 for the fundamental alone. Errors: kTooFewPoints, kBadSpacing, kInvalidInput, kDegenerate.
// Convention: C_k = (2/N)·Σ s·cos kθ, S_k = (2/N)·Σ s·sin kθ (docs/calibration.md).
Result<EolResult, CalibError> fit_dft(std::span<const EolSample> samples, const DftOptions& options = {});

}  // namespace anglegw::calib
