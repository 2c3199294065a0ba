// anglegw calibrate: the JSON line, the human table and the merge into the calibration store.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>

#include "anglegw/eol/calibrate.hpp"

namespace anglegw::eol {

namespace {

using calib::kDegPerRad;

nlohmann::json optional_number(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

nlohmann::json set_json(const CalibrationSetResult& set) {
  nlohmann::json j;
  const calib::SensorParams& p = set.params;
  j["temperature_c"] = set.temperature_c;
  j["temperature_min_c"] = set.temperature_min_c;
  j["temperature_max_c"] = set.temperature_max_c;
  j["samples"] = set.samples;
  j["offset_x"] = p.offset_x;
  j["offset_y"] = p.offset_y;
  j["amplitude_x"] = p.amplitude_x;
  j["amplitude_y"] = p.amplitude_y;
  j["phase_x_deg"] = p.phase_x_deg;
  j["phase_y_deg"] = p.phase_y_deg;
  j["phase_shift_deg"] = p.phase_shift_deg();
  j["zero_deg"] = set.has_zero ? nlohmann::json(p.phase_y_deg) : nlohmann::json(nullptr);
  nlohmann::json harmonics = nlohmann::json::array();
  for (const calib::HarmonicInfo& h : calib::harmonic_info(p)) {
    harmonics.push_back({{"order", h.order},
                         {"amplitude", h.amplitude},
                         {"phase", h.phase_deg},
                         {"amplitude_x", h.amplitude_x},
                         {"phase_x_deg", h.phase_x_deg},
                         {"amplitude_y", h.amplitude_y},
                         {"phase_y_deg", h.phase_y_deg}});
  }
  j["harmonics"] = harmonics;
  j["residual_rms_deg"] = optional_number(set.residual_rms_deg);
  j["residual_peak_deg"] = optional_number(set.residual_peak_deg);
  j["crb_rms_deg"] = set.crb_rms_deg;
  j["crb_turn_rms_deg"] = set.crb_turn_rms_deg;
  j["noise_sigma"] = set.noise_sigma;
  j["noise_source"] = set.noise_source;
  j["coverage_deg"] = set.coverage_deg;
  j["distinct_angles"] = set.distinct_angles;
  j["rejected_radius"] = set.rejected_radius;
  if (set.positions > 0) j["positions"] = set.positions;
  j["warnings"] = set.warnings;
  return j;
}

std::string line(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string line(const char* format, ...) {
  char buffer[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  return buffer;
}

}  // namespace

std::string calibrate_json(const CalibrateResult& result) {
  nlohmann::json j = set_json(result.primary());
  j["method"] = to_string(result.method);
  j["bench"] = result.has_reference ? to_string(result.bench) : "none";
  j["log_samples"] = result.log_samples;
  j["paired"] = result.paired;
  j["unpaired"] = result.unpaired;
  j["rejected"] = result.rejected();
  j["rejected_e2e"] = result.rejected_e2e;
  j["rejected_reference_e2e"] = result.rejected_reference_e2e;
  j["rejected_status"] = result.rejected_status;
  j["rejected_radius"] = result.rejected_radius;
  j["rejected_saturated"] = result.rejected_saturated;
  j["excluded_temperature"] = result.excluded_temperature;
  std::size_t samples = 0;
  for (const auto& s : result.sets) samples += s.samples;
  j["samples"] = samples;
  j["sets"] = result.sets.size();
  nlohmann::json table = nlohmann::json::array();
  for (const auto& s : result.sets) table.push_back(set_json(s));
  j["temperature_table"] = table;
  std::vector<std::string> warnings = result.warnings;
  for (const auto& s : result.sets)
    for (const auto& w : s.warnings) warnings.push_back(w);
  j["warnings"] = warnings;
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string calibrate_table(const CalibrateResult& result) {
  std::string out;
  out += line("anglegw calibrate: method %s, %s, %zu set%s\n", to_string(result.method),
              result.has_reference ? (std::string(to_string(result.bench)) + " bench").c_str() : "no reference",
              result.sets.size(), result.sets.size() == 1 ? "" : "s");
  out += line("  samples: %zu in the log, %zu paired, %zu unpaired, %zu rejected (E2E %zu, reference E2E %zu, "
              "status %zu, saturated %zu, radius %zu), %zu between temperature plateaus\n",
              result.log_samples, result.paired, result.unpaired, result.rejected(), result.rejected_e2e,
              result.rejected_reference_e2e, result.rejected_status, result.rejected_saturated, result.rejected_radius,
              result.excluded_temperature);
  // Widths in bytes: "°", "Δ" and "φ" take two bytes each but one column.
  out += line("  %9s %7s %9s %9s %9s %9s %11s %9s %10s %10s %10s\n", "T[°C]", "N", "Ox", "Oy", "Ax", "Ay", "Δφ[°]",
              "zero[°]", "rms[°]", "peak[°]", "CRB[°]");
  const auto num = [](const std::optional<double>& v, const char* f) {
    return v ? line(f, *v) : std::string("-");
  };
  for (const auto& s : result.sets) {
    const calib::SensorParams& p = s.params;
    out += line("  %8.2f %7zu %9.2f %9.2f %9.2f %9.2f %8.4f %8s %9s %9s %9.5f\n", s.temperature_c, s.samples,
                p.offset_x, p.offset_y, p.amplitude_x, p.amplitude_y, p.phase_shift_deg(),
                s.has_zero ? line("%.4f", p.phase_y_deg).c_str() : "-", num(s.residual_rms_deg, "%.4f").c_str(),
                num(s.residual_peak_deg, "%.4f").c_str(), s.crb_rms_deg);
    for (const calib::HarmonicInfo& h : calib::harmonic_info(p)) {
      out += line("  %8s harmonic %d: x %.2f counts @ %.1f°, y %.2f counts @ %.1f°\n", "", h.order, h.amplitude_x,
                  h.phase_x_deg, h.amplitude_y, h.phase_y_deg);
    }
  }
  for (const auto& s : result.sets)
    out += line("  %8.2f°C: noise σ %.3f counts (%s); %.0f° covered, %zu distinct angles; CRB over a turn %.5f°\n",
                s.temperature_c, s.noise_sigma, s.noise_source.c_str(), s.coverage_deg, s.distinct_angles,
                s.crb_turn_rms_deg);
  out += "  Ox, Oy, Ax, Ay in counts; Δφ = φy − φx; rms/peak: calibrated angle − reference (includes the noise"
         " of each sample); CRB: bound on the calibration error over the covered arc, not comparable with rms\n";
  for (const auto& w : result.warnings) out += "  warning: " + w + "\n";
  for (const auto& s : result.sets)
    for (const auto& w : s.warnings) out += line("  warning (%.1f °C): ", s.temperature_c) + w + "\n";
  return out;
}

Result<calib::SensorCalibration, Error> merge_calibration(const std::optional<calib::SensorCalibration>& existing,
                                                                const CalibrateResult& result, int sensor,
                                                                const std::string& date_iso,
                                                                double merge_tolerance_c,
                                                                const MergeIdentity& identity) {
  calib::SensorCalibration store;
  if (existing) store = *existing;
  else store.sensor_id = "sensor" + std::to_string(sensor);
  store.sensor_number = sensor;
  if (!identity.unit_id.empty()) {
    if (existing && !existing->unit_id.empty() && existing->unit_id != identity.unit_id) {
      if (!identity.replace)
        return unexpected(Error::bad_data("\"unit_id\" = \"" + existing->unit_id + "\": the store holds another unit's sets (not \"" +
                                          identity.unit_id + "\"); --replace starts it anew for this unit"));
      store.online = calib::OnlineState{};  // the other unit's drift
      store.has_turn_state = true;          // a new unit on the shaft: which turn it is on is unknown
      store.clean_stop = false;
    }
    store.unit_id = identity.unit_id;
  }
  for (const CalibrationSetResult& set : result.sets) {
    std::erase_if(store.eol, [&](const calib::EolRecord& r) {
      return std::fabs(r.temperature_c - set.temperature_c) <= merge_tolerance_c;
    });
  }
  for (const CalibrationSetResult& set : result.sets) {
    calib::EolRecord r;
    r.method = to_string(result.method);
    r.temperature_c = set.temperature_c;
    r.date = date_iso;
    r.sample_count = set.samples;
    r.residual_rms_deg = set.residual_rms_deg.value_or(0.0);
    r.residual_peak_deg = set.residual_peak_deg.value_or(0.0);
    r.params = set.params;
    store.eol.push_back(r);
  }
  std::sort(store.eol.begin(), store.eol.end(),
            [](const calib::EolRecord& a, const calib::EolRecord& b) { return a.temperature_c < b.temperature_c; });
  if (store.eol.size() > calib::kMaxTemperaturePoints)
    return unexpected(Error::bad_data("the store would hold " + std::to_string(store.eol.size()) + " temperature sets, at most " +
                      std::to_string(calib::kMaxTemperaturePoints)));
  return store;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

}  // namespace anglegw::eol
