// anglegw report: well-formed SVG with the expected plots and labelled axes, a self-contained HTML page,
// --svg DIR, and a render in headless Chromium (Debian's chromium, installed by install-deps).
#include "anglegw/eol/report.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "anglegw/config/binding.hpp"
#include "anglegw/sim/simulator.hpp"
#include "anglegw/eol/svg_plot.hpp"
#include "test_files.hpp"

namespace anglegw::eol {
namespace {

namespace fs = std::filesystem;

// A small XML well-formedness check: one root, matched tags, quoted attributes, known entities.
// Returns "" when well-formed, else what is wrong.
std::string xml_problem(const std::string& text) {
  std::vector<std::string> stack;
  std::size_t i = 0, roots = 0;
  const auto name_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' || c == '.'; };
  const auto check_text = [&](std::size_t from, std::size_t to) -> std::string {
    for (std::size_t k = from; k < to; ++k) {
      if (text[k] == '<') return "stray '<'";
      if (text[k] == '&') {
        const std::size_t end = text.find(';', k);
        if (end == std::string::npos || end > to) return "unterminated entity";
        const std::string e = text.substr(k + 1, end - k - 1);
        if (e != "amp" && e != "lt" && e != "gt" && e != "quot" && e != "apos" && (e.empty() || e[0] != '#'))
          return "unknown entity &" + e + ";";
      }
    }
    return "";
  };
  while (i < text.size()) {
    const std::size_t lt = text.find('<', i);
    const std::size_t stop = lt == std::string::npos ? text.size() : lt;
    if (auto p = check_text(i, stop); !p.empty()) return p;
    if (stack.empty()) {
      for (std::size_t k = i; k < stop; ++k)
        if (!std::isspace(static_cast<unsigned char>(text[k]))) return "text outside the root";
    }
    if (lt == std::string::npos) break;
    if (text.compare(lt, 4, "<!--") == 0) {
      const std::size_t end = text.find("-->", lt);
      if (end == std::string::npos) return "unterminated comment";
      i = end + 3;
      continue;
    }
    if (text.compare(lt, 2, "<?") == 0) {
      const std::size_t end = text.find("?>", lt);
      if (end == std::string::npos) return "unterminated declaration";
      i = end + 2;
      continue;
    }
    const bool closing = lt + 1 < text.size() && text[lt + 1] == '/';
    std::size_t k = lt + (closing ? 2 : 1);
    const std::size_t name_start = k;
    while (k < text.size() && name_char(text[k])) ++k;
    const std::string name = text.substr(name_start, k - name_start);
    if (name.empty()) return "empty tag name";
    bool self_closing = false;
    while (true) {  // attributes
      while (k < text.size() && std::isspace(static_cast<unsigned char>(text[k]))) ++k;
      if (k >= text.size()) return "unterminated tag <" + name;
      if (text[k] == '>') break;
      if (text[k] == '/' && k + 1 < text.size() && text[k + 1] == '>') {
        self_closing = true;
        ++k;
        break;
      }
      if (closing) return "attributes in a closing tag";
      const std::size_t a = k;
      while (k < text.size() && name_char(text[k])) ++k;
      if (k == a) return "bad attribute in <" + name + ">";
      if (k >= text.size() || text[k] != '=') return "attribute without value in <" + name + ">";
      ++k;
      if (k >= text.size() || (text[k] != '"' && text[k] != '\'')) return "unquoted attribute in <" + name + ">";
      const char q = text[k];
      const std::size_t end = text.find(q, k + 1);
      if (end == std::string::npos) return "unterminated attribute";
      if (auto p = check_text(k + 1, end); !p.empty()) return p + " in an attribute of <" + name + ">";
      k = end + 1;
    }
    i = k + 1;
    if (closing) {
      if (stack.empty() || stack.back() != name) return "mismatched </" + name + ">";
      stack.pop_back();
    } else {
      if (stack.empty()) ++roots;
      if (!self_closing) stack.push_back(name);
    }
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (roots != 1) return "expected one root element, found " + std::to_string(roots);
  return "";
}

TEST(SvgPlot, WritesWellFormedLabelledPlots) {
  svg::Plot p;
  p.title = "A & B <test>";
  p.x_label = "angle (°)";
  p.y_label = "error (°)";
  svg::Series s;
  s.label = "data \"quoted\"";
  for (int i = 0; i < 10000; ++i) {
    s.x.push_back(i * 0.036);
    s.y.push_back(i == 500 ? NAN : std::sin(i * 0.001));
  }
  p.series.push_back(s);
  s.style = svg::Style::kPoints;
  p.series.push_back(s);
  const std::string out = svg::render(p);
  EXPECT_EQ(xml_problem(out), "") << out.substr(0, 400);
  EXPECT_NE(out.find("A &amp; B &lt;test&gt;"), std::string::npos);
  EXPECT_NE(out.find("angle (°)"), std::string::npos);
  EXPECT_LT(std::count(out.begin(), out.end(), '\n'), 6000);  // points decimated
  p.log_y = true;
  EXPECT_EQ(xml_problem(svg::render(p)), "");
  const auto ticks = svg::nice_ticks(-0.013, 0.041, 6);
  ASSERT_GE(ticks.size(), 4u);
  EXPECT_NEAR(ticks[1] - ticks[0], 0.01, 1e-12);
  EXPECT_EQ(xml_problem("<a><b></a></b>"), "mismatched </a>");  // the checker itself works
  EXPECT_NE(xml_problem("<a x=1/>"), "");
}

TEST(Report, ErrorSpectrumFindsTheOrders) {
  std::vector<double> angle, error;
  for (int i = 0; i < 3600; ++i) {
    const double a = i * 0.1;
    angle.push_back(a);
    error.push_back(0.2 * std::cos(2 * a * calib::kRadPerDeg) + 0.05 * std::sin(5 * a * calib::kRadPerDeg + 1.0));
  }
  const auto s = error_spectrum(angle, error, 8);
  EXPECT_NEAR(s[1], 0.2, 0.002);
  EXPECT_NEAR(s[4], 0.05, 0.002);
  EXPECT_LT(s[0], 1e-3);
  EXPECT_LT(s[2], 1e-3);
}

using test::shell;
using test::TempDir;

std::string cli() { return test::cli_path().string(); }

// A stepping-bench log with temperature plateaus (a table) for the report.
fs::path make_log(const fs::path& dir) {
  const fs::path log = dir / "bench.log";
  const std::string config = (test::source_dir() / "sim/configs/simulate-eol-stepping.toml").string();
  EXPECT_EQ(shell(cli() + " simulate --config " + config + " --output " + log.string() + " >/dev/null"), 0);
  return log;
}

TEST(ReportCli, WritesHtmlWithEveryPlotAndSvgFiles) {
  TempDir dir;
  const fs::path log = make_log(dir.path());
  const fs::path store = dir.path() / "calib.json", html = dir.path() / "report.html", svgs = dir.path() / "svg";
  ASSERT_EQ(shell(cli() + " calibrate --method dft --log " + log.string() + " --calib " + store.string() + " >/dev/null"), 0);
  ASSERT_EQ(shell(cli() + " report --log " + log.string() + " --calib " + store.string() + " --output " +
                  html.string() + " --svg " + svgs.string() + " >/dev/null"),
            0);
  const std::string page = test::read_text(html);
  ASSERT_FALSE(page.empty());
  EXPECT_EQ(page.find("http://"), page.find("http://www.w3.org/2000/svg"));  // only the SVG namespace
  EXPECT_EQ(page.find("<script"), std::string::npos);
  EXPECT_EQ(page.find("https://"), std::string::npos);
  for (const char* title : {"Lissajous before calibration", "Lissajous after calibration", "Angle error before calibration",
                            "Angle error after calibration", "Angle error spectrum by harmonic order"}) {
    EXPECT_NE(page.find(title), std::string::npos) << title;
  }
  EXPECT_NE(page.find("Cramér–Rao"), std::string::npos);
  for (const char* name : {"lissajous_before", "lissajous_after", "angle_error_before", "angle_error_after", "error_spectrum"}) {
    const fs::path file = svgs / (std::string(name) + ".svg");
    ASSERT_TRUE(fs::exists(file)) << file;
    const std::string svg = test::read_text(file);
    EXPECT_EQ(xml_problem(svg), "") << file;
    EXPECT_NE(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
    const bool units = svg.find("(°") != std::string::npos || svg.find("(ADC counts)") != std::string::npos ||
                       svg.find("(normalised") != std::string::npos;
    EXPECT_TRUE(units) << name << ": axes without units";
  }
  if (shell("command -v xmllint >/dev/null 2>&1") == 0) {
    EXPECT_EQ(shell("xmllint --noout " + (svgs / "*.svg").string()), 0);
  }
}

TEST(Report, PlateausAndOnlineParametersGiveTheirPlots) {
  auto binding = config::bind(config::GatewayConfig{});
  ASSERT_TRUE(binding) << binding.error();
  const protocol::ResolvedRoles& roles = *binding->roles(1);
  sim::SimulatorConfig config;
  config.seed = 11;
  config.duration_s = 30.0;
  config.motion.kind = sim::MotionKind::kConstantSpeed;
  config.motion.speed_deg_s = 180.0;
  config.temperature.kind = sim::TemperatureKind::kPlateaus;
  config.temperature.plateaus_c = {0.0, 60.0};
  config.temperature.plateau_hold_s = 14.0;
  config.temperature.plateau_transition_s = 2.0;
  config.drift.offset_x_per_c = 1.0;
  auto db = sim::load_simulator_dbc("");
  auto sim = sim::Simulator::create(config, std::move(db.value()));
  ASSERT_TRUE(sim);
  EolCollector collector(roles);
  sim::SimFrame f;
  while (sim->next(f)) collector.add(f.frame);
  EolLog log = collector.take();
  // CALIB_PARAMS snapshots as a gateway would log them.
  for (int i = 0; i < 20; ++i) {
    ParamsSample p;
    p.timestamp_ns = log.samples.front().timestamp_ns + i * 1'000'000'000LL;
    p.offset_x = 150.0 + i;
    p.amplitude_x = p.amplitude_y = 10000.0;
    p.phase_shift_deg = 1.0;
    log.params.push_back(p);
  }
  auto report = make_report(log, ReportInput{"synthetic", std::nullopt, "", {}});
  ASSERT_TRUE(report) << report.error();
  std::vector<std::string> names;
  for (const auto& fig : report->figures) {
    names.push_back(fig.name);
    EXPECT_EQ(xml_problem(fig.svg), "") << fig.name;
  }
  for (const char* name : {"lissajous_before", "lissajous_after", "angle_error_before", "angle_error_after",
                           "error_spectrum", "temperature_offsets", "temperature_amplitudes", "temperature_phase_shift",
                           "online_offsets", "online_amplitudes", "online_phase_shift"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
  EXPECT_NE(report->html.find("fitted ellipse"), std::string::npos);  // no reference in this log
  EXPECT_NE(report->html.find("Offsets against temperature"), std::string::npos);
}

TEST(ReportChromium, RendersReadably) {
  ASSERT_TRUE(fs::exists("/usr/bin/chromium")) << "/usr/bin/chromium missing: run vcan-scripts/install-deps.sh";
  TempDir dir;
  const fs::path log = make_log(dir.path());
  const fs::path html = dir.path() / "report.html", png = dir.path() / "report.png";
  ASSERT_EQ(shell(cli() + " report --log " + log.string() + " --output " + html.string() + " >/dev/null"), 0);
  // No network at all: the page is self-contained, and this machine's network is closed.
  const int rc = shell("timeout 120 /usr/bin/chromium --headless --no-sandbox --disable-gpu --hide-scrollbars "
                       "--disable-background-networking --disable-component-update --disable-sync --no-first-run "
                       "--user-data-dir=" + (dir.path() / "profile").string() + " --window-size=1400,3000 --screenshot=" +
                       png.string() + " file://" + html.string() + " >/dev/null 2>&1");
  EXPECT_EQ(rc, 0);
  ASSERT_TRUE(fs::exists(png));
  const std::string bytes = test::read_text(png);
  ASSERT_GT(bytes.size(), 20000u);  // a page with plots, not a blank one
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  if (const char* keep = std::getenv("ANGLEGW_KEEP_SCREENSHOT")) fs::copy_file(png, keep, fs::copy_options::overwrite_existing);
}

}  // namespace
}  // namespace anglegw::eol
