// Simulator configuration: TOML file (toml++) and the --fault text syntax.

#include <charconv>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "anglegw/gateway/simulator.hpp"
#include "toml_integer.hpp"

namespace anglegw::gateway {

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

// Reads keys of one table, collecting the first error; unknown keys are errors (typos).
class TableReader {
 public:
  TableReader(const toml::table* table, std::string name, std::string& error)
      : table_(table), name_(std::move(name)), error_(error) {}

  void check_keys(std::initializer_list<std::string_view> known) {
    if (table_ == nullptr || !error_.empty()) return;
    for (const auto& [key, node] : *table_) {
      bool found = false;
      for (std::string_view k : known) found = found || key.str() == k;
      if (!found) {
        fail(fmt::format("unknown key '{}'", key.str()));
        return;
      }
    }
  }

  void get(std::string_view key, double& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (auto v = n->value<double>(); v && std::isfinite(*v))
      out = *v;
    else
      fail(fmt::format("'{}' must be a number", key));
  }
  void get(std::string_view key, int& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (const auto v = integer_of(*n); v && *v >= -1'000'000'000 && *v <= 1'000'000'000)
      out = static_cast<int>(*v);
    else
      fail(fmt::format("'{}' must be an integer", key));
  }
  void get(std::string_view key, std::uint32_t& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (const auto v = integer_of(*n); v && *v >= 0 && *v <= 0xFFFFFFFF)
      out = static_cast<std::uint32_t>(*v);
    else
      fail(fmt::format("'{}' must be a non-negative integer", key));
  }
  void get(std::string_view key, std::uint64_t& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (const auto v = integer_of(*n); v && *v >= 0)
      out = static_cast<std::uint64_t>(*v);
    else
      fail(fmt::format("'{}' must be a non-negative integer", key));
  }
  void get(std::string_view key, std::string& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    if (auto v = n->value<std::string>())
      out = *v;
    else
      fail(fmt::format("'{}' must be a string", key));
  }
  void get(std::string_view key, std::vector<double>& out) {
    const toml::node* n = node(key);
    if (n == nullptr) return;
    const toml::array* a = n->as_array();
    if (a == nullptr) {
      fail(fmt::format("'{}' must be an array of numbers", key));
      return;
    }
    std::vector<double> values;
    for (const toml::node& e : *a) {
      auto v = e.value<double>();
      if (!v || !std::isfinite(*v)) {
        fail(fmt::format("'{}' must be an array of numbers", key));
        return;
      }
      values.push_back(*v);
    }
    out = std::move(values);
  }
  template <typename Enum>
  void get_enum(std::string_view key, Enum& out, std::initializer_list<std::pair<std::string_view, Enum>> names) {
    std::string text;
    const toml::node* n = node(key);
    if (n == nullptr) return;
    get(key, text);
    if (!error_.empty()) return;
    for (const auto& [name, value] : names)
      if (name == text) {
        out = value;
        return;
      }
    std::string choices;
    for (const auto& [name, value] : names) choices += fmt::format("{}{}", choices.empty() ? "" : ", ", name);
    fail(fmt::format("'{}' must be one of {} (got '{}')", key, choices, text));
  }

  void fail(const std::string& message) {
    if (error_.empty()) error_ = name_.empty() ? message : fmt::format("[{}]: {}", name_, message);
  }

 private:
  const toml::node* node(std::string_view key) const {
    if (table_ == nullptr || !error_.empty()) return nullptr;
    return table_->get(key);
  }
  const toml::table* table_;
  std::string name_;
  std::string& error_;
};

const toml::table* subtable(const toml::table& root, std::string_view name, std::string& error) {
  const toml::node* n = root.get(name);
  if (n == nullptr) return nullptr;
  if (!n->is_table()) {
    if (error.empty()) error = fmt::format("'{}' must be a table", name);
    return nullptr;
  }
  return n->as_table();
}

}  // namespace

Result<FaultSpec, std::string> parse_fault_spec(std::string_view text) {
  const std::string original(text);
  auto bad = [&](std::string_view why) {
    return unexpected(fmt::format("bad fault '{}': {} (expected KIND@AT[:COUNT][/EVERY[*OCCURRENCES]])", original, why));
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

Result<SimulatorConfig, std::string> parse_simulator_config(std::string_view toml_text, const SimulatorConfig& base,
                                                            std::string_view source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    return unexpected(fmt::format("{}:{}:{}: {}", source, where.line, where.column, e.description()));
  }
  SimulatorConfig c = base;
  std::string error;
  {
    for (const auto& [key, node] : root) {
      const std::string_view k = key.str();
      if (k != "simulator" && k != "sensor" && k != "harmonic" && k != "temperature" && k != "drift" &&
          k != "motion" && k != "bench" && k != "fault") {
        error = fmt::format("unknown table or key '{}'", k);
        break;
      }
    }
  }
  {
    TableReader r(subtable(root, "simulator", error), "simulator", error);
    r.check_keys({"seed", "rate_hz", "duration_s", "sensor", "epoch_s", "dbc"});
    r.get("seed", c.seed);
    r.get("rate_hz", c.rate_hz);
    r.get("duration_s", c.duration_s);
    r.get("sensor", c.sensor);
    double epoch_s = static_cast<double>(c.epoch_ns) / 1e9;
    bool has_epoch = false;
    if (const toml::table* t = subtable(root, "simulator", error); t != nullptr && t->get("epoch_s") != nullptr)
      has_epoch = true;
    r.get("epoch_s", epoch_s);
    if (has_epoch) {
      // Checked before the conversion: a cast of a value beyond int64 is undefined behaviour.
      if (!(epoch_s >= 0.0 && epoch_s <= static_cast<double>(kMaxEpochNs) * 1e-9)) {
        if (error.empty()) error = fmt::format("simulator.epoch_s = {} is outside [0, {:.0f}] seconds", epoch_s,
                                               static_cast<double>(kMaxEpochNs) * 1e-9);
      } else {
        c.epoch_ns = static_cast<std::int64_t>(std::llround(epoch_s * 1e6)) * 1000;
      }
    }
    r.get("dbc", c.dbc_path);
  }
  {
    TableReader r(subtable(root, "sensor", error), "sensor", error);
    r.check_keys({"offset_x", "offset_y", "amplitude_x", "amplitude_y", "phase_x_deg", "phase_y_deg", "noise_sigma",
                  "adc_bits", "saturation"});
    calib::SensorParams& p = c.sensor_model.params;
    r.get("offset_x", p.offset_x);
    r.get("offset_y", p.offset_y);
    r.get("amplitude_x", p.amplitude_x);
    r.get("amplitude_y", p.amplitude_y);
    r.get("phase_x_deg", p.phase_x_deg);
    r.get("phase_y_deg", p.phase_y_deg);
    r.get("noise_sigma", c.sensor_model.noise_sigma);
    r.get("adc_bits", c.sensor_model.adc_bits);
    r.get("saturation", c.sensor_model.saturation);
  }
  if (const toml::node* h = root.get("harmonic"); h != nullptr && error.empty()) {
    const toml::array* a = h->as_array();
    if (a == nullptr || !a->is_array_of_tables()) {
      error = "'harmonic' must be an array of tables ([[harmonic]])";
    } else {
      for (const toml::node& e : *a) {
        TableReader r(e.as_table(), "harmonic", error);
        r.check_keys({"order", "x_cos", "x_sin", "y_cos", "y_sin"});
        int order = 0;
        r.get("order", order);
        if (error.empty() && (order < 2 || order > 5)) r.fail("'order' must be 2 to 5");
        if (!error.empty()) break;
        calib::HarmonicTerm& t = c.sensor_model.params.harmonics[static_cast<std::size_t>(order)];
        r.get("x_cos", t.x_cos);
        r.get("x_sin", t.x_sin);
        r.get("y_cos", t.y_cos);
        r.get("y_sin", t.y_sin);
      }
    }
  }
  {
    TableReader r(subtable(root, "temperature", error), "temperature", error);
    r.check_keys({"profile", "constant_c", "ramp_from_c", "ramp_to_c", "ramp_start_s", "ramp_duration_s", "plateaus_c",
                  "plateau_hold_s", "plateau_transition_s"});
    TemperatureConfig& t = c.temperature;
    r.get_enum("profile", t.kind,
               {{"constant", TemperatureKind::kConstant}, {"ramp", TemperatureKind::kRamp},
                {"plateaus", TemperatureKind::kPlateaus}});
    r.get("constant_c", t.constant_c);
    r.get("ramp_from_c", t.ramp_from_c);
    r.get("ramp_to_c", t.ramp_to_c);
    r.get("ramp_start_s", t.ramp_start_s);
    r.get("ramp_duration_s", t.ramp_duration_s);
    r.get("plateaus_c", t.plateaus_c);
    r.get("plateau_hold_s", t.plateau_hold_s);
    r.get("plateau_transition_s", t.plateau_transition_s);
  }
  {
    TableReader r(subtable(root, "drift", error), "drift", error);
    r.check_keys({"reference_c", "offset_x_per_c", "offset_y_per_c", "amplitude_x_rel_per_c", "amplitude_y_rel_per_c",
                  "phase_x_deg_per_c", "phase_y_deg_per_c", "harmonics_rel_per_c"});
    DriftConfig& d = c.drift;
    r.get("reference_c", d.reference_c);
    r.get("offset_x_per_c", d.offset_x_per_c);
    r.get("offset_y_per_c", d.offset_y_per_c);
    r.get("amplitude_x_rel_per_c", d.amplitude_x_rel_per_c);
    r.get("amplitude_y_rel_per_c", d.amplitude_y_rel_per_c);
    r.get("phase_x_deg_per_c", d.phase_x_deg_per_c);
    r.get("phase_y_deg_per_c", d.phase_y_deg_per_c);
    r.get("harmonics_rel_per_c", d.harmonics_rel_per_c);
  }
  {
    TableReader r(subtable(root, "motion", error), "motion", error);
    r.check_keys({"profile", "start_deg", "speed_deg_s", "sweep_turns", "sweep_period_s", "step_deg", "step_dwell_s",
                  "step_transition_s", "step_count", "random_range_deg", "random_rate_min_deg_s",
                  "random_rate_max_deg_s", "random_hold_max_s"});
    MotionConfig& m = c.motion;
    r.get_enum("profile", m.kind,
               {{"standstill", MotionKind::kStandstill}, {"constant", MotionKind::kConstantSpeed},
                {"sine", MotionKind::kSineSweep}, {"steps", MotionKind::kSteps}, {"random", MotionKind::kRandom}});
    r.get("start_deg", m.start_deg);
    r.get("speed_deg_s", m.speed_deg_s);
    r.get("sweep_turns", m.sweep_turns);
    r.get("sweep_period_s", m.sweep_period_s);
    r.get("step_deg", m.step_deg);
    r.get("step_dwell_s", m.step_dwell_s);
    r.get("step_transition_s", m.step_transition_s);
    r.get("step_count", m.step_count);
    r.get("random_range_deg", m.random_range_deg);
    r.get("random_rate_min_deg_s", m.random_rate_min_deg_s);
    r.get("random_rate_max_deg_s", m.random_rate_max_deg_s);
    r.get("random_hold_max_s", m.random_hold_max_s);
  }
  {
    TableReader r(subtable(root, "bench", error), "bench", error);
    r.check_keys({"mode", "positions", "dwell_s", "move_s", "settle_s", "speed_deg_s", "start_deg", "ref_cycle_s",
                  "ref_latency_s", "ref_offset_deg"});
    BenchConfig& b = c.bench;
    r.get_enum("mode", b.mode,
               {{"none", BenchMode::kNone}, {"stepping", BenchMode::kStepping}, {"continuous", BenchMode::kContinuous}});
    r.get("positions", b.positions);
    r.get("dwell_s", b.dwell_s);
    r.get("move_s", b.move_s);
    r.get("settle_s", b.settle_s);
    r.get("speed_deg_s", b.speed_deg_s);
    r.get("start_deg", b.start_deg);
    r.get("ref_cycle_s", b.ref_cycle_s);
    r.get("ref_latency_s", b.ref_latency_s);
    r.get("ref_offset_deg", b.ref_offset_deg);
  }
  if (const toml::node* f = root.get("fault"); f != nullptr && error.empty()) {
    const toml::array* a = f->as_array();
    if (a == nullptr || !a->is_array_of_tables()) {
      error = "'fault' must be an array of tables ([[fault]])";
    } else {
      for (const toml::node& e : *a) {
        TableReader r(e.as_table(), "fault", error);
        r.check_keys({"kind", "at_s", "count", "every_s", "occurrences"});
        FaultSpec spec;
        std::string kind;
        r.get("kind", kind);
        if (!error.empty()) break;
        const auto k = parse_fault_kind(kind);
        if (!k) {
          r.fail(fmt::format("unknown kind '{}'", kind));
          break;
        }
        spec.kind = *k;
        r.get("at_s", spec.at_s);
        r.get("count", spec.count);
        r.get("every_s", spec.every_s);
        spec.occurrences = spec.every_s > 0.0 ? 0 : 1;
        r.get("occurrences", spec.occurrences);
        if (!error.empty()) break;
        c.faults.push_back(spec);
      }
    }
  }
  if (!error.empty()) return unexpected(fmt::format("{}: {}", source, error));
  return c;
}

Result<SimulatorConfig, std::string> load_simulator_config(const std::filesystem::path& path,
                                                           const SimulatorConfig& base) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return unexpected(fmt::format("{}: cannot open", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return unexpected(fmt::format("{}: read error", path.string()));
  auto config = parse_simulator_config(text.str(), base, path.string());
  if (config && !config->dbc_path.empty() && std::filesystem::path(config->dbc_path).is_relative())
    config->dbc_path = (path.parent_path() / config->dbc_path).string();
  return config;
}

}  // namespace anglegw::gateway
