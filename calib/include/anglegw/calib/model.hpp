#pragma once
// Signal model of a two-channel (x, y) Hall angle sensor, shared vocabulary of calib/.
//
//   x = Ax·cos(θ + φx) + Ox + Σ_h (xc_h·cos hθ + xs_h·sin hθ)
//   y = Ay·sin(θ + φy) + Oy + Σ_h (yc_h·cos hθ + ys_h·sin hθ),      h = 2..kMaxHarmonicOrder
//
// θ is the true (reference) angle, Δφ = φy − φx the phase shift (orthogonality error).
// Offsets, amplitudes and harmonic coefficients are in the units of the raw signals; angles that
// reach users are in degrees (names say so), radians inside computations.
// See docs/calibration.md for the derivations.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "anglegw/common/error.hpp"

namespace anglegw::calib {

inline constexpr int kMaxHarmonicOrder = 16;

// Coefficients of one harmonic order h of both signals (raw units, phase relative to θ).
struct HarmonicTerm {
  double x_cos = 0.0;
  double x_sin = 0.0;
  double y_cos = 0.0;
  double y_sin = 0.0;
};

struct SensorParams {
  double offset_x = 0.0;
  double offset_y = 0.0;
  double amplitude_x = 1.0;
  double amplitude_y = 1.0;
  double phase_x_deg = 0.0;
  double phase_y_deg = 0.0;
  // harmonics[h] for h = 2..kMaxHarmonicOrder; entries 0 and 1 are unused and stay zero.
  std::array<HarmonicTerm, kMaxHarmonicOrder + 1> harmonics{};

  // Δφ = φy − φx, in degrees.
  [[nodiscard]] double phase_shift_deg() const noexcept { return phase_y_deg - phase_x_deg; }
  // Highest h with a non-zero harmonic coefficient, or 1 when the signals are pure sinusoids.
  [[nodiscard]] int highest_harmonic() const noexcept;
  // Sets all harmonic coefficients to zero.
  void clear_harmonics() noexcept { harmonics = {}; }
};

// A harmonic of the model as amplitude and phase per channel, for reports.
struct HarmonicInfo {
  int order = 2;
  double amplitude = 0.0;    // RMS of the two channels' amplitudes (counts)
  double phase_deg = 0.0;    // of x: x_h = ax·cos(hθ + φ)
  double amplitude_x = 0.0, phase_x_deg = 0.0;
  double amplitude_y = 0.0, phase_y_deg = 0.0;  // y_h = ay·sin(hθ + φ)
};
[[nodiscard]] std::vector<HarmonicInfo> harmonic_info(const SensorParams& params);

struct XY {
  double x = 0.0;
  double y = 0.0;
};

// Forward model: the noise-free signals at true angle θ (radians). No allocation; used by the simulator.
[[nodiscard]] XY simulate_xy(const SensorParams& params, double theta_rad) noexcept;

// Status of every estimator and of the store. Hot-path sample status is SampleStatus (apply.hpp).
enum class CalibStatus : std::uint8_t {
  kOk = 0,
  kPending,               // online: no update yet (more data needed)
  kTooFewPoints,          // fewer samples than the method needs
  kInsufficientCoverage,  // the samples cover too small an arc
  kBadSpacing,            // DFT: samples not equally spaced over exactly one turn
  kInvalidInput,          // NaN, Inf or absurdly large values
  kDegenerate,            // constant signals, zero amplitude, singular normal equations
  kIllConditioned,        // normal equations too badly conditioned to trust
  kInvalidEllipse,        // conic is not an ellipse (hyperbola, parabola, imaginary)
  kNotConverged,          // iterative solver did not converge
  kOutOfBounds,           // online: estimate too far from the EOL set
  kTemperatureUnstable,   // online: temperature moved more than the gate within the window
  kIoError,               // store: file system error
  kCorrupt,               // store: not JSON, wrong schema, bad checksum or values out of range
  kNotFound,              // store: neither the file nor its backup exists
};

[[nodiscard]] const char* to_string(CalibStatus status) noexcept;

struct CalibError {
  CalibStatus status = CalibStatus::kOk;
  std::string message;
};
// The project's error: kIo for kIoError (the file system refused), else kBadData.
[[nodiscard]] Error to_error(const CalibError& error);

// Checks that parameters are finite and physically possible (amplitudes > 0, |phases| <= 360°,
// |Δφ| < 90°). Returns kOk or kInvalidInput / kDegenerate.
[[nodiscard]] CalibStatus validate(const SensorParams& params) noexcept;

// Angle helpers: wrap into (−180, 180] degrees / (−π, π] radians.
[[nodiscard]] double wrap_deg(double angle_deg) noexcept;
[[nodiscard]] double wrap_rad(double angle_rad) noexcept;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;

}  // namespace anglegw::calib
