#pragma once
// A sensor's calibration while the gateway runs: the store's EOL sets compiled into a Corrector
// (for the temperature of each frame), the online estimator (RLS conic or min/max) that adapts it,
// and, for a sensor without EOL sets, the radius normalisation taken at its first frame so that the
// radius band and the estimators work in the same units as with an EOL set.

#include <optional>
#include <string>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/online.hpp"
#include "anglegw/calib/store.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/gateway/pipeline_values.hpp"

namespace anglegw::gateway {

class CalibrationState {
 public:
  CalibrationState() = default;
  // From the store content (nullopt: none yet); fails when its EOL sets cannot be applied.
  [[nodiscard]] static Result<CalibrationState, Error> create(const std::optional<calib::SensorCalibration>& stored,
                                                               const config::SensorConfig& config);

  // A reload's configuration: the radius band, and the online method (a new one starts from the
  // base set; the online state already applied stays).
  void reconfigure(const config::SensorConfig& config);
  // Whether `other` runs the same EOL sets (a reload keeps this state only then).
  [[nodiscard]] bool same_eol_as(const CalibrationState& other) const;

  // Uncalibrated: at the first usable sample, normalise by its radius. False when there is no
  // corrector and none can be made (a zero or non-finite radius).
  bool ensure(double x, double y, double temperature_c) noexcept {
    return corrector_.has_value() || normalise_first_sample(x, y, temperature_c);
  }
  [[nodiscard]] calib::AngleSample apply(double x, double y, double temperature_c) noexcept {
    return corrector_->apply(x, y, temperature_c);
  }
  // Feeds the online estimator; true when it updated the correction.
  bool adapt(double x, double y, double temperature_c) noexcept {
    return (rls_ || minmax_) && feed_estimator(x, y, temperature_c);
  }
  // RESET_ONLINE: back to the EOL set (or the first-frame normalisation); false without a corrector.
  bool reset_online();

  [[nodiscard]] bool calibrated() const noexcept { return has_eol_ || online_valid(); }
  [[nodiscard]] CalibSource source() const noexcept;
  [[nodiscard]] bool online_active() const noexcept { return online_valid() && (rls_ || minmax_); }
  [[nodiscard]] double quality() const noexcept { return quality_; }
  [[nodiscard]] calib::SensorParams params_at(double temperature_c) const noexcept;
  // Where the EOL table is evaluated for `temperature_c` (clamped to its sets): CALIB_PARAMS'
  // SET_TEMPERATURE. The sensor's temperature itself without a table.
  [[nodiscard]] double table_temperature_c(double temperature_c) const noexcept {
    return corrector_ ? corrector_->table_temperature_c(temperature_c) : temperature_c;
  }
  [[nodiscard]] calib::OnlineState online() const noexcept {
    return corrector_ ? corrector_->online() : calib::OnlineState{};
  }
  [[nodiscard]] bool has_eol() const noexcept { return has_eol_; }
  [[nodiscard]] bool has_corrector() const noexcept { return corrector_.has_value(); }
  // The store content from start-up (EOL records, sensor id, switches), for saves.
  [[nodiscard]] const calib::SensorCalibration& stored() const noexcept { return stored_; }

 private:
  [[nodiscard]] bool online_valid() const noexcept { return corrector_ && corrector_->online().valid; }
  bool normalise_first_sample(double x, double y, double temperature_c) noexcept;
  bool feed_estimator(double x, double y, double temperature_c) noexcept;
  void start_estimator();

  // Radius band of the first-sample guess (no EOL set, no estimate yet): only the origin outside.
  static constexpr calib::RadiusBand kGuessBand{0.02, 50.0};

  calib::SensorCalibration stored_;
  calib::RadiusBand band_{};    // the configured band
  calib::CalibrationSet base_;  // what the estimators start from (EOL set or normalisation)
  bool has_eol_ = false;
  config::OnlineMethod method_ = config::OnlineMethod::kOff;
  std::optional<calib::Corrector> corrector_;
  std::optional<calib::RlsConicEstimator> rls_;
  std::optional<calib::MinMaxEstimator> minmax_;
  double quality_ = 0.0;
};

}  // namespace anglegw::gateway
