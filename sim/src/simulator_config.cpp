// Simulator configuration: TOML file (toml++) and the --fault text syntax.

#include <cerrno>
#include <charconv>
#include <cstring>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "anglegw/config/toml_reader.hpp"
#include "anglegw/sim/simulator.hpp"

namespace anglegw::sim {

namespace {

bool parse_double(std::string_view text, double& out) {
  if (text.empty()) return false;
  const std::string s(text);
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(out);
}

bool parse_u32(std::string_view text, std::uint32_t& out) {
  if (text.empty()) return false;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), out);
  return r.ec == std::errc{} && r.ptr == text.data() + text.size();
}

}  // namespace

Result<FaultSpec, Error> parse_fault_spec(std::string_view text) {
  const std::string original(text);
  auto bad = [&](std::string_view why) {
    return unexpected(Error::usage(fmt::format("bad fault '{}': {} (expected KIND@AT[:COUNT][/EVERY[*OCCURRENCES]])", original, why)));
  };
  const auto at = text.find('@');
  if (at == std::string_view::npos) return bad("no '@'");
  FaultSpec spec;
  const auto kind = parse_fault_kind(text.substr(0, at));
  if (!kind) {
    return bad("unknown kind (bad_crc, counter_gap, repeated, dropped, stuck, saturated, magnet_loss)");
  }
  spec.kind = *kind;
  std::string_view rest = text.substr(at + 1);
  std::string_view every_part;
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    every_part = rest.substr(slash + 1);
    rest = rest.substr(0, slash);
  }
  std::string_view count_part;
  if (const auto colon = rest.find(':'); colon != std::string_view::npos) {
    count_part = rest.substr(colon + 1);
    rest = rest.substr(0, colon);
  }
  if (!parse_double(rest, spec.at_s) || spec.at_s < 0.0) return bad("AT must be a number of seconds >= 0");
  if (!count_part.empty() && (!parse_u32(count_part, spec.count) || spec.count == 0))
    return bad("COUNT must be an integer >= 1");
  if (!every_part.empty()) {
    std::string_view occ_part;
    if (const auto star = every_part.find('*'); star != std::string_view::npos) {
      occ_part = every_part.substr(star + 1);
      every_part = every_part.substr(0, star);
    }
    if (!parse_double(every_part, spec.every_s) || !(spec.every_s > 0.0)) return bad("EVERY must be seconds > 0");
    spec.occurrences = 0;
    if (!occ_part.empty() && !parse_u32(occ_part, spec.occurrences)) return bad("OCCURRENCES must be an integer");
  }
  return spec;
}

namespace {

using config::Range;
using config::TomlReader;

void read_simulator(TomlReader& r, const toml::table& t, SimulatorConfig& c) {
  r.check_keys(t, "simulator", {"seed", "rate_hz", "duration_s", "sensor", "epoch_s", "dbc"});
  r.read(t, "seed", c.seed);
  r.read(t, "rate_hz", c.rate_hz);
  r.read(t, "duration_s", c.duration_s);
  r.read(t, "sensor", c.sensor);
  // Checked before the conversion: a cast of a value beyond int64 is undefined behaviour.
  double epoch_s = static_cast<double>(c.epoch_ns) * 1e-9;
  r.read(t, "epoch_s", epoch_s, Range::closed(0.0, static_cast<double>(kMaxEpochNs) * 1e-9));
  if (t.get("epoch_s") != nullptr && r.ok()) c.epoch_ns = static_cast<std::int64_t>(std::llround(epoch_s * 1e6)) * 1000;
  r.read(t, "dbc", c.dbc_path);
}

void read_sensor_model(TomlReader& r, const toml::table& t, SensorModelConfig& m) {
  r.check_keys(t, "sensor", {"offset_x", "offset_y", "amplitude_x", "amplitude_y", "phase_x_deg", "phase_y_deg",
                             "noise_sigma", "adc_bits", "saturation"});
  calib::SensorParams& p = m.params;
  r.read(t, "offset_x", p.offset_x);
  r.read(t, "offset_y", p.offset_y);
  r.read(t, "amplitude_x", p.amplitude_x);
  r.read(t, "amplitude_y", p.amplitude_y);
  r.read(t, "phase_x_deg", p.phase_x_deg);
  r.read(t, "phase_y_deg", p.phase_y_deg);
  r.read(t, "noise_sigma", m.noise_sigma);
  r.read(t, "adc_bits", m.adc_bits);
  r.read(t, "saturation", m.saturation);
}

void read_harmonics(TomlReader& r, const toml::array& harmonics, calib::SensorParams& p) {
  for (const toml::node& element : harmonics) {
    const toml::table& t = *element.as_table();
    r.check_keys(t, "harmonic", {"order", "x_cos", "x_sin", "y_cos", "y_sin"});
    int order = 0;
    r.read(t, "order", order, Range::closed(2, 5));
    if (t.get("order") == nullptr) r.fail(t, "[[harmonic]] needs 'order' (2 to 5)");
    if (!r.ok()) return;
    calib::HarmonicTerm& term = p.harmonics[static_cast<std::size_t>(order)];
    r.read(t, "x_cos", term.x_cos);
    r.read(t, "x_sin", term.x_sin);
    r.read(t, "y_cos", term.y_cos);
    r.read(t, "y_sin", term.y_sin);
  }
}

void read_temperature(TomlReader& r, const toml::table& t, TemperatureConfig& c) {
  r.check_keys(t, "temperature", {"profile", "constant_c", "ramp_from_c", "ramp_to_c", "ramp_start_s",
                                  "ramp_duration_s", "plateaus_c", "plateau_hold_s", "plateau_transition_s"});
  r.read_enum(t, "profile", c.kind,
              {{"constant", TemperatureKind::kConstant}, {"ramp", TemperatureKind::kRamp},
               {"plateaus", TemperatureKind::kPlateaus}});
  r.read(t, "constant_c", c.constant_c);
  r.read(t, "ramp_from_c", c.ramp_from_c);
  r.read(t, "ramp_to_c", c.ramp_to_c);
  r.read(t, "ramp_start_s", c.ramp_start_s);
  r.read(t, "ramp_duration_s", c.ramp_duration_s);
  r.read(t, "plateaus_c", c.plateaus_c);
  r.read(t, "plateau_hold_s", c.plateau_hold_s);
  r.read(t, "plateau_transition_s", c.plateau_transition_s);
}

void read_drift(TomlReader& r, const toml::table& t, DriftConfig& d) {
  r.check_keys(t, "drift", {"reference_c", "offset_x_per_c", "offset_y_per_c", "amplitude_x_rel_per_c",
                            "amplitude_y_rel_per_c", "phase_x_deg_per_c", "phase_y_deg_per_c", "harmonics_rel_per_c"});
  r.read(t, "reference_c", d.reference_c);
  r.read(t, "offset_x_per_c", d.offset_x_per_c);
  r.read(t, "offset_y_per_c", d.offset_y_per_c);
  r.read(t, "amplitude_x_rel_per_c", d.amplitude_x_rel_per_c);
  r.read(t, "amplitude_y_rel_per_c", d.amplitude_y_rel_per_c);
  r.read(t, "phase_x_deg_per_c", d.phase_x_deg_per_c);
  r.read(t, "phase_y_deg_per_c", d.phase_y_deg_per_c);
  r.read(t, "harmonics_rel_per_c", d.harmonics_rel_per_c);
}

void read_motion(TomlReader& r, const toml::table& t, MotionConfig& m) {
  r.check_keys(t, "motion", {"profile", "start_deg", "speed_deg_s", "sweep_turns", "sweep_period_s", "step_deg",
                             "step_dwell_s", "step_transition_s", "step_count", "random_range_deg",
                             "random_rate_min_deg_s", "random_rate_max_deg_s", "random_hold_max_s"});
  r.read_enum(t, "profile", m.kind,
              {{"standstill", MotionKind::kStandstill}, {"constant", MotionKind::kConstantSpeed},
               {"sine", MotionKind::kSineSweep}, {"steps", MotionKind::kSteps}, {"random", MotionKind::kRandom}});
  r.read(t, "start_deg", m.start_deg);
  r.read(t, "speed_deg_s", m.speed_deg_s);
  r.read(t, "sweep_turns", m.sweep_turns);
  r.read(t, "sweep_period_s", m.sweep_period_s);
  r.read(t, "step_deg", m.step_deg);
  r.read(t, "step_dwell_s", m.step_dwell_s);
  r.read(t, "step_transition_s", m.step_transition_s);
  r.read(t, "step_count", m.step_count);
  r.read(t, "random_range_deg", m.random_range_deg);
  r.read(t, "random_rate_min_deg_s", m.random_rate_min_deg_s);
  r.read(t, "random_rate_max_deg_s", m.random_rate_max_deg_s);
  r.read(t, "random_hold_max_s", m.random_hold_max_s);
}

void read_bench(TomlReader& r, const toml::table& t, BenchConfig& b) {
  r.check_keys(t, "bench", {"mode", "positions", "dwell_s", "move_s", "settle_s", "speed_deg_s", "start_deg",
                            "ref_cycle_s", "ref_latency_s", "ref_offset_deg", "ref_departure_frame"});
  r.read_enum(t, "mode", b.mode,
              {{"none", BenchMode::kNone}, {"stepping", BenchMode::kStepping}, {"continuous", BenchMode::kContinuous}});
  r.read(t, "positions", b.positions);
  r.read(t, "dwell_s", b.dwell_s);
  r.read(t, "move_s", b.move_s);
  r.read(t, "settle_s", b.settle_s);
  r.read(t, "speed_deg_s", b.speed_deg_s);
  r.read(t, "start_deg", b.start_deg);
  r.read(t, "ref_cycle_s", b.ref_cycle_s);
  r.read(t, "ref_latency_s", b.ref_latency_s);
  r.read(t, "ref_offset_deg", b.ref_offset_deg);
  r.read(t, "ref_departure_frame", b.ref_departure_frame);
}

void read_faults(TomlReader& r, const toml::array& faults, std::vector<FaultSpec>& out) {
  for (const toml::node& element : faults) {
    const toml::table& t = *element.as_table();
    r.check_keys(t, "fault", {"kind", "at_s", "count", "every_s", "occurrences"});
    std::string kind;
    r.read(t, "kind", kind);
    const auto parsed = parse_fault_kind(kind);
    if (r.ok() && !parsed) r.fail(t.get("kind") != nullptr ? *t.get("kind") : element,
                                  fmt::format("unknown fault kind '{}'", kind));
    if (!r.ok()) return;
    FaultSpec spec;
    spec.kind = *parsed;
    r.read(t, "at_s", spec.at_s);
    r.read(t, "count", spec.count);
    r.read(t, "every_s", spec.every_s);
    spec.occurrences = spec.every_s > 0.0 ? 0 : 1;
    r.read(t, "occurrences", spec.occurrences);
    out.push_back(spec);
  }
}

}  // namespace

Result<SimulatorConfig, Error> parse_simulator_config(std::string_view toml_text, const SimulatorConfig& base,
                                                            std::string_view source) {
  TomlReader r{std::string(source)};
  const auto root = r.parse(toml_text);
  if (!root) return unexpected(Error::bad_data(*r.error()));
  SimulatorConfig c = base;
  r.check_keys(*root, "top level", {"simulator", "sensor", "harmonic", "temperature", "drift", "motion", "bench", "fault"});
  if (const toml::table* t = r.table(*root, "simulator")) read_simulator(r, *t, c);
  if (const toml::table* t = r.table(*root, "sensor")) read_sensor_model(r, *t, c.sensor_model);
  if (const toml::array* a = r.array_of_tables(*root, "harmonic")) read_harmonics(r, *a, c.sensor_model.params);
  if (const toml::table* t = r.table(*root, "temperature")) read_temperature(r, *t, c.temperature);
  if (const toml::table* t = r.table(*root, "drift")) read_drift(r, *t, c.drift);
  if (const toml::table* t = r.table(*root, "motion")) read_motion(r, *t, c.motion);
  if (const toml::table* t = r.table(*root, "bench")) read_bench(r, *t, c.bench);
  if (const toml::array* a = r.array_of_tables(*root, "fault")) read_faults(r, *a, c.faults);
  if (!r.ok()) return unexpected(Error::bad_data(*r.error()));
  return c;
}

Result<SimulatorConfig, Error> load_simulator_config(const std::filesystem::path& path,
                                                           const SimulatorConfig& base) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return unexpected(Error::io(fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return unexpected(Error::io(fmt::format("{}: read error", path.string())));
  auto config = parse_simulator_config(text.str(), base, path.string());
  if (config && !config->dbc_path.empty() && std::filesystem::path(config->dbc_path).is_relative())
    config->dbc_path = (path.parent_path() / config->dbc_path).string();
  return config;
}

}  // namespace anglegw::sim
