#pragma once
// `anglegw calibrate`: EOL calibration from a bench log (or a live capture collected into an EolLog).
//
//   nllsq    Levenberg–Marquardt fit of the model (with harmonics) to every paired sample; any bench.
//   dft      DFT over the N equally spaced positions of a stepping bench, the samples at each position
//            averaged (all turns); fails naming the missing positions otherwise.
//   ellipse  conic fit of the raw samples, no reference needed; the zero is not observable (kept from
//            the store when there is one).
//   minmax   the seed's method over the whole log: offsets and amplitudes from the extremes, Δφ from
//            the magnitudes at 45/135/225/315°; no reference needed.
//
// Samples are grouped by temperature first: explicit bin edges, or automatic clustering (1 °C bins
// holding at least 1 % of the samples, neighbours merged; samples in sparse bins, e.g. the ramps
// between plateaus, are left out). One parameter set per group; together they form the store's
// temperature table. Samples whose corrected radius falls outside the band after a first fit are
// rejected and the set refitted. Samples at the ADC rails are never used (nor, on a stepping
// bench, the other samples of their position); a design that does not determine the method's model
// (too few distinct angles, an ill-conditioned arc) is refused. Memory: 32 bytes per sample kept
// beside the log's own 24.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/model.hpp"
#include "anglegw/calib/store.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/eol/pairing.hpp"

namespace anglegw::eol {

enum class CalibMethod : std::uint8_t { kNllsq, kDft, kEllipse, kMinMax };
[[nodiscard]] const char* to_string(CalibMethod method) noexcept;
[[nodiscard]] std::optional<CalibMethod> parse_calib_method(std::string_view name) noexcept;
[[nodiscard]] bool needs_reference(CalibMethod method) noexcept;

struct CalibrateOptions {
  CalibMethod method = CalibMethod::kNllsq;
  PairingOptions pairing;
  std::vector<double> temperature_edges;  // explicit bin edges (°C); empty: automatic clustering
  bool split_temperature = true;          // false: one set from all samples
  int harmonic_order = -1;                // -1: nllsq 5, dft automatic; 1: fundamental only
  calib::RadiusBand radius_band{0.8, 1.2};
  double min_set_fraction = 0.05;         // groups smaller than this fraction of the largest are dropped
  // Reference-free methods: the zero (φy) is taken from this set at the group's temperature.
  std::optional<calib::CalibrationSet> previous;
};

struct CalibrationSetResult {
  double temperature_c = 25.0;  // mean over the set's samples
  double temperature_min_c = 25.0, temperature_max_c = 25.0;
  std::size_t samples = 0;          // used in the fit
  std::size_t positions = 0;        // dft: averaged positions
  std::size_t rejected_radius = 0;
  calib::SensorParams params;
  bool has_zero = false;            // the method estimated the zero (φy)
  std::optional<double> residual_rms_deg;   // calibrated angle − reference (constant removed when !has_zero)
  std::optional<double> residual_peak_deg;
  // Cramér–Rao bound on the calibration error for exactly these samples' angles and this noise
  // (Fisher information of the design, calib/design.hpp), RMS over the arc they cover; and over a
  // full turn (the same on a full turn; larger when the arc is partial: extrapolation).
  double crb_rms_deg = 0.0;
  double crb_turn_rms_deg = 0.0;
  // Per-channel noise σ (counts) from what the model cannot explain: the scatter at rest on a
  // stepping bench, else the fit's residuals with their degrees of freedom (noise_source says which).
  double noise_sigma = 0.0;
  std::string noise_source;
  double coverage_deg = 0.0;
  std::size_t distinct_angles = 0;  // of the samples used, 1° apart
  std::vector<std::string> warnings;
};

struct CalibrateResult {
  CalibMethod method = CalibMethod::kNllsq;
  BenchKind bench = BenchKind::kContinuous;
  bool has_reference = false;        // the log held REF_ANGLE frames
  std::vector<CalibrationSetResult> sets;  // ascending temperature
  std::size_t log_samples = 0;       // valid SENSOR_RAW samples in the log
  std::size_t paired = 0, unpaired = 0;
  std::size_t rejected_e2e = 0, rejected_reference_e2e = 0, rejected_status = 0, rejected_radius = 0;
  std::size_t rejected_saturated = 0;    // samples at or near the ADC rails (EolLog::saturated)
  std::size_t excluded_temperature = 0;  // between plateaus (sparse temperature bins)
  std::vector<std::string> warnings;
  [[nodiscard]] std::size_t rejected() const {
    return rejected_e2e + rejected_reference_e2e + rejected_status + rejected_radius + rejected_saturated;
  }
  // The set nearest 25 °C (the top-level fields of the JSON).
  [[nodiscard]] const CalibrationSetResult& primary() const;
};

[[nodiscard]] Result<CalibrateResult, Error> calibrate(const EolLog& log, const CalibrateOptions& options);

// Group index per temperature (−1: left out). Edges given: bins between them; else clustering.
[[nodiscard]] std::vector<int> temperature_groups(std::span<const double> temperatures_c,
                                                  std::span<const double> edges);

// One JSON object on one line (see docs/calibration.md for the fields).
[[nodiscard]] std::string calibrate_json(const CalibrateResult& result);
// The human summary table (several lines, ends with a newline).
[[nodiscard]] std::string calibrate_table(const CalibrateResult& result);

// Which unit the new sets are of (`calibrate --unit-id`, or the config's [[sensor]] unit_id).
struct MergeIdentity {
  std::string unit_id;   // empty: keep the store's
  bool replace = false;  // --replace: the existing EOL sets were dropped
};
// The store after merging `result` into `existing` (or a new one): EOL records within
// `merge_tolerance_c` of a new set are replaced, the others kept; turn state, zero offset, online
// state, radius band and harmonic switch are kept. It records `sensor` and the unit. Sets of
// another unit are never merged: a store of unit A refuses unit B's sets unless `replace`, and then
// A's online state goes and the turn is unknown. Fails beyond kMaxTemperaturePoints records.
[[nodiscard]] Result<calib::SensorCalibration, Error> merge_calibration(
    const std::optional<calib::SensorCalibration>& existing, const CalibrateResult& result, int sensor,
    const std::string& date_iso, double merge_tolerance_c = 5.0, const MergeIdentity& identity = {});

[[nodiscard]] std::string utc_now_iso8601();

}  // namespace anglegw::eol
