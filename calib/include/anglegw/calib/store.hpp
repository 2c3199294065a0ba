#pragma once
// Versioned JSON calibration store, one file per sensor. Writes are atomic (a temporary file of a
// unique name, fsync, backup hard link, rename, directory fsync); loads validate schema, ranges and a CRC-32 checksum and
// fall back to the last good copy (FILE.bak) with a warning returned to the caller.

#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/model.hpp>
#include <anglegw/common/result.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace anglegw::calib {

// Version 2 records the sensor number and the unit identity; version 1 stores load with the turn
// unknown and no identity.
inline constexpr int kStoreSchemaVersion = 2;
inline constexpr int kOldestStoreSchemaVersion = 1;
inline constexpr std::string_view kStoreSchemaName = "anglegw-calibration";

struct EolRecord {
  std::string method = "nllsq";  // "nllsq", "dft", "ellipse", "manual"
  double temperature_c = 25.0;
  std::string date;              // ISO 8601, UTC
  std::uint64_t sample_count = 0;
  double residual_rms_deg = 0.0;
  double residual_peak_deg = 0.0;
  SensorParams params;           // harmonics stored when non-zero
};

struct SensorCalibration {
  std::string sensor_id;
  int sensor_number = 0;         // the sensor the store is for (0: not recorded, a version-1 store)
  std::string unit_id;           // the sensor unit calibrated (empty: none recorded)
  int format_version = kStoreSchemaVersion;  // as read; written as kStoreSchemaVersion
  std::vector<EolRecord> eol;    // one per temperature
  OnlineState online;
  double zero_offset_deg = 0.0;
  std::int64_t turn_count = 0;   // persisted multi-turn state of the gateway
  double angle_deg = 0.0;        // multi-turn angle (before the zero offset) at the last save
  bool has_turn_state = false;   // turn_count/angle_deg were written by a gateway (not just an EOL run)
  // The gateway that held the store stopped cleanly with a known turn and wrote turn_count/angle_deg
  // as its last act. Every other gateway write (start, periodic, command) says false, so a store
  // left by kill -9, a crash or a power cut never says true.
  bool clean_stop = false;
  RadiusBand radius_band;
  bool harmonic_correction = true;

  [[nodiscard]] CalibrationSet to_set() const;
};

// JSON text with the checksum field set; parse checks schema, version, checksum and that every
// parameter lies within what the estimators accept (kCorrupt, naming the key, e.g.
// "online.d_offset_x"): EOL sets within the model's envelope, online corrections within the online
// bounds of the EOL amplitude, a turn count that is the stored angle's.
[[nodiscard]] std::string serialize_calibration(const SensorCalibration& calibration);
Result<SensorCalibration, CalibError> parse_calibration(std::string_view text);

// Called at each stage of save(): "tmp_written" (after fsync of the temporary file), "backup_linked",
// "renamed", "dir_synced". Tests use it to pause or kill a writer between write and rename.
struct StoreHooks {
  std::function<void(std::string_view stage)> on_stage;
};

// The store of sensor N for the configured path: `path` itself for sensor 1,
// "<stem>.sensor<N><ext>" for the others (anglegw-calib.json -> anglegw-calib.sensor2.json).
[[nodiscard]] std::filesystem::path store_path_for(const std::filesystem::path& path, int sensor_number);

[[nodiscard]] std::filesystem::path backup_path(const std::filesystem::path& path);
// Temporary files of a save are "<path>.tmp.XXXXXX", unique per save (mkstemp): two writers never
// share one. A writer killed before its rename leaves one behind; it is never read.
[[nodiscard]] std::filesystem::path temporary_prefix(const std::filesystem::path& path);

Result<void, CalibError> save_calibration(const std::filesystem::path& path, const SensorCalibration& calibration,
                                          const StoreHooks& hooks = {});

struct LoadedCalibration {
  SensorCalibration calibration;
  std::filesystem::path source;        // the file actually read
  bool from_backup = false;
  std::vector<std::string> warnings;   // log lines for the caller, e.g. why the main file was rejected
};

// kNotFound when neither file exists, kCorrupt when neither is valid (message lists both reasons).
Result<LoadedCalibration, CalibError> load_calibration(const std::filesystem::path& path);

// Whom a store must belong to: the configured sensor number and unit identity.
struct StoreOwner {
  int sensor_number = 1;
  std::string unit_id;          // empty: not configured
  bool accept_foreign = false;  // `run --accept-foreign-store`: another unit's store, with a warning
};
// Whether `loaded` belongs to `owner`: kCorrupt naming the file and the key (sensor_number,
// unit_id) when not; else the warnings to log (no identity recorded, a foreign store accepted).
Result<std::vector<std::string>, CalibError> check_owner(const LoadedCalibration& loaded, const StoreOwner& owner);

}  // namespace anglegw::calib
