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
  // The design (the reference angles actually sampled): coverage, distinct angles (1° apart) and the
  // Cramér–Rao bound of the calibration error for these angles and this noise (design.hpp), over
  // the covered arc and over a turn; the design factor is the arc bound in units of one sample's
  // angle noise σ/A (above 1: ill-conditioned, refused).
  double coverage_deg = 0.0;
  std::size_t distinct_angles = 0;
  double crb_arc_rms_deg = 0.0;
  double crb_turn_rms_deg = 0.0;
  double design_factor = 0.0;
  std::vector<int> dropped_harmonics;  // NLLSQ: orders estimated and dropped as not significant
  std::vector<std::string> warnings;   // e.g. "N=12 allows harmonics up to order 5 only"
};

struct NllsqOptions {
  int harmonic_order = 1;          // 1 = the 6-parameter model; up to kMaxHarmonicOrder
  int max_iterations = 100;
  double tolerance = 1e-12;        // relative step / cost change to stop
  double min_coverage_deg = 180.0; // reference angles must span at least this (largest gap rule)
  // A harmonic order is kept only while its coefficients are significant for the angles actually
  // sampled: Wald statistic (from the fit's covariance) of x's or y's pair above this² (0 keeps
  // all). The least significant order below is dropped and the model refitted, until none is.
  // On a uniform full turn 4 is the DFT's 4-standard-error gate.
  double harmonic_gate_sigma = 4.0;
  // Refuse (kIllConditioned) when the bound over the covered arc exceeds this many single-sample
  // angle noises σ/A (0: never).
  double max_design_factor = 1.0;
};

// Levenberg–Marquardt fit of the model to arbitrary spaced samples (at least 6; reference angles at
// 2K+2 distinct angles 1° apart for K harmonics, 4 for the fundamental). Errors: kTooFewPoints,
// kInsufficientCoverage, kInvalidInput, kDegenerate, kIllConditioned, kNotConverged.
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
