#pragma once
// The independent bench (independent_bench.hpp) meets the product: its parameters as
// calib::SensorParams and the product's calibrated angle (std::atan2, no radius band), for the
// bounds and the errors the tests compute.
#include <anglegw/calib/apply.hpp>

#include "independent_bench.hpp"

namespace anglegw::test::bench {

inline calib::SensorParams sensor_params(const Params6& p) {
  calib::SensorParams s;
  s.offset_x = p[0];
  s.offset_y = p[1];
  s.amplitude_x = p[2];
  s.amplitude_y = p[3];
  s.phase_x_deg = p[4];
  s.phase_y_deg = p[5];
  return s;
}

inline calib::SensorParams sensor_params(const Sensor& s) { return sensor_params(params_of(s)); }

// A corrector of one parameter set, for exact evaluation (std::atan2, no radius band).
inline Result<calib::Corrector, calib::CalibError> corrector_of(const calib::SensorParams& p) {
  calib::CalibrationSet set;
  set.points.push_back({25.0, p});
  set.radius_band = {0.0, 1e9};
  calib::CorrectorOptions o;
  o.arctan = calib::ArctanMethod::kStd;
  return calib::Corrector::create(set, o);
}

// The product's calibrated angle of (x, y) with the parameters p (degrees; 1e9 when p is invalid).
inline double calibrated_deg(const Params6& p, double x, double y) {
  auto c = corrector_of(sensor_params(p));
  return c ? c->apply(x, y, 25.0).angle_deg : 1e9;
}

}  // namespace anglegw::test::bench
