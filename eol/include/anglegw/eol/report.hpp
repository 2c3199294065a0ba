#pragma once
// `anglegw report`: one self-contained HTML page (inline SVG, no scripts, no network) judging a
// calibration on a bench log:
//   - x/y Lissajous before (raw counts) and after calibration (normalised, unit circle);
//   - angle error against angle before (raw atan2) and after, against the reference angles in the log,
//     or, without them, against the angle on the ellipse fitted to the log (the constant removed);
//   - the error spectrum by harmonic order (before and after, log scale);
//   - parameters against temperature when the calibration is a table;
//   - the online parameters over time when the log holds CALIB_PARAMS;
//   - a table of parameters, residuals and the Cramér–Rao bound.
// "After" is the calibration store when given (its EOL table; online delta and zero offset not
// applied), otherwise the calibration fitted on the log itself (nllsq with a reference, else ellipse).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/common/error.hpp"
#include "anglegw/common/result.hpp"
#include "anglegw/eol/calibrate.hpp"
#include "anglegw/eol/pairing.hpp"

namespace anglegw::eol {

struct ReportFigure {
  std::string name;   // file stem for --svg DIR, e.g. "lissajous_before"
  std::string title;  // the plot title
  std::string svg;    // standalone SVG document
};

struct ReportInput {
  std::string log_name;  // shown in the page
  std::optional<calib::SensorCalibration> store;
  std::string store_name;
  CalibrateOptions options;  // for the fit on the log (method ignored: nllsq with reference, else ellipse)
};

struct Report {
  std::vector<ReportFigure> figures;
  std::string html;
  std::vector<std::string> warnings;
};

namespace detail {
// What the page's tables show (filled by make_report, rendered by render_html).
struct ReportTables {
  std::string log_name;
  const EolLog* log = nullptr;
  std::string after_source;
  calib::CalibrationSet after;
  std::optional<CalibrateResult> fitted;
  std::string bench = "none";
  std::size_t samples = 0, paired = 0, unpaired = 0, saturated = 0;
  bool truth_is_reference = false;
  std::optional<double> before_rms, before_peak, after_rms, after_peak;
  std::vector<double> spectrum_before, spectrum_after;
  std::vector<std::string> warnings;
};
[[nodiscard]] std::string render_html(const ReportTables& tables, const std::vector<ReportFigure>& figures);

// Errors binned by 1° of angle, for the spectrum by harmonic order (no per-sample storage).
struct SpectrumBins {
  std::array<double, 360> sum{}, count{};
  void add(double angle_deg, double error);
  [[nodiscard]] std::vector<double> amplitudes(int max_order) const;
};
}  // namespace detail

[[nodiscard]] Result<Report, Error> make_report(const EolLog& log, const ReportInput& input);

// Amplitudes (same unit as `error`) of the harmonic orders 1..max_order of error(angle), from 1° bin means.
[[nodiscard]] std::vector<double> error_spectrum(const std::vector<double>& angle_deg, const std::vector<double>& error,
                                                 int max_order = 16);

}  // namespace anglegw::eol
