#pragma once
// Apply path (per sample, no allocation): offset removal, normalisation, orthogonality correction,
// arctangent, optional harmonic correction, zero, and the radius check.
//
//   x1 = (x − Ox)/Ax, y1 = (y − Oy)/Ay,  x3 = (x1 − sin Δφ·y1)/cos Δφ,  y3 = y1
//   ψ = atan2(y3, x3) = θ + φy;  angle = wrap(ψ − φy + c(ψ) − zero_offset),  r = √(x3² + y3²)
//
// c(ψ) is the angle-domain harmonic correction derived from the signal harmonics (docs/calibration.md).

#include <anglegw/calib/model.hpp>
#include <anglegw/common/result.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace anglegw::calib {

enum class SampleStatus : std::uint8_t {
  kOk = 0,
  kInvalidInput,   // x or y NaN/Inf: angle and radius are 0, never NaN (a NaN temperature keeps the last one)
  kRadiusLow,      // r below the band: magnet loss, broken wire; angle computed but must not be used
  kRadiusHigh,     // r above the band: saturation, short; angle computed but must not be used
};
[[nodiscard]] const char* to_string(SampleStatus status) noexcept;

struct AngleSample {
  double angle_rad = 0.0;  // (−π, π]
  double angle_deg = 0.0;  // (−180, 180]
  double radius = 0.0;     // corrected radius, 1 for a perfect calibration
  SampleStatus status = SampleStatus::kInvalidInput;
  [[nodiscard]] bool ok() const noexcept { return status == SampleStatus::kOk; }
};

struct RadiusBand {
  double min = 0.6;
  double max = 1.4;
};

// EOL parameters measured at one temperature.
struct TemperaturePoint {
  double temperature_c = 25.0;
  SensorParams params;
};

// Online adaptation, stored as a change relative to the EOL set at temperature_c; applied at any
// temperature T as eol(T) + delta (the shape of the temperature table is kept).
struct OnlineState {
  bool valid = false;
  double temperature_c = 25.0;
  double d_offset_x = 0.0;
  double d_offset_y = 0.0;
  double d_amplitude_x = 0.0;
  double d_amplitude_y = 0.0;
  double d_phase_shift_deg = 0.0;  // Δφ change; φy (the zero) is kept, φx = φy − Δφ
  double quality = 0.0;            // of the last accepted update, 0..1
  std::uint64_t updates = 0;
};

inline constexpr std::size_t kMaxTemperaturePoints = 16;

struct CalibrationSet {
  std::vector<TemperaturePoint> points;  // any order; at least one; at most kMaxTemperaturePoints
  OnlineState online;
  double zero_offset_deg = 0.0;  // subtracted from the calibrated angle (e.g. steering centre)
  RadiusBand radius_band;
  bool harmonic_correction = true;  // apply the harmonic terms of the points, when present

  // EOL parameters at temperature_c: linear interpolation between neighbours, clamped outside.
  [[nodiscard]] SensorParams eol_params_at(double temperature_c) const;
  // eol_params_at(T) plus the online delta when online.valid.
  [[nodiscard]] SensorParams params_at(double temperature_c) const;
};

enum class ArctanMethod : std::uint8_t { kFast, kStd };

struct CorrectorOptions {
  ArctanMethod arctan = ArctanMethod::kFast;
  // Entries of the angle-domain harmonic correction table per temperature point (linear interpolation;
  // 2048 keeps the interpolation error below 1e-4° for 2% harmonics up to order 8).
  std::size_t correction_table_size = 2048;
};

// Compiled, allocation-free form of a CalibrationSet. apply() caches the coefficients for the last
// temperature; a new temperature costs one interpolation (tens of ns), the same one is free.
class Corrector {
 public:
  // Fails (kInvalidInput/kDegenerate/kTooFewPoints) for an empty or invalid set. Allocates (tables).
  static Result<Corrector, CalibError> create(const CalibrationSet& set, const CorrectorOptions& options = {});

  AngleSample apply(double x, double y, double temperature_c) noexcept;
  // At the temperature of the previous call (or of the first point).
  AngleSample apply(double x, double y) noexcept;

  void set_online(const OnlineState& online) noexcept;
  void set_zero_offset_deg(double zero_offset_deg) noexcept;
  void set_radius_band(RadiusBand band) noexcept;
  [[nodiscard]] const OnlineState& online() const noexcept { return online_; }
  [[nodiscard]] double zero_offset_deg() const noexcept { return zero_offset_deg_; }
  [[nodiscard]] RadiusBand radius_band() const noexcept { return band_; }
  // Parameters in use at temperature_c (EOL interpolated + online delta).
  [[nodiscard]] SensorParams params_at(double temperature_c) const noexcept;
  // The temperature the table is evaluated at for temperature_c: clamped to the range of its
  // points (outside it the nearest set is used as it is). What CALIB_PARAMS' SET_TEMPERATURE must
  // show ("the interpolation point in use"), not the sensor's own temperature.
  [[nodiscard]] double table_temperature_c(double temperature_c) const noexcept;
  // True when a harmonic correction table is applied.
  [[nodiscard]] bool harmonic_correction() const noexcept { return table_size_ > 0; }

 private:
  Corrector() = default;
  struct Coefficients {
    double offset_x = 0.0, offset_y = 0.0, inv_amplitude_x = 1.0, inv_amplitude_y = 1.0;
    double tan_shift = 0.0, inv_cos_shift = 1.0;  // x3 = x1·inv_cos − y1·tan
    double zero_rad = 0.0;                        // φy + zero_offset
    std::size_t table0 = 0, table1 = 0;           // offsets into tables_ of the neighbours
    double table_w = 0.0;                         // weight of table1
  };
  void prepare(double temperature_c) noexcept;
  void compute(double temperature_c, Coefficients& out) const noexcept;
  AngleSample evaluate(double x, double y) const noexcept;

  struct Point {
    double temperature_c = 0.0;
    SensorParams params;
  };
  std::array<Point, kMaxTemperaturePoints> points_{};
  std::size_t point_count_ = 0;
  std::vector<double> tables_;  // point_count_ × (table_size_ + 1), built by create()
  std::size_t table_size_ = 0;
  OnlineState online_{};
  double zero_offset_deg_ = 0.0;
  RadiusBand band_{};
  ArctanMethod arctan_ = ArctanMethod::kFast;
  double cached_temperature_c_ = 0.0;
  Coefficients coef_{};
};

// Fast arctangent: octant reduction, reduction to |u| <= tan(π/8), odd minimax polynomial.
// Worst-case error vs a long-double reference over a dense sweep: kFastAtan2MaxErrorRad
// (measured by tests/unit/calib/apply_test.cpp). atan2(0, 0) = 0; NaN in, NaN out.
[[nodiscard]] double fast_atan2(double y, double x) noexcept;
inline constexpr double kFastAtan2MaxErrorRad = 2e-10;  // bound asserted by the tests (≈1.1e-8°)

}  // namespace anglegw::calib
