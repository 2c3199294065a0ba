// anglegw.calibrate (the EOL fit of `anglegw calibrate`, on arrays), apply, Calibration and
// CalibrationStore. calibrate() builds the same EolLog the CLI builds from a log and runs the same
// eol::calibrate on it, so for the same samples it gives the same numbers as `calibrate --json`.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "anglegw/calib/apply.hpp"
#include "anglegw/calib/saturation.hpp"
#include "anglegw/calib/store.hpp"
#include "anglegw/calib/store_lock.hpp"
#include "anglegw/common/unit_id.hpp"
#include "anglegw/dbc/embedded.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/eol/calibrate.hpp"
#include "bindings.hpp"

namespace anglegw::python {
namespace {

template <typename T>
using Column = py::array_t<T, py::array::c_style | py::array::forcecast>;
using OptionalColumn = std::optional<Column<double>>;

// What a calibration run or a store holds: the store's content, and the fit's report when it came
// from calibrate() (the JSON of `anglegw calibrate --json`).
struct Calibration {
  calib::SensorCalibration stored;
  std::string report_json;  // empty for a calibration read from a store
};

constexpr std::int64_t kDefaultSampleStepNs = 10'000'000;  // 100 Hz when no timestamps are given

// REF_ANGLE's cycle in the shipped DBC: what the CLI tells departure frames by.
double shipped_reference_cycle_ms() {
  static const double cycle = [] {
    auto db = dbc::parse_string(dbc::embedded_anglegw_dbc(), {}, dbc::kEmbeddedDbcName);
    if (!db) return 0.0;
    const dbc::Message* m = db->find_message("REF_ANGLE");
    return m != nullptr ? static_cast<double>(m->cycle_time_ms.value_or(0)) : 0.0;
  }();
  return cycle;
}

void check_length(const char* name, py::ssize_t got, py::ssize_t want) {
  if (got != want)
    raise(Error::usage(std::string(name) + ": " + std::to_string(got) + " values for " + std::to_string(want) + " samples"));
}

struct CalibrateArgs {
  Column<double> x, y;
  OptionalColumn ref, temperature;
  std::optional<Column<std::int64_t>> timestamps_ns, ref_timestamps_ns;
  std::optional<Column<bool>> ref_in_position;
  std::string method = "nllsq", bench = "auto";
  int harmonics = -1;
  std::vector<double> temperature_bins;
  bool split_temperature = true;
  double radius_min = 0.8, radius_max = 1.2;
  double window_ms = 20.0, latency_ms = 0.0, max_gap_ms = 50.0;
  std::optional<double> reference_cycle_ms;
  std::optional<std::pair<double, double>> adc_range;
};

std::int64_t sample_time(const CalibrateArgs& a, py::ssize_t i) {
  return a.timestamps_ns ? a.timestamps_ns->at(i) : static_cast<std::int64_t>(i) * kDefaultSampleStepNs;
}

// Paired samples (one reference angle per sample): each sample between two REF_ANGLE records of its
// angle, a quarter of the shortest sample interval away (at most 1 ms), in position on a stepping
// bench. Pairing then gives every sample exactly its angle, as a real bench log would.
void add_paired_references(const CalibrateArgs& a, eol::EolLog& log, eol::BenchKind& bench) {
  const py::ssize_t n = a.x.shape(0);
  const double* ref = a.ref->data();
  if (bench == eol::BenchKind::kAuto) {
    bench = eol::BenchKind::kContinuous;
    for (py::ssize_t i = 1; i < n; ++i)
      if (ref[i] == ref[i - 1]) bench = eol::BenchKind::kStepping;
  }
  std::int64_t step = 1'000'000;
  for (py::ssize_t i = 1; i < n; ++i) step = std::min(step, (sample_time(a, i) - sample_time(a, i - 1)) / 4);
  if (step < 1) raise(Error::usage("timestamps_ns: the samples must be in time order, at least 4 ns apart"));
  const bool in_position = bench == eol::BenchKind::kStepping;
  log.references.reserve(static_cast<std::size_t>(2 * n));
  for (py::ssize_t i = 0; i < n; ++i) {
    const double angle = std::fmod(std::fmod(ref[i], 360.0) + 360.0, 360.0);
    log.references.push_back({sample_time(a, i) - step, angle, in_position});
    log.references.push_back({sample_time(a, i) + step, angle, in_position});
  }
}

eol::EolLog eol_log(const CalibrateArgs& a, eol::BenchKind& bench) {
  const py::ssize_t n = a.x.shape(0);
  check_length("y", a.y.shape(0), n);
  if (a.temperature) check_length("temperature", a.temperature->shape(0), n);
  if (a.timestamps_ns) check_length("timestamps_ns", a.timestamps_ns->shape(0), n);
  eol::EolLog log;
  const calib::RailDetector rails =
      a.adc_range ? calib::RailDetector(calib::AdcRange{a.adc_range->first, a.adc_range->second}) : calib::RailDetector();
  log.samples.reserve(static_cast<std::size_t>(n));
  for (py::ssize_t i = 0; i < n; ++i) {
    const double x = a.x.at(i), y = a.y.at(i);
    if (!std::isfinite(x) || !std::isfinite(y)) {
      ++log.rejected_status;  // as the CLI counts an undecodable sample
      continue;
    }
    const double t = a.temperature ? a.temperature->at(i) : 25.0;
    const bool saturated = rails.at_rail(x, y);
    log.saturated += saturated ? 1 : 0;
    log.samples.push_back({sample_time(a, i), static_cast<float>(x), static_cast<float>(y),
                           static_cast<float>(std::isfinite(t) ? t : 25.0), saturated});
  }
  log.sensor_frames = static_cast<std::uint64_t>(n);
  if (!a.ref) return log;
  if (a.ref_timestamps_ns) {  // a reference stream of its own, as REF_ANGLE frames in a log
    const py::ssize_t m = a.ref->shape(0);
    check_length("ref_timestamps_ns", a.ref_timestamps_ns->shape(0), m);
    if (a.ref_in_position) check_length("ref_in_position", a.ref_in_position->shape(0), m);
    for (py::ssize_t i = 0; i < m; ++i)
      log.references.push_back({a.ref_timestamps_ns->at(i), a.ref->at(i), a.ref_in_position && a.ref_in_position->at(i)});
    log.reference_cycle_ms = a.reference_cycle_ms.value_or(shipped_reference_cycle_ms());
  } else {
    check_length("ref", a.ref->shape(0), n);
    add_paired_references(a, log, bench);
    log.reference_cycle_ms = 0.0;
  }
  log.reference_frames = log.references.size();
  return log;
}

Calibration calibrate(const CalibrateArgs& a) {
  const auto method = eol::parse_calib_method(a.method);
  if (!method) raise(Error::usage("method: must be nllsq, dft, ellipse or minmax, not '" + a.method + "'"));
  eol::CalibrateOptions options;
  options.method = *method;
  options.pairing.bench = a.bench == "stepping"     ? eol::BenchKind::kStepping
                          : a.bench == "continuous" ? eol::BenchKind::kContinuous
                                                    : eol::BenchKind::kAuto;
  if (a.bench != "auto" && a.bench != "stepping" && a.bench != "continuous")
    raise(Error::usage("bench: must be auto, stepping or continuous"));
  if (a.harmonics != -1 && (a.harmonics < 1 || a.harmonics > calib::kMaxHarmonicOrder))
    raise(Error::usage("harmonics: must be 1..16"));
  if (eol::needs_reference(*method) && !a.ref)
    raise(Error::usage(std::string("method ") + a.method + " needs the reference angles (ref)"));
  options.pairing.window_ms = a.window_ms;
  options.pairing.latency_ms = a.latency_ms;
  options.pairing.max_gap_ms = a.max_gap_ms;
  options.temperature_edges = a.temperature_bins;
  options.split_temperature = a.split_temperature;
  options.harmonic_order = a.harmonics;
  options.radius_band = {a.radius_min, a.radius_max};
  eol::EolLog log = eol_log(a, options.pairing.bench);
  Calibration out;
  std::optional<Error> failed;
  {
    py::gil_scoped_release released;
    auto result = eol::calibrate(log, options);
    if (!result) {
      failed = result.error().with_context("calibrate");
    } else {
      out.report_json = eol::calibrate_json(result.value());
      auto merged = eol::merge_calibration(std::nullopt, result.value(), 1, eol::utc_now_iso8601());
      if (!merged) failed = merged.error();
      else out.stored = std::move(merged.value());
    }
  }
  if (failed) raise(*failed);
  return out;
}

py::dict apply(const Calibration& calibration, const Column<double>& x, const Column<double>& y,
               const OptionalColumn& temperature) {
  const py::ssize_t n = x.shape(0);
  check_length("y", y.shape(0), n);
  if (temperature) check_length("temperature", temperature->shape(0), n);
  auto corrector = calib::Corrector::create(calibration.stored.to_set());
  if (!corrector) raise(calib::to_error(corrector.error()).with_context("apply"));
  std::vector<double> angle(static_cast<std::size_t>(n)), radius(static_cast<std::size_t>(n));
  std::vector<std::uint8_t> status(static_cast<std::size_t>(n));
  {
    py::gil_scoped_release released;
    const double* xs = x.data();
    const double* ys = y.data();
    const double* ts = temperature ? temperature->data() : nullptr;
    for (py::ssize_t i = 0; i < n; ++i) {
      const auto s = ts != nullptr ? corrector->apply(xs[i], ys[i], ts[i]) : corrector->apply(xs[i], ys[i]);
      angle[static_cast<std::size_t>(i)] = s.angle_deg;
      radius[static_cast<std::size_t>(i)] = s.radius;
      status[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(s.status);
    }
  }
  py::dict out;
  out["angle_deg"] = to_numpy(std::move(angle));
  out["radius"] = to_numpy(std::move(radius));
  out["status"] = to_numpy(std::move(status));
  return out;
}

py::dict params_dict(const calib::SensorParams& p) {
  py::dict d;
  d["offset_x"] = p.offset_x;
  d["offset_y"] = p.offset_y;
  d["amplitude_x"] = p.amplitude_x;
  d["amplitude_y"] = p.amplitude_y;
  d["phase_x_deg"] = p.phase_x_deg;
  d["phase_y_deg"] = p.phase_y_deg;
  d["phase_shift_deg"] = p.phase_shift_deg();
  py::dict harmonics;  // order -> the four coefficients (counts), the orders that are not zero
  for (int h = 2; h <= calib::kMaxHarmonicOrder; ++h) {
    const auto& t = p.harmonics[static_cast<std::size_t>(h)];
    if (t.x_cos != 0.0 || t.x_sin != 0.0 || t.y_cos != 0.0 || t.y_sin != 0.0)
      harmonics[py::int_(h)] = py::make_tuple(t.x_cos, t.x_sin, t.y_cos, t.y_sin);
  }
  d["harmonics"] = harmonics;
  return d;
}

py::list sets_of(const Calibration& c) {
  py::list out;
  for (const auto& record : c.stored.eol) {
    py::dict d;
    d["method"] = record.method;
    d["temperature_c"] = record.temperature_c;
    d["samples"] = record.sample_count;
    d["residual_rms_deg"] = record.residual_rms_deg;
    d["residual_peak_deg"] = record.residual_peak_deg;
    d["params"] = params_dict(record.params);
    out.append(d);
  }
  return out;
}

Calibration from_store_json(const std::string& text) {
  auto parsed = calib::parse_calibration(text);
  if (!parsed) raise(calib::to_error(parsed.error()));
  return {std::move(parsed.value()), {}};
}

struct Store {
  std::filesystem::path path;
  int sensor = 1;
};

Calibration read_store(const Store& store) {
  Result<calib::LoadedCalibration, calib::CalibError> loaded = [&] {
    py::gil_scoped_release released;
    return calib::load_calibration(store.path);
  }();
  if (!loaded) {
    // A store that is not there is the system's answer (IoError), as a missing log or DBC is.
    Error error = calib::to_error(loaded.error());
    if (loaded.error().status == calib::CalibStatus::kNotFound) error.kind = ErrorKind::kIo;
    raise(error);
  }
  if (!loaded->warnings.empty()) {
    py::module_ warnings = py::module_::import("warnings");
    for (const auto& w : loaded->warnings) warnings.attr("warn")(store.path.string() + ": " + w);
  }
  return {std::move(loaded->calibration), {}};
}

void write_store(const Store& store, const Calibration& calibration, const std::optional<std::string>& unit_id) {
  // The store records whose it is (the gateway refuses another sensor's or unit's store).
  calib::SensorCalibration stored = calibration.stored;
  stored.sensor_number = store.sensor;
  if (unit_id) {
    if (!is_valid_unit_id(*unit_id)) raise(Error::usage("unit_id must be 1 to 32 of A-Z a-z 0-9 . _ -"));
    stored.unit_id = *unit_id;
  }
  std::optional<Error> failed;
  {
    py::gil_scoped_release released;
    // As `anglegw calibrate --calib`: never under a running gateway, which would overwrite it.
    auto lock = calib::StoreLock::acquire(store.path);
    if (!lock) {
      failed = calib::to_error(lock.error());
    } else if (auto saved = calib::save_calibration(store.path, stored); !saved) {
      failed = calib::to_error(saved.error()).with_context(store.path.string());
    }
  }
  if (failed) raise(*failed);
}

void bind_calibration_class(py::module_& m) {
  py::class_<Calibration>(m, "Calibration", R"(A sensor's calibration: the EOL parameter sets by temperature, the
zero offset, the radius band (what a calibration store holds), and, when it comes from calibrate(),
the fit's report (`report`: the dict of `anglegw calibrate --json`).)")
      .def_property_readonly("report_json", [](const Calibration& c) { return c.report_json; })
      .def_property_readonly("sets", &sets_of, "EOL parameter sets, one per temperature.")
      .def_property_readonly("zero_offset_deg", [](const Calibration& c) { return c.stored.zero_offset_deg; })
      .def_property_readonly("sensor_number", [](const Calibration& c) { return c.stored.sensor_number; },
                             "The sensor the store is for (0: not recorded).")
      .def_property_readonly("unit_id", [](const Calibration& c) { return c.stored.unit_id; },
                             "The sensor unit calibrated ('' : none recorded).")
      .def_property_readonly("radius_band", [](const Calibration& c) {
        return std::make_pair(c.stored.radius_band.min, c.stored.radius_band.max);
      })
      .def_property_readonly("harmonic_correction", [](const Calibration& c) { return c.stored.harmonic_correction; })
      .def("to_json", [](const Calibration& c) { return calib::serialize_calibration(c.stored); },
           "The calibration store's JSON text (what CalibrationStore.write puts in the file).")
      .def_static("from_json", &from_store_json, py::arg("text"),
                  "A calibration from store JSON (checked: schema, ranges, checksum; BadDataError otherwise).");
}

}  // namespace

void bind_calibration(py::module_& m) {
  bind_calibration_class(m);
  m.def("_calibrate", [](Column<double> x, Column<double> y, OptionalColumn ref, OptionalColumn temperature,
                         std::optional<Column<std::int64_t>> timestamps_ns,
                         std::optional<Column<std::int64_t>> ref_timestamps_ns,
                         std::optional<Column<bool>> ref_in_position, std::string method, int harmonics,
                         std::string bench, std::vector<double> temperature_bins, bool split_temperature,
                         double radius_min, double radius_max, double window_ms, double latency_ms, double max_gap_ms,
                         std::optional<double> reference_cycle_ms, std::optional<std::pair<double, double>> adc_range) {
    CalibrateArgs a{std::move(x), std::move(y), std::move(ref), std::move(temperature), std::move(timestamps_ns),
                    std::move(ref_timestamps_ns), std::move(ref_in_position), std::move(method), std::move(bench),
                    harmonics, std::move(temperature_bins), split_temperature, radius_min, radius_max, window_ms,
                    latency_ms, max_gap_ms, reference_cycle_ms, adc_range};
    return calibrate(a);
  });
  m.def("_apply", &apply);
  py::class_<Store>(m, "_Store")
      .def(py::init([](const py::object& path, int sensor) {
        return Store{calib::store_path_for(path_string(path), sensor), sensor};
      }))
      .def_property_readonly("path", [](const Store& s) { return s.path.string(); })
      .def("read", &read_store)
      .def("write", &write_store, py::arg("calibration"), py::arg("unit_id") = py::none());
}

}  // namespace anglegw::python
