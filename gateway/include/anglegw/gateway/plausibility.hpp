#pragma once
// Whether a decoded sensor sample may be used: x and y present and alive (a stuck ADC repeats
// them), SENSOR_STATUS OK, neither channel at an ADC rail (clipped), the corrected radius in its band (the corrector judges), and no angle
// step faster than max_rate_deg_s (plus a noise allowance) since the last valid frame. Inline: the
// frame path calls it for every sample.

#include <cmath>
#include <cstdint>

#include "anglegw/calib/saturation.hpp"
#include "anglegw/gateway/turn_tracker.hpp"

namespace anglegw::gateway {

enum class SampleFault : std::uint8_t { kNone, kMissing, kStuck, kStatus, kSaturated, kRadius, kStep };

class Plausibility {
 public:
  // The ADC rails of x and y (the configured ADC range, else the raw signals' DBC ranges).
  void set_rails(const calib::RailDetector& rails) noexcept { rails_ = rails; }
  // The raw inputs: presence, stuck (x and y both unchanged `stuck_frames` frames; 0 off), status,
  // the rails.
  [[nodiscard]] SampleFault check_inputs(bool has_x, bool has_y, double x, double y, bool has_status, double status,
                                         int stuck_frames) noexcept {
    if (!has_x || !has_y) return SampleFault::kMissing;
    unchanged_frames_ = (x == last_x_ && y == last_y_) ? unchanged_frames_ + 1 : 0;
    last_x_ = x;
    last_y_ = y;
    if (stuck_frames > 0 && unchanged_frames_ >= stuck_frames) return SampleFault::kStuck;
    if (has_status && status != 0.0) return SampleFault::kStatus;
    if (rails_.at_rail(x, y)) return SampleFault::kSaturated;
    return SampleFault::kNone;
  }
  // The step from the last valid single-turn angle over `gap_s` seconds.
  [[nodiscard]] static bool step_plausible(double angle_deg, double last_deg, double gap_s, double max_rate_deg_s,
                                           double tolerance_deg) noexcept {
    const double step = std::fabs(wrap_angle_deg(angle_deg - last_deg));
    return step <= max_rate_deg_s * gap_s + tolerance_deg;
  }

 private:
  calib::RailDetector rails_;
  double last_x_ = 0.0, last_y_ = 0.0;  // the previous frame's raw inputs
  int unchanged_frames_ = 0;
};

}  // namespace anglegw::gateway
