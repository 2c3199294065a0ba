#pragma once
// Online (reference-free) estimators, fed with raw samples while the sensor turns. Both start from
// an EOL CalibrationSet and report their result as an OnlineState (a delta to the EOL set at the
// window's temperature) to pass to Corrector::set_online() and to the store. add() never allocates.
// The zero (φy) is unobservable without a reference and is kept from the EOL set.
//
// From scratch (no store: `from_scratch`, the set a guess such as offsets 0 and the first sample's
// radius), an estimator engages from any sensor the model allows — |Δφ| <= 45°, offsets <= 50 % of
// A, amplitude ratio 0.5–2 — instead of judging estimates against the guess: it sorts samples by
// their angle about the running bounding box until it has an estimate, accepts the first one only
// when it covers a full turn and lies inside that envelope (OnlineEnvelope), and applies it without
// the step limits. Until then state().valid is false: the angle of an uncalibrated sensor may be
// degrees off and must not be published as valid.

#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/model.hpp>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace anglegw::calib {

struct OnlineUpdate {
  CalibStatus status = CalibStatus::kPending;  // kOk when this sample produced an accepted update
  bool updated = false;
  bool change_detected = false;      // RLS: this sample showed the sensor changed; memory restarted
  double coverage_deg = 0.0;         // arc covered since the last update
  double quality = 0.0;              // 0..1 (see docs/calibration.md); of the update when updated
  double predicted_error_deg = 0.0;  // RLS: predicted angle error RMS of the estimate
};

// Limits on what an online update may do, as fractions of the EOL amplitude A = √(Ax·Ay) and degrees.
struct OnlineBounds {
  double max_offset_step = 0.05;      // per update: |ΔO| <= 5% A (the step is clamped)
  double max_amplitude_step = 0.05;   // per update: |ΔA|/A <= 5%
  double max_phase_step_deg = 2.0;    // per update: |Δ(Δφ)| <= 2°
  double max_offset_dev = 0.25;       // from EOL: rejected (kOutOfBounds) beyond 25% A
  double max_amplitude_dev = 0.30;    // from EOL: 30%
  double max_phase_dev_deg = 10.0;    // from EOL: 10°
};

// What a sensor can be (the model's envelope), for estimates made from scratch: offsets as fractions
// of the estimate's A = √(Ax·Ay), the amplitude ratio Ax/Ay, |Δφ|. A little beyond the model's
// 50 %, 0.5–2 and 45°, so that noise on a sensor at a limit does not refuse it.
struct OnlineEnvelope {
  double max_offset = 0.55;
  double max_amplitude_ratio = 2.2;  // and at least 1/this
  double max_phase_shift_deg = 48.0;
};

inline constexpr std::size_t kMaxSectors = 72;

struct MinMaxOptions {
  double blend = 0.25;                // IIR weight of a new window estimate (1 = replace)
  double quadrant_window_deg = 2.0;   // samples within ±this of 45/135/225/315° feed M45..M315
  double temperature_gate_c = 5.0;
  OnlineBounds bounds;
  // No EOL set: the first window (a turn about the bounding box) gives offsets and amplitudes only,
  // the second the first estimate, accepted inside the envelope without blending or step limits.
  bool from_scratch = false;
  OnlineEnvelope envelope;
};

namespace detail {
// The active parameters (EOL at the temperature plus the online state) reduced to what sorting a
// sample by its angle needs. They change only with the temperature and with an accepted update,
// not per sample, so the estimators keep them instead of blending them per sample.
struct SectorMap {
  double offset_x = 0.0, offset_y = 0.0, inv_amplitude_x = 1.0, inv_amplitude_y = 1.0;
  double tan_shift = 0.0, inv_cos_shift = 1.0;
  double temperature_c = 0.0;
  bool current = false;
  void refresh(const std::array<TemperaturePoint, kMaxTemperaturePoints>& base, std::size_t base_count,
               double temperature_c, const OnlineState& state) noexcept;
};
}  // namespace detail

// The seed's method: min/max of x and y over a full turn give offsets and amplitudes; the magnitudes
// M of the normalised signals at 45/135/225/315° give Δφ = 2·atan2(M45 − M135, M45 + M135) (M45 and
// M225 averaged, M135 and M315 averaged). Window estimates are blended into the active set by IIR.
class MinMaxEstimator {
 public:
  explicit MinMaxEstimator(const CalibrationSet& base, const MinMaxOptions& options = {});
  OnlineUpdate add(double x, double y, double temperature_c) noexcept;
  [[nodiscard]] const OnlineState& state() const noexcept { return state_; }
  [[nodiscard]] SensorParams params() const noexcept;  // active parameters at the last temperature
  void reset() noexcept;                               // restart the window (keeps the state)

 private:
  void start_window() noexcept;
  [[nodiscard]] OnlineUpdate complete_window(double quality_mismatch) noexcept;
  std::array<TemperaturePoint, kMaxTemperaturePoints> base_{};
  std::size_t base_count_ = 0;
  MinMaxOptions options_;
  OnlineState state_{};
  double last_temperature_c_ = 25.0;
  // window
  double x_min_ = 0.0, x_max_ = 0.0, y_min_ = 0.0, y_max_ = 0.0;
  double t_min_ = 0.0, t_max_ = 0.0, t_sum_ = 0.0;
  std::uint64_t n_ = 0;
  std::array<double, 4> m_sum_{};
  std::array<std::uint32_t, 4> m_n_{};
  std::uint64_t sector_mask_ = 0;  // 36 sectors of 10°
  detail::SectorMap map_{};
  // From scratch: 0 = sorting by the bounding box, 1 = a frame from the first window, 2 = estimated.
  int scratch_stage_ = 0;
  detail::SectorMap scratch_map_{};
};

struct RlsOptions {
  std::size_t sectors = 36;                 // angular sectors (360/sectors degrees each), <= kMaxSectors
  double forgetting = 0.5;                  // weight kept of a sector's previous passes when revisited
  double first_update_coverage_deg = 270.0; // sectors with data before the first update (and after a restart)
  double min_update_coverage_deg = 30.0;    // fresh sectors since the last update for the next one
  double min_coverage_deg = 180.0;          // never update below this (kInsufficientCoverage)
  double temperature_gate_c = 5.0;          // pause when T moved more than this within the window
  double max_condition = 1e8;               // of the (normalised) 5×5 normal equations
  std::size_t min_samples_per_sector = 1;
  // A sector's new pass whose mean conic residual differs from its previous passes' by more than
  // this many standard errors (after change_min_samples samples of each) says the sensor changed
  // (an offset step, a magnet shift): the memory restarts from that pass (0: never).
  double change_sigma = 7.0;
  std::uint32_t change_min_samples = 16;
  OnlineBounds bounds;
  bool from_scratch = false;  // no EOL set (see above)
  OnlineEnvelope envelope;
};

// Recursive least squares on the Heydemann conic A·x² + B·y² + C·xy + D·x + E·y = 1 in coordinates
// normalised by the EOL set. Statistics are kept per angular sector and no sector weighs more than the
// median sector in the fit, so dwelling near one angle cannot wind up the estimate; an update is computed when at
// least min_update_coverage_deg of sectors were refreshed since the previous one. A new pass through a
// sector (previous passes weighted by `forgetting`) starts only after the angle was at least two
// sectors away, so noise jitter at a sector boundary does not restart passes.
class RlsConicEstimator {
 public:
  explicit RlsConicEstimator(const CalibrationSet& base, const RlsOptions& options = {});
  OnlineUpdate add(double x, double y, double temperature_c) noexcept;
  [[nodiscard]] const OnlineState& state() const noexcept { return state_; }
  [[nodiscard]] SensorParams params() const noexcept;
  [[nodiscard]] const OnlineUpdate& last_update() const noexcept { return last_; }
  // True until the first accepted estimate (from scratch) and while re-acquiring after a change.
  [[nodiscard]] bool acquiring() const noexcept { return mode_ != Mode::kTracking; }
  void reset() noexcept;  // forget all sector statistics (keeps the state)

 private:
  enum class Mode : std::uint8_t { kAcquiring, kTracking, kReacquiring };
  OnlineUpdate try_update() noexcept;
  void count_fresh_sectors() noexcept;
  void restart_from(std::size_t sector) noexcept;
  [[nodiscard]] std::size_t sector_of(double x, double y) const noexcept;
  void extend_trail(double x, double y) noexcept;
  [[nodiscard]] bool trail_all_around(double ox, double oy, double ax, double ay, double shift_deg) const noexcept;
  struct Sector {
    std::array<double, 15> hh{};  // upper triangle of Σ h·hᵀ, h = (u², v², uv, u, v)
    std::array<double, 5> h{};    // Σ h (right-hand side: target 1)
    double w = 0.0;               // Σ weights
    std::uint32_t n = 0;          // samples of the current pass
    bool fresh = false;           // refreshed since the last update
    bool armed = true;            // the angle has been >= 2 sectors away since the last pass
    // Change detection: mean conic residual of the previous passes (at this pass's start) and the
    // current pass's sum, both against the model of the last update.
    double old_mean_e = 0.0;
    double old_w = 0.0;
    double sum_e = 0.0;
  };
  // The last fitted conic (normalised coordinates about its own centre a, b) and its residual RMS.
  struct Model {
    bool valid = false;
    std::array<double, 5> w{};
    double a = 0.0, b = 0.0, sigma_e = 0.0;
    [[nodiscard]] double residual(double u, double v) const noexcept {
      const double p = u - a, q = v - b;
      return w[0] * p * p + w[1] * q * q + w[2] * p * q + w[3] * p + w[4] * q - 1.0;
    }
  };
  std::array<TemperaturePoint, kMaxTemperaturePoints> base_{};
  std::size_t base_count_ = 0;
  RlsOptions options_;
  OnlineState state_{};
  OnlineUpdate last_{};
  std::array<Sector, kMaxSectors> sectors_{};
  std::size_t last_sector_ = kMaxSectors;
  std::size_t fresh_sectors_ = 0;  // sectors with `fresh` set
  detail::SectorMap sector_map_{};
  double norm_ox_ = 0.0, norm_oy_ = 0.0, norm_scale_ = 1.0;  // u = (x − ox)/scale
  double t_min_ = 0.0, t_max_ = 0.0, t_sum_ = 0.0;
  std::uint64_t t_n_ = 0;
  double last_temperature_c_ = 25.0;
  Mode mode_ = Mode::kTracking;
  Model model_{};
  bool first_estimate_ = false;  // from scratch, nothing accepted yet
  std::size_t passes_since_accept_ = 0;  // new sector passes since the last accepted update
  // From scratch, what the first estimate was fitted on (sorted in the bounding box's frame): it takes
  // part in the fits, as Σ z·zᵀ, until the sectors sorted by the estimate hold a turn.
  std::array<double, 21> legacy_{};
  bool legacy_valid_ = false;
  // Acquisition: the bounding box of every sample (raw units), and a trail of samples at least 1 % of
  // its diagonal apart (the last 512): the first estimate must see them all around its ellipse.
  double box_x_min_ = INFINITY, box_x_max_ = -INFINITY, box_y_min_ = INFINITY, box_y_max_ = -INFINITY;
  static constexpr std::size_t kTrail = 512;
  std::array<float, 2 * kTrail> trail_{};
  std::size_t trail_count_ = 0, trail_next_ = 0;
  double trail_x_ = NAN, trail_y_ = NAN;
};

}  // namespace anglegw::calib
