// Simulator output formatting: truth CSV rows and the JSON summary (no I/O here).

#include <cinttypes>
#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "anglegw/sim/simulator.hpp"

namespace anglegw::sim {

std::string_view truth_csv_header() {
  return "timestamp_s,angle_deg,x_raw,y_raw,temperature_c,counter,status,fault\n";
}

std::size_t format_truth_row(const SimFrame& f, std::span<char> out) {
  const std::int64_t ts = f.frame.timestamp_ns;
  const std::int64_t us = ts / 1000;
  std::int64_t sec = us / 1'000'000;
  std::int64_t frac = us % 1'000'000;
  if (frac < 0) {
    frac += 1'000'000;
    sec -= 1;
  }
  const std::string_view fault = f.faulty ? to_string(f.fault) : std::string_view{};
  const int n = std::snprintf(out.data(), out.size(), "%" PRId64 ".%06" PRId64 ",%.6f,%d,%d,%.2f,%u,%u,%.*s\n", sec,
                              frac, f.angle_deg, static_cast<int>(f.x_raw), static_cast<int>(f.y_raw), f.temperature_c,
                              static_cast<unsigned>(f.counter), static_cast<unsigned>(f.status),
                              static_cast<int>(fault.size()), fault.data());
  if (n < 0 || static_cast<std::size_t>(n) >= out.size()) return 0;
  return static_cast<std::size_t>(n);
}

std::string summary_json(const SimulatorSummary& summary, const SimulatorConfig& config) {
  nlohmann::ordered_json j;
  j["frames"] = summary.frames;
  j["sensor_frames"] = summary.sensor_frames;
  j["reference_frames"] = summary.reference_frames;
  j["duration_s"] = config.duration_s;
  j["rate_hz"] = config.rate_hz;
  j["seed"] = config.seed;
  j["sensor"] = config.sensor;
  nlohmann::ordered_json faults = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < kFaultKindCount; ++i)
    faults[std::string(to_string(static_cast<FaultKind>(i)))] = summary.faults.by_kind[i];
  j["faults"] = faults;
  j["counter_values_skipped"] = summary.faults.counter_values_skipped;
  return j.dump();
}

}  // namespace anglegw::sim
