#pragma once
// EOL bench data: collects the sensor samples (SENSOR_RAW), the reference encoder (REF_ANGLE) and
// the gateway's CALIB_PARAMS from a frame stream (a log or a live capture), with E2E and
// status checks, and pairs each sensor sample with a reference angle:
//
//   stepping bench   a sample is paired when the REF_ANGLE frames just before and just after it
//                    both say REF_IN_POSITION = 1 at the same angle, each at most `window_ms`
//                    away: a real encoder sends only cyclically and on arrival, not when the
//                    table starts moving, so the latest in-position frame alone does not prove
//                    the table still rests (samples of the next move would pair with the old
//                    position). A frame saying "moving" off the encoder's cycle (no frame one
//                    cycle before or after it) is a departure frame, sent when the table left
//                    (as the simulator does by default): the samples before it still rest;
//   continuous bench (REF_IN_POSITION = 0) the unwrapped reference angle is interpolated linearly
//                    at the sample time + `latency_ms` (REF_ANGLE reports the angle `latency_ms`
//                    late); the two REF_ANGLE frames around that time must be at most
//                    `max_gap_ms` apart.
//
// The bench kind is detected from the log (any REF_IN_POSITION = 1 frame: stepping) unless forced.
// On a stepping bench the samples taken while the table moves are unpaired (linear interpolation
// over an accelerating move would be wrong by tenths of a degree).
//
// Samples are kept compact (24 bytes: float channels, exact for ADC codes up to ±2^24); samples at
// or near the ADC rails (the DBC signal's range or a configured one) are kept, flagged saturated
// and counted, and never used by the fits.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "anglegw/calib/saturation.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "anglegw/protocol/frame.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/roles.hpp"

namespace anglegw::eol {

struct RawSample {
  std::int64_t timestamp_ns = 0;
  float x = 0.0f;
  float y = 0.0f;
  float temperature_c = 25.0f;  // the last valid one when the frame has none
  bool saturated = false;       // x or y at or near an ADC rail: counted, never used
};

struct ReferenceSample {
  std::int64_t timestamp_ns = 0;
  double angle_deg = 0.0;  // as sent, [0, 360)
  bool in_position = false;
};

// One CALIB_PARAMS snapshot (the gateway's active parameters), for the report's "online over time".
struct ParamsSample {
  std::int64_t timestamp_ns = 0;
  double offset_x = 0.0, offset_y = 0.0, amplitude_x = 0.0, amplitude_y = 0.0;
  double phase_shift_deg = 0.0, zero_offset_deg = 0.0, temperature_c = 0.0;
  int source = 0;  // CALIB_SOURCE
};

struct EolLog {
  std::vector<RawSample> samples;       // accepted SENSOR_RAW frames with SENSOR_STATUS = OK (saturated ones flagged)
  std::vector<ReferenceSample> references;  // accepted REF_ANGLE frames
  std::vector<ParamsSample> params;     // one per complete CALIB_PARAMS page cycle
  std::uint64_t frames = 0;             // every frame seen
  std::uint64_t sensor_frames = 0;      // SENSOR_RAW frames (all)
  std::uint64_t reference_frames = 0;   // REF_ANGLE frames (all)
  std::uint64_t rejected_e2e = 0;       // SENSOR_RAW rejected by E2E (CRC, length, repeated counter)
  std::uint64_t rejected_reference_e2e = 0;  // REF_ANGLE rejected by E2E
  std::uint64_t rejected_status = 0;    // SENSOR_RAW with SENSOR_STATUS != OK or undecodable
  std::uint64_t saturated = 0;          // samples with x or y at or near an ADC rail (flagged in `samples`)
  std::uint64_t malformed_lines = 0;    // malformed records skipped (--skip-malformed)
  std::uint64_t skipped_lines = 0;      // comments, other events and objects of the log
  std::vector<std::string> first_errors;  // "file:line:col: reason" of the first malformed records
  double reference_cycle_ms = 0.0;      // REF_ANGLE's GenMsgCycleTime (0: not declared)
};

// Feeds frames of one sensor into an EolLog. `roles` must outlive the collector. The ADC rails are
// `adc_range` for both channels when given, else each channel's signal range (raw_x, raw_y).
class EolCollector {
 public:
  explicit EolCollector(const protocol::ResolvedRoles& roles, std::optional<calib::AdcRange> adc_range = std::nullopt);
  void add(const protocol::Frame& frame);
  [[nodiscard]] const EolLog& log() const { return log_; }
  [[nodiscard]] EolLog take() { return std::move(log_); }

 private:
  const protocol::ResolvedRoles* roles_;
  calib::RailDetector rails_;
  protocol::E2eChecker sensor_e2e_, reference_e2e_, params_e2e_;
  bool check_sensor_ = false, check_reference_ = false, check_params_ = false;
  double last_temperature_c_ = 25.0;
  ParamsSample pending_{};
  unsigned pages_seen_ = 0;  // bit per CALIB_PARAMS page 0..6
  EolLog log_;
};

// Reads a log ('-' = stdin; candump, ASC or BLF) through an EolCollector. A malformed record is an
// error unless options.skip_malformed counts it. The ADC rails are `adc_range` when given (see
// EolCollector).
[[nodiscard]] Result<EolLog, Error> read_eol_log(const std::string& path, const protocol::ResolvedRoles& roles,
                                                const protocol::LogReadOptions& options = {},
                                                std::optional<calib::AdcRange> adc_range = std::nullopt);

enum class BenchKind : std::uint8_t { kAuto, kStepping, kContinuous };
[[nodiscard]] const char* to_string(BenchKind kind) noexcept;  // "auto", "stepping", "continuous"

struct PairingOptions {
  BenchKind bench = BenchKind::kAuto;
  double window_ms = 20.0;    // stepping: largest distance of the two in-position REF_ANGLE frames around a sample
  double latency_ms = 0.0;    // continuous: REF_ANGLE(t + latency) is the angle at sample time t
  double max_gap_ms = 50.0;   // continuous: largest gap between the two REF_ANGLE frames interpolated
  double cycle_ms = 0.0;      // stepping: REF_ANGLE's cycle, to tell departure frames (0: none known)
};

struct PairedSample {
  std::int64_t timestamp_ns = 0;
  double x = 0.0, y = 0.0, temperature_c = 25.0;
  double reference_deg = 0.0;  // stepping: as sent [0, 360); continuous: unwrapped
  int position = -1;           // stepping: index of the in-position run; -1 for continuous
  std::size_t sample_index = 0;  // index of the sample in timestamp order
};

struct PairingResult {
  BenchKind bench = BenchKind::kContinuous;  // as detected or forced (never kAuto)
  std::vector<PairedSample> paired;
  std::size_t unpaired = 0;   // samples without a usable reference
  std::size_t positions = 0;  // stepping: in-position runs seen
};

[[nodiscard]] PairingResult pair_samples(std::span<const RawSample> samples,
                                         std::span<const ReferenceSample> references,
                                         const PairingOptions& options = {});

// The same without a copy of the samples: `samples` in time order; paired(index, reference_deg,
// position) is called for every paired sample, in order. What calibrate and report use.
struct PairingSummary {
  BenchKind bench = BenchKind::kContinuous;
  std::size_t paired = 0, unpaired = 0, positions = 0;
};
PairingSummary pair_each(std::span<const RawSample> samples, std::span<const ReferenceSample> references,
                         const PairingOptions& options,
                         const std::function<void(std::size_t, double, std::int32_t)>& paired);

}  // namespace anglegw::eol
