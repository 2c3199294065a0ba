#include "anglegw/gateway/calibration_state.hpp"

#include <cmath>

namespace anglegw::gateway {

namespace {

calib::RadiusBand band_of(const config::SensorConfig& config) { return {config.radius_min, config.radius_max}; }

// The EOL sets as the store writes them (for comparison).
std::string eol_text(const calib::SensorCalibration& stored) {
  calib::SensorCalibration eol;
  eol.eol = stored.eol;
  eol.harmonic_correction = stored.harmonic_correction;
  return calib::serialize_calibration(eol);
}

}  // namespace

Result<CalibrationState, Error> CalibrationState::create(const std::optional<calib::SensorCalibration>& stored,
                                                          const config::SensorConfig& config) {
  CalibrationState state;
  state.method_ = config.online;
  if (stored) {
    state.stored_ = *stored;
    state.has_eol_ = !stored->eol.empty();
  }
  state.stored_.sensor_id = std::to_string(config.number);
  state.stored_.sensor_number = config.number;  // the unit_id stays the store's: the unit calibrated
  state.band_ = band_of(config);
  state.base_.radius_band = state.band_;
  if (!state.has_eol_) return state;
  state.base_ = stored->to_set();
  state.base_.zero_offset_deg = 0.0;  // the zero is applied after unwrapping (multi-turn)
  state.base_.radius_band = band_of(config);
  auto corrector = calib::Corrector::create(state.base_);
  if (!corrector) return unexpected(Error::bad_data("calibration store: " + corrector.error().message));
  state.corrector_.emplace(std::move(corrector.value()));
  state.start_estimator();
  return state;
}

void CalibrationState::start_estimator() {
  rls_.reset();
  minmax_.reset();
  // Without an EOL set the base is only a guess (offsets 0, the first sample's radius): the
  // estimators then engage from any sensor the model allows instead of judging against the guess.
  if (method_ == config::OnlineMethod::kRls) {
    calib::RlsOptions options;
    options.from_scratch = !has_eol_;
    rls_.emplace(base_, options);
  }
  if (method_ == config::OnlineMethod::kMinMax) {
    calib::MinMaxOptions options;
    options.from_scratch = !has_eol_;
    minmax_.emplace(base_, options);
  }
}

void CalibrationState::reconfigure(const config::SensorConfig& config) {
  const calib::RadiusBand band = band_of(config);
  // The estimators judge samples by the band too: a new band or method starts them again.
  const bool restart = config.online != method_ || band.min != band_.min || band.max != band_.max;
  band_ = band;
  method_ = config.online;
  if (has_eol_) base_.radius_band = band;
  if (corrector_ && (has_eol_ || online_valid())) corrector_->set_radius_band(band);
  if (restart && corrector_) start_estimator();
}

bool CalibrationState::same_eol_as(const CalibrationState& other) const {
  return has_eol_ == other.has_eol_ && eol_text(stored_) == eol_text(other.stored_);
}

bool CalibrationState::normalise_first_sample(double x, double y, double temperature_c) noexcept {
  const double radius = std::hypot(x, y);
  if (!std::isfinite(radius) || radius <= 0.0) return false;
  calib::CalibrationSet set;
  calib::TemperaturePoint point;
  point.temperature_c = temperature_c;
  point.params.amplitude_x = radius;
  point.params.amplitude_y = radius;
  set.points.push_back(point);  // once, at the first frame of an uncalibrated sensor
  // The guess cannot judge signal quality: until the first accepted estimate every sample whose
  // origin lies inside the ellipse (offsets below the amplitude: the raw angle still winds once per
  // turn) is used for the turn and fed to the estimator, though not published as valid.
  set.radius_band = kGuessBand;
  auto corrector = calib::Corrector::create(set);
  if (!corrector) return false;
  corrector_.emplace(std::move(corrector.value()));
  base_ = std::move(set);
  stored_.eol.clear();
  start_estimator();
  return true;
}

bool CalibrationState::feed_estimator(double x, double y, double temperature_c) noexcept {
  calib::OnlineUpdate update;
  const calib::OnlineState* state = nullptr;
  if (rls_) {
    update = rls_->add(x, y, temperature_c);
    state = &rls_->state();
  } else if (minmax_) {
    update = minmax_->add(x, y, temperature_c);
    state = &minmax_->state();
  } else {
    return false;
  }
  if (!update.updated || !state->valid) return false;
  corrector_->set_online(*state);
  if (!has_eol_) corrector_->set_radius_band(band_);  // calibrated now: the band judges
  quality_ = update.quality;
  return true;
}

bool CalibrationState::reset_online() {
  if (!corrector_) return false;
  corrector_->set_online(calib::OnlineState{});
  if (!has_eol_) corrector_->set_radius_band(kGuessBand);  // back to the guess
  if (has_eol_) {
    base_.online = {};
    start_estimator();  // fresh estimators from the EOL set
  } else {
    if (rls_) rls_->reset();
    if (minmax_) minmax_->reset();
  }
  quality_ = 0.0;
  return true;
}

CalibSource CalibrationState::source() const noexcept {
  const bool online = online_valid();
  if (has_eol_) return online ? CalibSource::kEolOnline : CalibSource::kEol;
  return online ? CalibSource::kOnline : CalibSource::kNone;
}

calib::SensorParams CalibrationState::params_at(double temperature_c) const noexcept {
  return corrector_ ? corrector_->params_at(temperature_c) : calib::SensorParams{};
}

}  // namespace anglegw::gateway
