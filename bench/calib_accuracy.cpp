// Accuracy of the calibration methods against the Cramér–Rao bound on simulated A33230-like sensors.
//
//   calib_accuracy [--trials N] [--samples N] [--seed S]
//
// Calibration error = calibrated angle − true angle on noise-free signals, RMS and peak over a turn
// (720 points), averaged over seeded trials. Bounds for N samples over one turn, A = √(Ax·Ay):
// with reference √3·σ/(A√N) (zero estimated), reference-free 2·σ/(A√N) (constant removed).
// "ratio" = √(mean of RMS²) / bound. Prints one table per scenario. See docs/calibration.md.
#include <anglegw/calib/apply.hpp>
#include <anglegw/calib/crb.hpp>
#include <anglegw/calib/ellipse.hpp>
#include <anglegw/calib/eol.hpp>
#include <anglegw/calib/model.hpp>
#include <anglegw/calib/online.hpp>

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
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: calib_accuracy [--trials N (200)] [--samples N (4096)] [--seed S (1)]\n");
      return 0;
    } else {
      std::fprintf(stderr, "calib_accuracy: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  std::printf("calib_accuracy: trials %d, samples %zu, seed %llu\n", cfg.trials, cfg.samples,
              static_cast<unsigned long long>(cfg.seed));
  const auto t0 = std::chrono::steady_clock::now();
  for (double sigma : {1e-4, 1e-3, 1e-2}) scenario_clean(cfg, sigma);
  scenario_harmonics(cfg);
  scenario_rls_step(cfg);
  scenario_realistic(cfg);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\n(%.1f s)\n", secs);
  return 0;
}
