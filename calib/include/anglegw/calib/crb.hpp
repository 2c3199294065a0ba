#pragma once
// Cramér–Rao bounds for the calibration error (RMS over a turn of the calibrated angle minus the true
// angle, evaluated on noise-free signals) of N samples equally spread over one turn with white noise σ
// on each channel, A = √(Ax·Ay). Derivations in docs/calibration.md.

#include <cstddef>

namespace anglegw::calib {

// With reference angles, zero estimated too: √3·σ/(A·√N) rad.
[[nodiscard]] double crb_reference_rad(double sigma, double amplitude, std::size_t n) noexcept;
// With reference angles, constant part of the error removed: √2·σ/(A·√N) rad.
[[nodiscard]] double crb_reference_no_constant_rad(double sigma, double amplitude, std::size_t n) noexcept;
// Reference-free (ellipse/conic), constant removed (the zero is unobservable): 2·σ/(A·√N) rad.
[[nodiscard]] double crb_reference_free_rad(double sigma, double amplitude, std::size_t n) noexcept;

}  // namespace anglegw::calib
