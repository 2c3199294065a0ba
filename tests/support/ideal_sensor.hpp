#pragma once
// An independent SENSOR_RAW generator for the gateway tests: an ideal Hall sensor
// (x = A·cos θ, y = A·sin θ, rounded to counts) written with the real codec and sealed with the
// real E2E, at any angle the test asks for. Not the simulator: the tests that use it decide the
// shaft's motion themselves (restarts at any point of a sweep, hours of log time at 10 ms).

#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/dbc/loaded.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::test {

class IdealSensor {
 public:
  static constexpr double kAmplitudeCounts = 12000.0;

  // False when the shipped DBC or its roles cannot be loaded (never, in a working tree).
  bool open() {
    auto dbc = dbc::load_dbc("", false);
    if (!dbc) return false;
    dbc_ = std::move(dbc.value());
    auto resolved = protocol::ResolvedRoles::resolve(
        protocol::default_role_map(1), std::vector<protocol::DbcSource>{{"anglegw.dbc", &dbc_->database, &dbc_->codec}});
    if (!resolved) return false;
    roles_ = std::make_unique<protocol::ResolvedRoles>(std::move(resolved.value()));
    sealer_ = protocol::E2eSealer(roles_->message(protocol::MessageSlot::kSensorRaw)->e2e);
    return true;
  }

  // The SENSOR_RAW frame of the shaft at `angle_deg`, stamped `timestamp_ns`, with the next counter.
  protocol::Frame frame(double angle_deg, std::int64_t timestamp_ns) {
    const double rad = angle_deg * std::numbers::pi / 180.0;
    protocol::Frame frame;
    roles_->prepare(protocol::MessageSlot::kSensorRaw, frame);
    roles_->write(protocol::Role::kRawX, std::round(kAmplitudeCounts * std::cos(rad)), frame.payload());
    roles_->write(protocol::Role::kRawY, std::round(kAmplitudeCounts * std::sin(rad)), frame.payload());
    sealer_.seal(frame.payload());
    frame.timestamp_ns = timestamp_ns;
    return frame;
  }

  [[nodiscard]] const protocol::ResolvedRoles& roles() const { return *roles_; }

  // An EOL store with this sensor's exact parameters.
  static calib::SensorCalibration store() {
    calib::SensorCalibration calibration;
    calibration.sensor_id = "1";
    calib::EolRecord record;
    record.method = "manual";
    record.date = "2026-12-18T00:00:00Z";
    record.params.amplitude_x = kAmplitudeCounts;
    record.params.amplitude_y = kAmplitudeCounts;
    calibration.eol.push_back(record);
    return calibration;
  }

 private:
  std::unique_ptr<dbc::LoadedDbc> dbc_;
  std::unique_ptr<protocol::ResolvedRoles> roles_;
  protocol::E2eSealer sealer_{protocol::E2eConfig{}};
};

}  // namespace anglegw::test
