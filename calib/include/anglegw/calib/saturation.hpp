#pragma once
// Samples at or near the ADC rails. A channel clipped at its rail reads the rail whatever the
// angle, so the sample is off the model's curve; the corrected radius moves little for a few % of
// clipping, so the radius band misses it. Such samples are counted as saturated and never used:
// by `calibrate` and `report`, and per sample by the gateway (at_rail() is inline, no allocation).

namespace anglegw::calib {

struct AdcRange {
  double min = -32768.0;  // the int16 rails of the shipped X_RAW / Y_RAW
  double max = 32767.0;
};

class RailDetector {
 public:
  // "Near": within this fraction of the range of either rail (0.1 %: 65 counts of int16).
  static constexpr double kDefaultMargin = 0.001;

  RailDetector() noexcept : RailDetector(AdcRange{}) {}
  explicit RailDetector(AdcRange range, double margin_fraction = kDefaultMargin) noexcept
      : RailDetector(range, range, margin_fraction) {}
  RailDetector(AdcRange x, AdcRange y, double margin_fraction = kDefaultMargin) noexcept
      : x_(limits(x, margin_fraction)), y_(limits(y, margin_fraction)), range_x_(x), range_y_(y) {}

  // True when x or y is at or beyond its rail (within the margin). NaN is not a rail sample.
  [[nodiscard]] bool at_rail(double x, double y) const noexcept {
    return x <= x_.low || x >= x_.high || y <= y_.low || y >= y_.high;
  }
  [[nodiscard]] const AdcRange& range_x() const noexcept { return range_x_; }
  [[nodiscard]] const AdcRange& range_y() const noexcept { return range_y_; }

 private:
  struct Limits {
    double low, high;
  };
  static Limits limits(AdcRange r, double margin) noexcept {
    return {r.min + margin * (r.max - r.min), r.max - margin * (r.max - r.min)};
  }
  Limits x_, y_;
  AdcRange range_x_, range_y_;
};

}  // namespace anglegw::calib
