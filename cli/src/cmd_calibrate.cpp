// anglegw calibrate: EOL calibration from a bench log or a live capture, into the calibration store.

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anglegw/common/unit_id.hpp"
#include "anglegw/calib/store.hpp"
#include "anglegw/calib/store_lock.hpp"
#include "anglegw/eol/calibrate.hpp"
#include "anglegw/protocol/transport.hpp"
#include "bench_log_input.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

struct CalibrateFlags {
  std::string method = "nllsq";
  std::string log, iface, calib, temperature_bins, adc_range, unit_id;
  BindingFlags binding;
  PairingFlags pairing;
  LogFlags log_flags;
  double duration_s = 0.0;
  int sensor = 1;
  bool json = false;
  bool no_temperature_split = false;
  bool replace = false;
  int harmonics = -1;
  double radius_min = 0.8, radius_max = 1.2;
  double merge_tolerance_c = 5.0;
};

std::vector<double> parse_edges(const std::string& text) {
  std::vector<double> edges;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    try {
      std::size_t used = 0;
      edges.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw CliError(Error::usage("--temperature-bins: '" + item + "' is not a temperature (°C)"));
    }
  }
  return edges;
}

eol::EolLog capture(const std::string& iface, double duration_s, const protocol::ResolvedRoles& roles,
                    const std::optional<calib::AdcRange>& rails) {
  protocol::TransportOptions options;
  options.interface = iface;
  options.receive_error_frames = false;
  options.deliver_error_frames = false;
  options.receive_buffer_bytes = 1 << 20;
  auto transport = protocol::Transport::open(options);
  if (!transport) throw CliError(protocol::to_error(transport.error()).with_context(iface));
  eol::EolCollector collector(roles, rails);
  std::vector<protocol::Frame> frames(64);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(duration_s);
  while (true) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= end) break;
    const auto left_ms = std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count();
    auto got = transport->receive_wait(frames, static_cast<int>(std::min<long long>(left_ms + 1, 100)));
    if (!got) throw CliError(protocol::to_error(got.error()));
    for (std::size_t i = 0; i < got.value(); ++i) collector.add(frames[i]);
  }
  return collector.take();
}

void calibrate_command(const CalibrateFlags& flags) {
  const auto method = eol::parse_calib_method(flags.method);
  if (!method) throw CliError(Error::usage("--method: must be nllsq, dft, ellipse or minmax"));
  if (flags.log.empty() == flags.iface.empty())
    throw CliError(Error::usage("give either --log FILE or --iface IF --duration S"));
  if (!flags.iface.empty() && !(flags.duration_s > 0.0))
    throw CliError(Error::usage("--iface needs --duration S (seconds to capture)"));

  const SensorRoles sensor = resolve_sensor_roles(flags.binding, flags.sensor);
  const std::optional<calib::AdcRange> rails = adc_range(flags.adc_range);
  eol::EolLog log;
  if (!flags.log.empty()) {
    auto read = eol::read_eol_log(flags.log, *sensor.roles, log_read_options(flags.log_flags), rails);
    if (!read) throw cli_error(read.error(), "calibrate");
    log = std::move(read.value());
  } else {
    log = capture(flags.iface, flags.duration_s, *sensor.roles, rails);
  }

  eol::CalibrateOptions options;
  options.method = *method;
  options.pairing = pairing_options(flags.pairing);
  options.split_temperature = !flags.no_temperature_split;
  if (!flags.temperature_bins.empty() && flags.temperature_bins != "auto")
    options.temperature_edges = parse_edges(flags.temperature_bins);
  options.harmonic_order = flags.harmonics;
  options.radius_band = {flags.radius_min, flags.radius_max};

  std::optional<calib::SensorCalibration> existing;
  std::filesystem::path store_path;
  std::optional<calib::StoreLock> lock;  // held until the new calibration is written
  if (!flags.calib.empty()) {
    store_path = calib::store_path_for(flags.calib, flags.sensor);
    auto locked = calib::StoreLock::acquire(store_path);
    if (!locked) {
      Error refused = calib::to_error(locked.error());
      refused.message += " (a running gateway would overwrite the new calibration at its next save)";
      throw CliError(refused);
    }
    lock.emplace(std::move(locked.value()));
    auto loaded = calib::load_calibration(store_path);
    if (loaded) {
      for (const auto& w : loaded->warnings) std::fprintf(stderr, "anglegw: %s: %s\n", store_path.c_str(), w.c_str());
      existing = loaded->calibration;
      if (flags.replace) existing->eol.clear();
      else if (!existing->eol.empty()) options.previous = existing->to_set();
    } else if (loaded.error().status != calib::CalibStatus::kNotFound && !flags.replace) {
      Error refused = calib::to_error(loaded.error());
      refused.message += " (refusing to overwrite it; --replace starts a new store)";
      throw CliError(refused);
    }
  }

  auto result = eol::calibrate(log, options);
  if (!result) throw CliError(result.error().with_context("calibrate"));

  if (!store_path.empty()) {
    const std::string unit = flags.unit_id.empty() ? sensor.unit_id : flags.unit_id;
    if (unit.empty())
      std::fprintf(stderr, "anglegw: calibrate: %s: no --unit-id: the store records no sensor unit, so a store of "
                           "another unit would go unnoticed by the gateway\n", store_path.c_str());
    auto merged = eol::merge_calibration(existing, result.value(), flags.sensor, eol::utc_now_iso8601(),
                                             flags.merge_tolerance_c, {unit, flags.replace});
    if (!merged) throw CliError(merged.error().with_context(store_path.string()));
    auto saved = calib::save_calibration(store_path, merged.value());
    if (!saved) throw CliError(calib::to_error(saved.error()).with_context(store_path.string()));
    if (!flags.json)
      std::printf("store: %s written (%zu temperature set%s)\n", store_path.c_str(), merged->eol.size(),
                  merged->eol.size() == 1 ? "" : "s");
  }
  if (flags.json) {
    auto j = nlohmann::json::parse(eol::calibrate_json(result.value()));
    j["log_malformed_records"] = log.malformed_lines;
    j["log_skipped_lines"] = log.skipped_lines;
    std::printf("%s\n", j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  } else {
    std::fputs(eol::calibrate_table(result.value()).c_str(), stdout);
  }
  for (const auto& e : log.first_errors) std::fprintf(stderr, "anglegw: calibrate: %s\n", e.c_str());
  if (log.malformed_lines > 0 || log.skipped_lines > 0)
    std::fprintf(stderr, "anglegw: calibrate: %s: %llu malformed records skipped, %llu comment/event lines or objects skipped\n",
                 flags.log.c_str(), static_cast<unsigned long long>(log.malformed_lines),
                 static_cast<unsigned long long>(log.skipped_lines));
}

void register_calibrate(CLI::App& app, Outcome& /*outcome: success or an exception*/) {
  auto flags = std::make_shared<CalibrateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "EOL calibration from a bench log (--log) or a live capture (--iface --duration): nllsq or dft with the "
      "reference encoder (REF_ANGLE), ellipse or minmax without; one set per temperature plateau; --calib writes "
      "or merges the result into the calibration store.");
  cmd->add_option("--method", flags->method, "nllsq (default), dft, ellipse or minmax")
      ->check(CLI::IsMember({"nllsq", "dft", "ellipse", "minmax"}));
  cmd->add_option("--log", flags->log, "log of the bench: candump, ASC or BLF ('-' = stdin)");
  add_log_input_options(*cmd, flags->log_flags);
  cmd->add_option("--iface", flags->iface, "capture live from this SocketCAN interface");
  cmd->add_option("--duration", flags->duration_s, "live capture: seconds")
      ->check(in_range(0, 1e6));
  add_binding_options(*cmd, flags->binding);
  cmd->add_option("--sensor", flags->sensor, "sensor 1 or 2 (SENSOR_RAW/REF_ANGLE or the _2 messages, or as --config binds it)")
      ->check(CLI::Range(1, 2));
  cmd->add_option("--calib", flags->calib,
                  "calibration store to write or merge into (the gateway's --calib; sensor 2 uses <stem>.sensor2<ext>)");
  cmd->add_flag("--json", flags->json, "print the result as one JSON object on one line");
  add_pairing_options(*cmd, flags->pairing);
  add_adc_range_option(*cmd, flags->adc_range);
  cmd->add_option("--temperature-bins", flags->temperature_bins,
                  "bin edges in °C, comma separated (e.g. 0,60), or auto (default: clustering of plateaus)");
  cmd->add_flag("--no-temperature-split", flags->no_temperature_split, "one set from all samples");
  cmd->add_option("--harmonics", flags->harmonics,
                  "highest harmonic order to estimate (default: nllsq 5, dft automatic; 1 = none)")
      ->check(CLI::Range(1, 16));
  cmd->add_option("--radius-min", flags->radius_min, "reject samples whose corrected radius is below (default 0.8)")
      ->check(in_range(0, 100));
  cmd->add_option("--radius-max", flags->radius_max, "reject samples whose corrected radius is above (default 1.2)")
      ->check(in_range(0, 100));
  cmd->add_option("--merge-tolerance", flags->merge_tolerance_c,
                  "store: replace EOL sets within this many °C of a new one (default 5)")
      ->check(in_range(0, 1000));
  cmd->add_option("--unit-id", flags->unit_id,
                  "identity of the sensor unit calibrated (serial number; 1-32 of A-Z a-z 0-9 . _ -), recorded in "
                  "the store; default: the config's [[sensor]] unit_id")
      ->check([](const std::string& id) { return is_valid_unit_id(id) ? std::string() : "must be 1 to 32 of A-Z a-z 0-9 . _ -"; });
  cmd->add_flag("--replace", flags->replace, "store: drop every existing EOL set (turn, zero and online state kept)");
  cmd->callback([flags]() { calibrate_command(*flags); });
}

const CommandRegistration kRegistration{40, &register_calibrate};

}  // namespace
}  // namespace anglegw::cli
