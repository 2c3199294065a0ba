// anglegw report: one self-contained HTML page with the plots that judge a calibration.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "anglegw/calib/store.hpp"
#include "anglegw/eol/report.hpp"
#include "bench_log_input.hpp"
#include "command_registry.hpp"
#include "log_options.hpp"

namespace anglegw::cli {
namespace {

struct ReportFlags {
  std::string log, calib, output, svg_dir, adc_range;
  BindingFlags binding;
  LogFlags log_flags;
  int sensor = 1;
  PairingFlags pairing;
};

void write_file(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw CliError(Error::io(path.string() + ": cannot write"));
    out << text;
    if (!out.flush()) throw CliError(Error::io(path.string() + ": write failed"));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw CliError(Error::io(path.string() + ": " + ec.message()));
}

void report_command(const ReportFlags& flags) {
  const SensorRoles sensor = resolve_sensor_roles(flags.binding, flags.sensor);
  auto log = eol::read_eol_log(flags.log, *sensor.roles, log_read_options(flags.log_flags), adc_range(flags.adc_range));
  if (!log) throw cli_error(log.error(), "report");
  for (const auto& e : log->first_errors) std::fprintf(stderr, "anglegw: report: %s\n", e.c_str());
  if (log->malformed_lines > 0 || log->skipped_lines > 0)
    std::fprintf(stderr, "anglegw: report: %s: %llu malformed records skipped, %llu comment/event lines or objects skipped\n",
                 flags.log.c_str(), static_cast<unsigned long long>(log->malformed_lines),
                 static_cast<unsigned long long>(log->skipped_lines));

  eol::ReportInput input;
  input.log_name = flags.log;
  input.options.pairing = pairing_options(flags.pairing);
  if (!flags.calib.empty()) {
    const auto path = calib::store_path_for(flags.calib, flags.sensor);
    auto loaded = calib::load_calibration(path);
    if (!loaded) throw CliError(calib::to_error(loaded.error()));
    input.store = loaded->calibration;
    input.store_name = path.string();
  }
  auto report = eol::make_report(log.value(), input);
  if (!report) throw CliError(report.error().with_context("report"));
  write_file(flags.output, report->html);
  if (!flags.svg_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(flags.svg_dir, ec);
    if (ec) throw CliError(Error::io(flags.svg_dir + ": " + ec.message()));
    for (const auto& fig : report->figures)
      write_file(std::filesystem::path(flags.svg_dir) / (fig.name + ".svg"), "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n" + fig.svg);
  }
  for (const auto& w : report->warnings) std::fprintf(stderr, "anglegw: report: %s\n", w.c_str());
  std::printf("report: %s written (%zu plots)%s\n", flags.output.c_str(), report->figures.size(),
              flags.svg_dir.empty() ? "" : (", SVG files in " + flags.svg_dir).c_str());
}

void register_report(CLI::App& app, Outcome& /*outcome: success or an exception*/) {
  auto flags = std::make_shared<ReportFlags>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Self-contained HTML report of a bench log (inline SVG, no network): Lissajous and angle error before/after, "
      "error spectrum, parameters against temperature, online parameters over time, table of parameters, "
      "residuals and the bound.");
  cmd->add_option("--log", flags->log, "log of the bench: candump, ASC or BLF ('-' = stdin)")->required();
  add_log_input_options(*cmd, flags->log_flags);
  add_binding_options(*cmd, flags->binding);
  cmd->add_option("--sensor", flags->sensor, "sensor 1 or 2")->check(CLI::Range(1, 2));
  cmd->add_option("--calib", flags->calib, "calibration store to judge (default: fit one on the log)");
  cmd->add_option("--output", flags->output, "HTML file to write")->required();
  cmd->add_option("--svg", flags->svg_dir, "also write each plot as its own SVG file into this directory");
  add_pairing_options(*cmd, flags->pairing);
  add_adc_range_option(*cmd, flags->adc_range);
  cmd->callback([flags]() { report_command(*flags); });
}

const CommandRegistration kRegistration{50, &register_report};

}  // namespace
}  // namespace anglegw::cli
