// Accuracy of the calibration methods against the Cramér–Rao bound on simulated A33230-like sensors.
//
//   calib_accuracy [--trials N] [--samples N] [--seed S] [--only NAME]
//
// Calibration error = calibrated angle − true angle on noise-free signals, RMS and peak over a turn
// (720 points), averaged over seeded trials. Bounds for N samples over one turn, A = √(Ax·Ay):
// with reference √3·σ/(A√N) (zero estimated), reference-free 2·σ/(A√N) (constant removed).
// "ratio" = √(mean of RMS²) / bound. Prints one table per scenario. See docs/calibration.md.
// The bench shapes the simulator does not make (partial arcs, few distinct angles, a reference
// encoder sending cyclically and on arrival only, clipping at the int16 rails) and online
// adaptation from scratch and after a step on sweeps are measured against the bound of exactly the
// samples taken (calib/design.hpp: Fisher information of the design).
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/ellipse.hpp>
#include <anglegw/calib/eol.hpp>
#include <anglegw/calib/model.hpp>
#include <anglegw/calib/online.hpp>
#include <anglegw/calib/design.hpp>
#include <anglegw/calib/saturation.hpp>
#include <anglegw/eol/calibrate.hpp>
#include <anglegw/eol/pairing.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

using namespace anglegw::calib;

namespace {

struct Config {
  int trials = 200;
  std::size_t samples = 4096;
  std::uint64_t seed = 1;
  std::string only;  // one scenario, or all
};

struct Error {
  double rms = 0.0, peak = 0.0;  // degrees
};

// Calibrated-angle error of `est` on the noise-free signals of `truth` at temperature t_c.
Error calibration_error(const SensorParams& truth, const CalibrationSet& set, bool remove_mean, double t_c = 25.0) {
  CalibrationSet s = set;
  s.radius_band = {0.0, 1e9};
  auto c = Corrector::create(s);
  if (!c) return {NAN, NAN};
  constexpr int m = 720;
  double e[m];
  double mean = 0.0;
  for (int i = 0; i < m; ++i) {
    const double t = 2.0 * kPi * i / m;
    const XY xy = simulate_xy(truth, t);
    e[i] = wrap_deg(c->apply(xy.x, xy.y, t_c).angle_deg - t * kDegPerRad);
    mean += e[i] / m;
  }
  Error r;
  for (double v : e) {
    const double d = remove_mean ? v - mean : v;
    r.rms += d * d / m;
    r.peak = std::max(r.peak, std::fabs(d));
  }
  r.rms = std::sqrt(r.rms);
  return r;
}

Error calibration_error(const SensorParams& truth, const SensorParams& est, bool remove_mean) {
  CalibrationSet set;
  set.points.push_back({25.0, est});
  return calibration_error(truth, set, remove_mean);
}

// Offsets up to ±5% of A, amplitude mismatch up to ±10%, phase error up to ±5°, any zero.
SensorParams random_sensor(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  SensorParams p;
  p.amplitude_x = 1.0 + 0.05 * u(rng);
  p.amplitude_y = 1.0 + 0.05 * u(rng);
  p.offset_x = 0.05 * u(rng);
  p.offset_y = 0.05 * u(rng);
  p.phase_y_deg = 180.0 * u(rng);
  p.phase_x_deg = p.phase_y_deg - 5.0 * u(rng);
  return p;
}

struct Signal {
  std::vector<EolSample> eol;
  std::vector<XY> xy;
};

// n samples over `turns` turns from a random start; optional ADC quantisation step.
Signal sample(const SensorParams& p, std::size_t n, double turns, double sigma, std::mt19937_64& rng,
              double lsb = 0.0, double start_deg = -1.0) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 360.0);
  const double start = start_deg < 0.0 ? u(rng) : start_deg;
  Signal s;
  const auto total = static_cast<std::size_t>(static_cast<double>(n) * turns);
  for (std::size_t i = 0; i < total; ++i) {
    const double ref = start + 360.0 * static_cast<double>(i) / static_cast<double>(n);
    const XY m = simulate_xy(p, ref * kRadPerDeg);
    double x = m.x + sigma * g(rng), y = m.y + sigma * g(rng);
    if (lsb > 0.0) {
      x = lsb * std::round(x / lsb);
      y = lsb * std::round(y / lsb);
    }
    s.eol.push_back({ref, x, y});
    s.xy.push_back({x, y});
  }
  return s;
}

struct Row {
  std::string method;
  std::string bound_kind;
  double bound = 0.0;
  double sum_rms = 0.0, sum_rms2 = 0.0, sum_peak = 0.0;
  int ok = 0, failed = 0;
  void add(std::optional<Error> e) {
    if (!e || !std::isfinite(e->rms)) {
      ++failed;
      return;
    }
    ++ok;
    sum_rms += e->rms;
    sum_rms2 += e->rms * e->rms;
    sum_peak += e->peak;
  }
};

void print_table(const char* title, const std::vector<Row>& rows) {
  std::printf("\n%s\n", title);
  std::printf("  %-34s %-10s %11s %11s %11s %11s %7s %6s\n", "method", "bound", "RMS [deg]", "RMS2 [deg]",
              "peak [deg]", "CRB [deg]", "ratio", "fail");
  for (const Row& r : rows) {
    if (r.ok == 0) {
      std::printf("  %-34s %-10s %11s %11s %11s %11.3e %7s %6d\n", r.method.c_str(), r.bound_kind.c_str(), "-", "-", "-",
                  r.bound, "-", r.failed);
      continue;
    }
    const double rms = r.sum_rms / r.ok, rms2 = std::sqrt(r.sum_rms2 / r.ok), peak = r.sum_peak / r.ok;
    std::printf("  %-34s %-10s %11.3e %11.3e %11.3e %11.3e %7.2f %6d\n", r.method.c_str(), r.bound_kind.c_str(), rms,
                rms2, peak, r.bound, r.bound > 0.0 ? rms2 / r.bound : 0.0, r.failed);
  }
}

CalibrationSet set_of(const SensorParams& p) {
  CalibrationSet s;
  s.points.push_back({25.0, p});
  return s;
}

// EOL set seen by the online estimators: the truth disturbed (offsets 2% A, amplitudes 3%, Δφ 1°).
SensorParams disturbed(const SensorParams& p) {
  SensorParams e = p;
  e.offset_x += 0.02;
  e.offset_y -= 0.02;
  e.amplitude_x *= 1.03;
  e.phase_x_deg += 1.0;
  return e;
}

template <typename Est>
SensorParams run_online(Est& est, const Signal& s) {
  for (const XY& xy : s.xy) (void)est.add(xy.x, xy.y, 25.0);
  return est.params();
}

void scenario_clean(const Config& cfg, double sigma) {
  const std::size_t n = cfg.samples;
  std::mt19937_64 rng(cfg.seed * 1000 + static_cast<std::uint64_t>(-std::log10(sigma) * 10));
  const double ref = crb_reference_rad(sigma, 1.0, n) * kDegPerRad;
  const double ref_nc = crb_reference_no_constant_rad(sigma, 1.0, n) * kDegPerRad;
  const double free = crb_reference_free_rad(sigma, 1.0, n) * kDegPerRad;
  std::vector<Row> rows = {{"NLLSQ (LM)", "sqrt3", ref},
                           {"NLLSQ, constant removed", "sqrt2", ref_nc},
                           {"DFT (K=8, 4-sigma harmonic gate)", "sqrt3", ref},
                           {"conic least squares", "2 (free)", free},
                           {"Halir-Flusser", "2 (free)", free},
                           {"RLS conic (1.5 turns fed)", "2 (free)", free},
                           {"seed min/max (1 turn, blend 1)", "2 (free)", free},
                           {"no calibration (EOL disturbed)", "2 (free)", free}};
  for (int t = 0; t < cfg.trials; ++t) {
    SensorParams truth = random_sensor(rng);
    // Bounds are for A = √(Ax·Ay) = 1 (within ±5%): scale the noise so that σ/A is exact.
    const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
    const Signal s = sample(truth, n, 1.0, sigma * a, rng);
    auto nl = fit_nllsq(s.eol);
    rows[0].add(nl ? std::optional(calibration_error(truth, nl->params, false)) : std::nullopt);
    rows[1].add(nl ? std::optional(calibration_error(truth, nl->params, true)) : std::nullopt);
    auto df = fit_dft(s.eol);
    rows[2].add(df ? std::optional(calibration_error(truth, df->params, false)) : std::nullopt);
    EllipseFitOptions eo;
    auto ls = fit_ellipse(s.xy, eo);
    rows[3].add(ls ? std::optional(calibration_error(truth, ls->params, true)) : std::nullopt);
    eo.method = EllipseMethod::kHalirFlusser;
    auto hf = fit_ellipse(s.xy, eo);
    rows[4].add(hf ? std::optional(calibration_error(truth, hf->params, true)) : std::nullopt);
    const SensorParams eol = disturbed(truth);
    RlsConicEstimator rls(set_of(eol));
    const Signal s15 = sample(truth, n, 1.5, sigma * a, rng);
    const SensorParams pr = run_online(rls, s15);
    rows[5].add(rls.state().valid ? std::optional(calibration_error(truth, pr, true)) : std::nullopt);
    MinMaxOptions mo;
    mo.blend = 1.0;
    MinMaxEstimator mm(set_of(eol), mo);
    const Signal s1 = sample(truth, n, 1.02, sigma * a, rng);  // a full turn plus the closing sector
    const SensorParams pm = run_online(mm, s1);
    rows[6].add(mm.state().valid ? std::optional(calibration_error(truth, pm, true)) : std::nullopt);
    rows[7].add(calibration_error(truth, eol, true));
  }
  char title[200];
  std::snprintf(title, sizeof title, "Clean signals: sigma/A = %.0e, N = %zu over one turn, %d trials", sigma, n,
                cfg.trials);
  print_table(title, rows);
}

void scenario_harmonics(const Config& cfg) {
  const std::size_t n = 360;
  const double sigma = 1e-3;
  std::mt19937_64 rng(cfg.seed * 7919);
  std::vector<Row> rows = {{"DFT, harmonic correction", "sqrt3", crb_reference_rad(sigma, 1.0, n) * kDegPerRad},
                           {"DFT, 5-parameter correction only", "-", 0.0},
                           {"NLLSQ 6-parameter", "-", 0.0},
                           {"NLLSQ with harmonics K=4", "-", 0.0}};
  for (int t = 0; t < cfg.trials; ++t) {
    SensorParams truth = random_sensor(rng);
    truth.harmonics[3] = {0.02 * truth.amplitude_x, 0.0, 0.0, -0.02 * truth.amplitude_y};
    const Signal s = sample(truth, n, 1.0, sigma, rng, 0.0, 0.0);
    auto df = fit_dft(s.eol);
    if (df) {
      rows[0].add(calibration_error(truth, df->params, false));
      SensorParams five = df->params;
      five.clear_harmonics();
      rows[1].add(calibration_error(truth, five, false));
    } else {
      rows[0].add(std::nullopt);
      rows[1].add(std::nullopt);
    }
    auto nl = fit_nllsq(s.eol);
    rows[2].add(nl ? std::optional(calibration_error(truth, nl->params, false)) : std::nullopt);
    NllsqOptions o;
    o.harmonic_order = 4;
    auto nh = fit_nllsq(s.eol, o);
    rows[3].add(nh ? std::optional(calibration_error(truth, nh->params, false)) : std::nullopt);
  }
  char title[200];
  std::snprintf(title, sizeof title,
                "2%% 3rd harmonic: sigma/A = 1e-3, N = %zu over one turn, %d trials (goal: peak cut >= 20x)", n,
                cfg.trials);
  print_table(title, rows);
  const double with = rows[0].sum_peak / std::max(1, rows[0].ok), without = rows[1].sum_peak / std::max(1, rows[1].ok);
  std::printf("  peak error cut by harmonic correction: %.0fx\n", without / with);
}

void scenario_rls_step(const Config& cfg) {
  const std::size_t n = cfg.samples;
  const double sigma = 1e-3;
  const double free = crb_reference_free_rad(sigma, 1.0, n) * kDegPerRad;
  std::mt19937_64 rng(cfg.seed * 104729);
  std::vector<Row> rows = {{"RLS before the step", "2 (free)", free},
                           {"RLS 1.0 turn after the step", "2 (free)", free},
                           {"RLS 1.5 turns after the step", "2 (free)", free},
                           {"RLS 2.5 turns after the step", "2 (free)", free},
                           {"min/max 1.5 turns after (blend 1)", "2 (free)", free}};
  int within = 0;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int t = 0; t < cfg.trials; ++t) {
    SensorParams truth = random_sensor(rng);
    const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
    RlsConicEstimator rls(set_of(truth));
    MinMaxOptions mo;
    mo.blend = 1.0;
    MinMaxEstimator mm(set_of(truth), mo);
    const double before_turns = 2.0 + u(rng);  // step at a random phase of the update cycle
    const Signal s0 = sample(truth, n, before_turns, sigma * a, rng, 0.0, 0.0);
    run_online(rls, s0);
    run_online(mm, s0);
    rows[0].add(calibration_error(truth, rls.params(), true));
    SensorParams stepped = truth;
    std::uniform_real_distribution<double> dir(0.0, 2.0 * kPi);
    const double d = dir(rng);
    stepped.offset_x += 0.02 * a * std::cos(d);
    stepped.offset_y += 0.02 * a * std::sin(d);
    const double start = std::fmod(360.0 * before_turns, 360.0);
    double done = 0.0;
    for (double mark : {1.0, 1.5, 2.5}) {
      const Signal s = sample(stepped, n, mark - done, sigma * a, rng, 0.0, std::fmod(start + 360.0 * done, 360.0));
      run_online(rls, s);
      if (mark <= 1.5) run_online(mm, s);
      done = mark;
      const Error e = calibration_error(stepped, rls.params(), true);
      rows[mark == 1.0 ? 1 : (mark == 1.5 ? 2 : 3)].add(e);
      if (mark == 1.5) {
        within += e.rms <= 2.0 * free ? 1 : 0;
        rows[4].add(calibration_error(stepped, mm.params(), true));
      }
    }
  }
  char title[200];
  std::snprintf(title, sizeof title,
                "RLS after an offset step of 2%% of A: sigma/A = 1e-3, N = %zu per turn, %d trials (goal: < 2x bound "
                "within 1.5 turns)",
                n, cfg.trials);
  print_table(title, rows);
  std::printf("  trials within 2x the bound 1.5 turns after the step: %d of %d\n", within, cfg.trials);
}

// Realistic: 2nd and 3rd harmonics up to 2%, 12-bit ADC quantisation, offsets/amplitudes drifting with
// temperature (EOL at 25 °C and 85 °C, evaluated at 55 °C with a quadratic drift component).
void scenario_realistic(const Config& cfg) {
  const std::size_t n = 360;
  const double sigma = 1e-3;
  std::mt19937_64 rng(cfg.seed * 15485863);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Row> rows = {{"DFT + harmonics, 2-point T table", "-", 0.0},
                           {"NLLSQ 6-param, 2-point T table", "-", 0.0},
                           {"DFT + harmonics at 25 C only", "-", 0.0},
                           {"conic LS (one turn at 55 C)", "-", 0.0}};
  const double lsb = 3.0 / 4096.0;  // 12 bits over ±1.5 A
  for (int t = 0; t < cfg.trials; ++t) {
    const SensorParams base = random_sensor(rng);
    const HarmonicTerm h2{0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng)};
    const HarmonicTerm h3{0.02 * u(rng), 0.0, 0.0, 0.02 * u(rng)};
    auto at = [&](double temp_c) {
      SensorParams p = base;
      const double dt = (temp_c - 25.0) / 60.0;
      p.offset_x += 0.01 * dt + 0.002 * dt * dt;
      p.offset_y -= 0.008 * dt;
      p.amplitude_x *= 1.0 - 0.06 * dt + 0.004 * dt * dt;
      p.amplitude_y *= 1.0 - 0.05 * dt;
      p.harmonics[2] = {h2.x_cos * p.amplitude_x, h2.x_sin * p.amplitude_x, h2.y_cos * p.amplitude_y,
                        h2.y_sin * p.amplitude_y};
      p.harmonics[3] = {h3.x_cos * p.amplitude_x, 0.0, 0.0, h3.y_sin * p.amplitude_y};
      return p;
    };
    std::mt19937_64 hr(rng());
    const SensorParams p25 = at(25.0), p85 = at(85.0), p55 = at(55.0);
    const Signal s85 = sample(p85, n, 1.0, sigma, hr, lsb, 0.0);
    const Signal s25b = sample(p25, n, 1.0, sigma, hr, lsb, 0.0);
    auto d25 = fit_dft(s25b.eol), d85 = fit_dft(s85.eol);
    if (d25 && d85) {
      CalibrationSet set;
      set.points = {{25.0, d25->params}, {85.0, d85->params}};
      rows[0].add(calibration_error(p55, set, false, 55.0));
      CalibrationSet one;
      one.points = {{25.0, d25->params}};
      rows[2].add(calibration_error(p55, one, false, 55.0));
    } else {
      rows[0].add(std::nullopt);
      rows[2].add(std::nullopt);
    }
    auto n25 = fit_nllsq(s25b.eol), n85 = fit_nllsq(s85.eol);
    if (n25 && n85) {
      CalibrationSet set;
      set.points = {{25.0, n25->params}, {85.0, n85->params}};
      rows[1].add(calibration_error(p55, set, false, 55.0));
    } else {
      rows[1].add(std::nullopt);
    }
    const Signal s55 = sample(p55, 4096, 1.0, sigma, hr, lsb);
    auto ls = fit_ellipse(s55.xy);
    rows[3].add(ls ? std::optional(calibration_error(p55, ls->params, true)) : std::nullopt);
  }
  char title[200];
  std::snprintf(title, sizeof title,
                "Realistic: harmonics up to 2%%, 12-bit ADC, temperature drift, evaluated at 55 C; sigma/A = 1e-3, "
                "%d trials",
                cfg.trials);
  print_table(title, rows);
}

// ---------------------------------------------------------------------------------------------
// Bench shapes the simulator does not make, and online adaptation from scratch.

// RMS (and the mean removed) of calibrated − true over the evaluation angles.
double error_over(const SensorParams& truth, const SensorParams& est, const std::vector<double>& eval_deg,
                  bool remove_mean) {
  CalibrationSet set;
  set.points.push_back({25.0, est});
  set.radius_band = {0.0, 1e9};
  auto c = Corrector::create(set);
  if (!c) return NAN;
  std::vector<double> e;
  double mean = 0.0;
  for (double a : eval_deg) {
    const XY xy = simulate_xy(truth, a * kRadPerDeg);
    e.push_back(wrap_deg(c->apply(xy.x, xy.y, 25.0).angle_deg - a));
    mean += e.back() / static_cast<double>(eval_deg.size());
  }
  double ss = 0.0;
  for (double v : e) ss += (remove_mean ? v - mean : v) * (remove_mean ? v - mean : v);
  return std::sqrt(ss / static_cast<double>(e.size()));
}

std::vector<double> arc_points(double start_deg, double span_deg) {
  std::vector<double> a;
  for (double v = 0.25; v < span_deg; v += 0.5) a.push_back(start_deg + v);
  return a;
}

// Ratio rows: √(Σ e²)/√(Σ b²) over trials, each trial's bound that of its own samples.
struct RatioRow {
  std::string name;
  double e2 = 0.0, b2 = 0.0, bound_sum = 0.0;
  int ok = 0, refused = 0;
  void add(double e, double b) {
    if (!std::isfinite(e) || !std::isfinite(b)) {
      ++refused;
      return;
    }
    e2 += e * e;
    b2 += b * b;
    bound_sum += b;
    ++ok;
  }
};

void print_ratios(const char* title, const std::vector<RatioRow>& rows) {
  std::printf("\n%s\n", title);
  std::printf("  %-46s %11s %11s %7s %8s\n", "case", "RMS [deg]", "bound [deg]", "ratio", "refused");
  for (const RatioRow& r : rows) {
    if (r.ok == 0) {
      std::printf("  %-46s %11s %11s %7s %8d\n", r.name.c_str(), "-", "-", "-", r.refused);
      continue;
    }
    std::printf("  %-46s %11.3e %11.3e %7.2f %8d\n", r.name.c_str(), std::sqrt(r.e2 / r.ok), r.bound_sum / r.ok,
                std::sqrt(r.e2 / r.b2), r.refused);
  }
}

AngleHistogram histogram_of(const std::vector<double>& angles_deg) {
  AngleHistogram h;
  for (double a : angles_deg) h.add(a);
  return h;
}

// A continuous table over [start, start + span) at 0.1° per sample: the 6-parameter model's bound over
// the arc covered; NLLSQ with the default K = 5 and its gate, without the gate (before), K = 1; and
// the conic fit against the reference-free bound of the arc.
void scenario_partial_arcs(const Config& cfg) {
  const double sigma = 1e-3;
  std::mt19937_64 rng(cfg.seed * 31337);
  std::uniform_real_distribution<double> start_of(0.0, 360.0);
  for (double span : {185.0, 200.0, 270.0}) {
    std::vector<RatioRow> rows = {{"NLLSQ K=5, harmonic gate for the arc (default)"},
                                  {"NLLSQ K=5, no gate (before)"},
                                  {"NLLSQ K=1"},
                                  {"NLLSQ K=5 gated, over the whole turn"},
                                  {"conic least squares (reference-free bound)"}};
    for (int t = 0; t < cfg.trials; ++t) {
      const SensorParams truth = random_sensor(rng);
      const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
      const double start = start_of(rng);
      const Signal s = sample(truth, 3600, span / 360.0, sigma * a, rng, 0.0, start);
      std::vector<double> angles;
      for (const EolSample& e : s.eol) angles.push_back(e.reference_deg);
      const AngleHistogram h = histogram_of(angles);
      const DesignBound b = reference_design_bound(truth, 0, h, sigma * a);
      const auto arc = arc_points(start, span), turn = arc_points(0.0, 360.0);
      NllsqOptions o;
      o.harmonic_order = 5;
      auto gated = fit_nllsq(s.eol, o);
      rows[0].add(gated ? error_over(truth, gated->params, arc, false) : NAN, b.arc_rms_rad * kDegPerRad);
      rows[3].add(gated ? error_over(truth, gated->params, turn, false) : NAN, b.turn_rms_rad * kDegPerRad);
      o.harmonic_gate_sigma = 0.0;
      o.max_design_factor = 0.0;
      auto all = fit_nllsq(s.eol, o);
      rows[1].add(all ? error_over(truth, all->params, arc, false) : NAN, b.arc_rms_rad * kDegPerRad);
      NllsqOptions one;
      auto k1 = fit_nllsq(s.eol, one);
      rows[2].add(k1 ? error_over(truth, k1->params, arc, false) : NAN, b.arc_rms_rad * kDegPerRad);
      auto ls = fit_ellipse(s.xy);
      const DesignBound f = reference_free_design_bound(truth, h, sigma * a);
      rows[4].add(ls ? error_over(truth, ls->params, arc, true) : NAN, f.arc_rms_rad * kDegPerRad);
    }
    char title[200];
    std::snprintf(title, sizeof title,
                  "Partial arc of %.0f deg (0.1 deg per sample), sigma/A = 1e-3, %d trials: error over the arc vs the "
                  "bound of these samples",
                  span, cfg.trials);
    print_ratios(title, rows);
  }
}

// Samples at n distinct angles only (a table logged at rest, 300 samples each): what every method
// makes of it — refused, or its error against the bound of these samples.
void scenario_sparse_angles(const Config& cfg) {
  const double sigma = 1e-3;
  std::mt19937_64 rng(cfg.seed * 27644437);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 360.0);
  std::vector<RatioRow> rows;
  for (int n : {3, 4, 5, 6, 8, 12}) {
    RatioRow nl{"NLLSQ, " + std::to_string(n) + " angles"}, df{"DFT, " + std::to_string(n) + " angles"},
        el{"conic LS, " + std::to_string(n) + " angles (reference-free)"};
    for (int t = 0; t < cfg.trials; ++t) {
      const SensorParams truth = random_sensor(rng);
      const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
      const double start = u(rng);
      std::vector<EolSample> samples, means;
      std::vector<XY> xy;
      std::vector<double> angles;
      for (int k = 0; k < n; ++k) {
        const double ref = std::fmod(start + 360.0 * k / n, 360.0);
        const XY m = simulate_xy(truth, ref * kRadPerDeg);
        double sx = 0.0, sy = 0.0;
        for (int i = 0; i < 300; ++i) {
          const double x = m.x + sigma * a * g(rng), y = m.y + sigma * a * g(rng);
          samples.push_back({ref, x, y});
          xy.push_back({x, y});
          angles.push_back(ref);
          sx += x;
          sy += y;
        }
        means.push_back({ref, sx / 300.0, sy / 300.0});
      }
      const AngleHistogram h = histogram_of(angles);
      const double bound = reference_design_bound(truth, 0, h, sigma * a).arc_rms_rad * kDegPerRad;
      NllsqOptions o;
      o.harmonic_order = std::clamp((static_cast<int>(h.distinct_angles()) - 2) / 2, 1, 5);
      auto r = fit_nllsq(samples, o);
      nl.add(r ? error_over(truth, r->params, arc_points(0.0, 360.0), false) : NAN, bound);
      auto d = fit_dft(means);
      df.add(d ? error_over(truth, d->params, arc_points(0.0, 360.0), false) : NAN, bound);
      auto e = fit_ellipse(xy);
      const double free_bound = reference_free_design_bound(truth, h, sigma * a).arc_rms_rad * kDegPerRad;
      el.add(e ? error_over(truth, e->params, arc_points(0.0, 360.0), true) : NAN,
             std::isfinite(free_bound) ? free_bound : 0.0);
    }
    rows.push_back(nl);
    rows.push_back(df);
    rows.push_back(el);
  }
  char title[160];
  std::snprintf(title, sizeof title, "Few distinct angles (300 samples each), sigma/A = 1e-3, %d trials: refused or "
                                     "the error over a turn vs the bound", cfg.trials);
  print_ratios(title, rows);
}

// A stepping bench whose encoder sends REF_ANGLE every 10 ms and once on arrival, never when the
// table leaves (36 positions, 20 ms moves, two turns); eol::calibrate pairs it.
void scenario_real_encoder(const Config& cfg) {
  const double sigma = 3.0;  // counts, A = 10000
  std::mt19937_64 rng(cfg.seed * 49979687);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<RatioRow> rows;
  for (double dwell_ms : {25.0, 33.0, 95.0}) {
    RatioRow nl{"NLLSQ, dwell " + std::to_string(static_cast<int>(dwell_ms)) + " ms"},
        df{"DFT, dwell " + std::to_string(static_cast<int>(dwell_ms)) + " ms"};
    int wrong = 0;
    for (int t = 0; t < std::max(1, cfg.trials / 4); ++t) {
      SensorParams truth = random_sensor(rng);
      truth.offset_x *= 10000.0;
      truth.offset_y *= 10000.0;
      truth.amplitude_x *= 10000.0;
      truth.amplitude_y *= 10000.0;
      const double slot = (dwell_ms + 20.0) * 1e-3, phase = 0.01 * u(rng);
      const int positions = 72;  // two turns of 36
      const auto angle = [&](double time) {
        const int i = std::min(positions - 1, static_cast<int>(time / slot));
        const double tau = time - i * slot, dwell = dwell_ms * 1e-3;
        const double f = tau < dwell ? 0.0 : 0.5 - 0.5 * std::cos(kPi * (tau - dwell) / 0.02);
        return 10.0 * (i + f);
      };
      const auto resting = [&](double time) { return time - std::floor(time / slot) * slot < dwell_ms * 1e-3; };
      anglegw::eol::EolLog log;
      log.reference_cycle_ms = 10.0;
      std::vector<double> truth_deg;
      const double duration = positions * slot;
      for (int i = 0; i < static_cast<int>(duration * 1000.0); ++i) {
        const double time = i * 1e-3;
        const XY m = simulate_xy(truth, angle(time) * kRadPerDeg);
        log.samples.push_back({static_cast<std::int64_t>(i) * 1'000'000, static_cast<float>(std::round(m.x + sigma * g(rng))),
                               static_cast<float>(std::round(m.y + sigma * g(rng))), 25.0f, false});
        truth_deg.push_back(angle(time));
      }
      std::vector<double> times;
      for (double time = phase; time < duration; time += 0.01) times.push_back(time);
      for (int i = 1; i < positions; ++i) times.push_back(i * slot + 1e-6);  // on arrival
      std::sort(times.begin(), times.end());
      for (double time : times)
        log.references.push_back({static_cast<std::int64_t>(std::llround(time * 1e9)), std::fmod(angle(time), 360.0),
                                  resting(time)});
      anglegw::eol::PairingOptions po;
      po.cycle_ms = 10.0;
      const auto paired = anglegw::eol::pair_samples(log.samples, log.references, po);
      std::vector<double> used;
      for (const auto& p : paired.paired) {
        used.push_back(truth_deg[p.sample_index]);
        wrong += std::fabs(wrap_deg(truth_deg[p.sample_index] - p.reference_deg)) > 1e-6 ? 1 : 0;
      }
      const double bound =
          reference_design_bound(truth, 0, histogram_of(used), std::sqrt(sigma * sigma + 1.0 / 12.0)).arc_rms_rad *
          kDegPerRad;
      anglegw::eol::CalibrateOptions o;
      o.method = anglegw::eol::CalibMethod::kNllsq;
      auto r = anglegw::eol::calibrate(log, o);
      nl.add(r ? error_over(truth, r->primary().params, arc_points(0.0, 360.0), false) : NAN, bound);
      o.method = anglegw::eol::CalibMethod::kDft;
      auto d = anglegw::eol::calibrate(log, o);
      df.add(d ? error_over(truth, d->primary().params, arc_points(0.0, 360.0), false) : NAN, bound);
    }
    nl.name += " (" + std::to_string(wrong) + " moving samples paired)";
    rows.push_back(nl);
    rows.push_back(df);
  }
  char title[160];
  std::snprintf(title, sizeof title,
                "Reference encoder sending cyclically (10 ms) and on arrival only, sigma = 3 counts, %d trials per dwell",
                std::max(1, cfg.trials / 4));
  print_ratios(title, rows);
}

// x peaks 80 counts beyond the int16 rail (a 12° arc clipped); a continuous bench over 1.1 turns.
// With the samples at the rails flagged (as the collector does) and, for comparison, without.
void scenario_clipping(const Config& cfg) {
  const double sigma = 3.0;
  std::mt19937_64 rng(cfg.seed * 86028121);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 360.0);
  std::vector<RatioRow> rows = {{"NLLSQ, rail samples left out"},        {"NLLSQ, rail samples used (before)"},
                                {"conic LS, rail samples left out"},     {"conic LS, rail samples used (before)"},
                                {"min/max, rail samples left out"},      {"min/max, rail samples used (before)"}};
  const RailDetector rails;
  double clipped_fraction = 0.0;
  const int trials = std::max(1, cfg.trials / 4);
  for (int t = 0; t < trials; ++t) {
    SensorParams truth = random_sensor(rng);
    truth.amplitude_x = 32700.0;
    truth.amplitude_y = 32000.0;
    truth.offset_x = 150.0;
    truth.offset_y = -90.0;
    const double start = u(rng);
    anglegw::eol::EolLog flagged, unflagged;
    std::vector<double> used_deg;
    for (int i = 0; i < 11000; ++i) {
      const double ref = start + 0.036 * i;
      const XY m = simulate_xy(truth, ref * kRadPerDeg);
      const double x = std::clamp(std::round(m.x + sigma * g(rng)), -32768.0, 32767.0);
      const double y = std::clamp(std::round(m.y + sigma * g(rng)), -32768.0, 32767.0);
      const bool at_rail = rails.at_rail(x, y);
      const anglegw::eol::RawSample s{static_cast<std::int64_t>(i) * 1'000'000, static_cast<float>(x),
                                      static_cast<float>(y), 25.0f, at_rail};
      flagged.samples.push_back(s);
      unflagged.samples.push_back({s.timestamp_ns, s.x, s.y, 25.0f, false});
      flagged.saturated += at_rail ? 1 : 0;
      clipped_fraction += at_rail ? 1.0 / (11000.0 * trials) : 0.0;
      if (!at_rail) used_deg.push_back(ref);
      if (i % 10 == 0) {
        const anglegw::eol::ReferenceSample r{s.timestamp_ns, std::fmod(ref, 360.0), false};
        flagged.references.push_back(r);
        unflagged.references.push_back(r);
      }
    }
    const AngleHistogram h = histogram_of(used_deg);
    const double s_eff = std::sqrt(sigma * sigma + 1.0 / 12.0);
    const double ref_bound = reference_design_bound(truth, 0, h, s_eff).arc_rms_rad * kDegPerRad;
    const double free_bound = reference_free_design_bound(truth, h, s_eff).arc_rms_rad * kDegPerRad;
    const auto turn = arc_points(0.0, 360.0);
    int row = 0;
    for (auto method : {anglegw::eol::CalibMethod::kNllsq, anglegw::eol::CalibMethod::kEllipse,
                        anglegw::eol::CalibMethod::kMinMax}) {
      const bool reference = method == anglegw::eol::CalibMethod::kNllsq;
      for (const anglegw::eol::EolLog* log : {&flagged, &unflagged}) {
        anglegw::eol::CalibrateOptions o;
        o.method = method;
        auto r = anglegw::eol::calibrate(*log, o);
        rows[static_cast<std::size_t>(row++)].add(
            r ? error_over(truth, r->primary().params, turn, !reference) : NAN, reference ? ref_bound : free_bound);
      }
    }
  }
  char title[200];
  std::snprintf(title, sizeof title,
                "Clipping at the int16 rails (%.1f %% of the samples at or near them), sigma = 3 counts, %d trials",
                100.0 * clipped_fraction, trials);
  print_ratios(title, rows);
}

// A sensor anywhere in the model's envelope: |dphi| <= 45 deg, offsets <= 50 % of A in any direction,
// amplitude ratio 0.5–2 (log-uniform).
SensorParams envelope_sensor(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SensorParams p;
  const double ratio = std::exp(std::log(2.0) * (2.0 * u(rng) - 1.0));
  p.amplitude_x = std::sqrt(ratio);
  p.amplitude_y = 1.0 / std::sqrt(ratio);
  const double r = 0.5 * std::sqrt(u(rng)), d = 2.0 * kPi * u(rng);
  p.offset_x = r * std::cos(d);
  p.offset_y = r * std::sin(d);
  p.phase_y_deg = 360.0 * u(rng) - 180.0;
  p.phase_x_deg = p.phase_y_deg - 90.0 * (u(rng) - 0.5);
  return p;
}

double exact_free_bound_deg(const SensorParams& p, double sigma, std::size_t n) {
  AngleHistogram h;
  for (std::size_t i = 0; i < n; ++i) h.add(360.0 * (static_cast<double>(i) + 0.5) / static_cast<double>(n));
  return reference_free_design_bound(p, h, sigma).turn_rms_rad * kDegPerRad;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// RLS and min/max from scratch (no store: the gateway's guess of offsets 0 and the first sample's
// radius), constant rotation: when the first estimate comes, how far it is, and the error against
// this sensor's own bound after 1 and 1.5 turns.
void scenario_online_from_scratch(const Config& cfg) {
  const double sigma = 1e-3;
  const std::size_t n = cfg.samples;
  std::mt19937_64 rng(cfg.seed * 122949829);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 360.0);
  std::vector<double> first_turns, within_turns, first_ratio, at1, at15, minmax_at25;
  int engaged_minmax = 0;
  for (int t = 0; t < cfg.trials; ++t) {
    const SensorParams truth = envelope_sensor(rng);
    const double bound = exact_free_bound_deg(truth, sigma, n);
    const double start = u(rng);
    const XY x0 = simulate_xy(truth, start * kRadPerDeg);
    SensorParams guess;
    guess.amplitude_x = guess.amplitude_y = std::hypot(x0.x, x0.y);
    RlsOptions ro;
    ro.from_scratch = true;
    RlsConicEstimator rls(set_of(guess), ro);
    MinMaxOptions mo;
    mo.from_scratch = true;
    MinMaxEstimator mm(set_of(guess), mo);
    double first = NAN, within = NAN;
    for (std::size_t i = 0; i < n * 5 / 2; ++i) {
      const XY m = simulate_xy(truth, (start + 360.0 * static_cast<double>(i) / static_cast<double>(n)) * kRadPerDeg);
      const double x = m.x + sigma * g(rng), y = m.y + sigma * g(rng);
      (void)mm.add(x, y, 25.0);
      if (i >= n * 3 / 2) continue;
      (void)rls.add(x, y, 25.0);
      const double turns = static_cast<double>(i + 1) / static_cast<double>(n);
      if (rls.state().valid && std::isnan(first)) {
        first = turns;
        first_ratio.push_back(calibration_error(truth, rls.params(), true).rms / bound);
      }
      if (rls.state().valid && std::isnan(within) && i % 64 == 0 &&
          calibration_error(truth, rls.params(), true).rms <= 2.0 * bound)
        within = turns;
      if (i + 1 == n) at1.push_back(rls.state().valid ? calibration_error(truth, rls.params(), true).rms / bound : INFINITY);
    }
    at15.push_back(rls.state().valid ? calibration_error(truth, rls.params(), true).rms / bound : INFINITY);
    first_turns.push_back(std::isnan(first) ? INFINITY : first);
    within_turns.push_back(std::isnan(within) ? INFINITY : within);
    if (mm.state().valid) {
      ++engaged_minmax;
      minmax_at25.push_back(calibration_error(truth, mm.params(), true).rms / bound);
    }
  }
  const auto within2 = [](const std::vector<double>& v) {
    return static_cast<int>(std::count_if(v.begin(), v.end(), [](double r) { return r <= 2.0; }));
  };
  std::printf("\nOnline from scratch: sensors anywhere in the envelope (|dphi| <= 45 deg, offsets <= 50 %% A, "
              "Ax/Ay 0.5-2), sigma/A = 1e-3, N = %zu per turn, %d trials; bound: each sensor's own (reference-free, "
              "one turn)\n",
              n, cfg.trials);
  std::printf("  RLS first estimate after turns: median %.2f, 95 %% %.2f, max %.2f; its error: median %.2f x, max %.2f x "
              "the bound\n",
              quantile(first_turns, 0.5), quantile(first_turns, 0.95), quantile(first_turns, 1.0),
              quantile(first_ratio, 0.5), quantile(first_ratio, 1.0));
  std::printf("  RLS within 2x the bound after turns: median %.2f, 95 %% %.2f, max %.2f\n", quantile(within_turns, 0.5),
              quantile(within_turns, 0.95), quantile(within_turns, 1.0));
  std::printf("  RLS error / bound after 1 turn: median %.2f, 95 %% %.2f; after 1.5 turns: median %.2f, 95 %% %.2f, "
              "max %.2f; within 2x after 1.5 turns: %d of %d\n",
              quantile(at1, 0.5), quantile(at1, 0.95), quantile(at15, 0.5), quantile(at15, 0.95), quantile(at15, 1.0),
              within2(at15), cfg.trials);
  std::printf("  min/max engaged after 2.5 turns: %d of %d; error / bound median %.1f, max %.1f\n", engaged_minmax,
              cfg.trials, quantile(minmax_at25, 0.5), quantile(minmax_at25, 1.0));
}

// The step test of scenario_rls_step on ±1.5-turn steering sweeps (N per turn of travel on average),
// with the distribution 1.5 turns of travel after the step. The bound is that of the samples of the
// last turn of travel, what the memory can hold (a sweep's speed varies: 1.5 turns through its fast
// middle hold fewer samples than the average).
void scenario_rls_step_sweeps(const Config& cfg) {
  const std::size_t n = cfg.samples;
  const double sigma = 1e-3;
  std::mt19937_64 rng(cfg.seed * 160481183);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (bool sweep : {false, true}) {
    std::vector<double> ratios;
    for (int t = 0; t < cfg.trials; ++t) {
      const SensorParams truth = random_sensor(rng);
      const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
      const double c = 360.0 * u(rng), phase = u(rng);
      const auto angle = [&](std::size_t i) {
        const double turns = static_cast<double>(i) / static_cast<double>(n);
        return sweep ? c + 540.0 * std::sin(2.0 * kPi * (turns / 6.0 + phase)) : c + 360.0 * turns;
      };
      RlsConicEstimator rls(set_of(truth));
      const auto step_at = static_cast<std::size_t>((3.0 + 3.0 * u(rng)) * static_cast<double>(n));
      SensorParams now = truth;
      const double d = 2.0 * kPi * u(rng);
      double travelled = 0.0;
      std::size_t last_turn = 0;  // samples within the last 360° of travel
      for (std::size_t i = 0; travelled < 540.0; ++i) {
        if (i == step_at) {
          now.offset_x += 0.02 * a * std::cos(d);
          now.offset_y += 0.02 * a * std::sin(d);
        }
        const XY m = simulate_xy(now, angle(i) * kRadPerDeg);
        (void)rls.add(m.x + sigma * a * g(rng), m.y + sigma * a * g(rng), 25.0);
        if (i >= step_at) travelled += std::fabs(angle(i + 1) - angle(i));
        last_turn += travelled > 180.0 ? 1 : 0;
      }
      ratios.push_back(calibration_error(now, rls.params(), true).rms /
                       (crb_reference_free_rad(sigma, 1.0, last_turn) * kDegPerRad));
    }
    const int within = static_cast<int>(std::count_if(ratios.begin(), ratios.end(), [](double r) { return r <= 2.0; }));
    std::printf("\nRLS 1.5 turns of travel after a 2%% A offset step, %s, sigma/A = 1e-3, N = %zu per turn (bound: "
                "the last turn's samples), %d trials\n",
                sweep ? "+-1.5-turn steering sweeps" : "constant rotation", n, cfg.trials);
    std::printf("  error / bound: median %.2f, 90 %% %.2f, 95 %% %.2f, max %.2f; within 2x: %d of %d (%.1f %%)\n",
                quantile(ratios, 0.5), quantile(ratios, 0.9), quantile(ratios, 0.95), quantile(ratios, 1.0), within,
                cfg.trials, 100.0 * within / cfg.trials);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Config cfg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "calib_accuracy: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--trials") {
      cfg.trials = std::max(1, std::atoi(next()));
    } else if (a == "--samples") {
      cfg.samples = static_cast<std::size_t>(std::max(64, std::atoi(next())));
    } else if (a == "--seed") {
      cfg.seed = std::strtoull(next(), nullptr, 10);
    } else if (a == "--only") {
      cfg.only = next();
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: calib_accuracy [--trials N (200)] [--samples N (4096)] [--seed S (1)] [--only clean|harmonics|"
                  "step|realistic|arcs|sparse|encoder|clipping|scratch|sweeps]\n");
      return 0;
    } else {
      std::fprintf(stderr, "calib_accuracy: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  std::printf("calib_accuracy: trials %d, samples %zu, seed %llu\n", cfg.trials, cfg.samples,
              static_cast<unsigned long long>(cfg.seed));
  const auto t0 = std::chrono::steady_clock::now();
  const auto run = [&](const char* name) { return cfg.only.empty() || cfg.only == name; };
  if (run("clean"))
    for (double sigma : {1e-4, 1e-3, 1e-2}) scenario_clean(cfg, sigma);
  if (run("harmonics")) scenario_harmonics(cfg);
  if (run("step")) scenario_rls_step(cfg);
  if (run("realistic")) scenario_realistic(cfg);
  if (run("arcs")) scenario_partial_arcs(cfg);
  if (run("sparse")) scenario_sparse_angles(cfg);
  if (run("encoder")) scenario_real_encoder(cfg);
  if (run("clipping")) scenario_clipping(cfg);
  if (run("scratch")) scenario_online_from_scratch(cfg);
  if (run("sweeps")) scenario_rls_step_sweeps(cfg);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\n(%.1f s)\n", secs);
  return 0;
}
