// anglegw calibrate on simulator logs: every method recovers the simulator's parameters within
// tolerances derived from the noise, the JSON line has every field, plateaus give a table, the store
// merge keeps the gateway's state, and DFT says what is missing.
#include "anglegw/eol/calibrate.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "anglegw/calib/store.hpp"
#include "anglegw/calib/store_lock.hpp"
#include "anglegw/config/binding.hpp"
#include "anglegw/sim/simulator.hpp"
#include "test_files.hpp"

namespace anglegw::eol {
namespace {

namespace fs = std::filesystem;

// The shipped binding of sensor 1, as every command reads a bench.
const protocol::ResolvedRoles& roles() {
  static const config::Binding binding = config::bind(config::GatewayConfig{}).value();
  return *binding.roles(1);
}

sim::SimulatorConfig shipped_config(const std::string& name) {
  auto c = sim::load_simulator_config(test::source_dir() / "sim/configs" / name);
  EXPECT_TRUE(c) << (c ? "" : c.error().message);
  return c.value();
}

EolLog simulate(const sim::SimulatorConfig& config) {
  auto db = sim::load_simulator_dbc("");
  auto sim = sim::Simulator::create(config, std::move(db.value()));
  EXPECT_TRUE(sim) << (sim ? "" : sim.error().message);
  EolCollector collector(roles());
  sim::SimFrame f;
  while (sim->next(f)) collector.add(f.frame);
  return collector.take();
}

// Effective per-channel noise: the simulator's σ plus the ADC rounding (1/12 count²).
double sigma_eff(const sim::SimulatorConfig& c) {
  return std::sqrt(c.sensor_model.noise_sigma * c.sensor_model.noise_sigma + 1.0 / 12.0);
}

struct Tolerance {
  double offset = 0.0, amplitude = 0.0, phase_deg = 0.0;
};

// With a reference: 6 standard errors of least squares over N samples spread over a turn:
// σ(O) = σ/√N, σ(A) = σ·√(2/N), σ(φ) = √2·σ/(A·√N) rad.
Tolerance reference_tolerance(double sigma, double amplitude, std::size_t n) {
  const double rn = std::sqrt(static_cast<double>(n));
  return {6.0 * sigma / rn, 6.0 * sigma * std::sqrt(2.0) / rn, 6.0 * std::sqrt(2.0) * sigma / (amplitude * rn) * calib::kDegPerRad};
}

// Without a reference the harmonics are not modelled: a harmonic of amplitude h moves the extremes
// (min/max) and the fitted conic by up to h, and Δφ by up to 2h/A rad; minmax also sees the extremes
// of the noise (about 4σ over thousands of samples), so allow 6σ more.
Tolerance reference_free_tolerance(const calib::SensorParams& truth, double sigma) {
  double h = 0.0;
  for (const auto& t : truth.harmonics)
    h += std::max(std::hypot(t.x_cos, t.x_sin), std::hypot(t.y_cos, t.y_sin));
  const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
  return {h + 6.0 * sigma, h + 6.0 * sigma, (2.0 * h + 6.0 * sigma) / a * calib::kDegPerRad};
}

void expect_params(const CalibrationSetResult& set, const calib::SensorParams& truth, const Tolerance& tol,
                   bool absolute_phases, const std::string& what) {
  const calib::SensorParams& p = set.params;
  SCOPED_TRACE(what);
  std::printf("[ %s ] N=%zu Ox %.3f (%.3f) Oy %.3f (%.3f) Ax %.3f (%.3f) Ay %.3f (%.3f) dphi %.5f (%.5f) phy %.5f (%.5f) "
              "rms %.5f crb %.6f sigma %.3f; tol O %.3f A %.3f phi %.5f\n",
              what.c_str(), set.samples, p.offset_x, truth.offset_x, p.offset_y, truth.offset_y, p.amplitude_x,
              truth.amplitude_x, p.amplitude_y, truth.amplitude_y, p.phase_shift_deg(), truth.phase_shift_deg(),
              p.phase_y_deg, truth.phase_y_deg, set.residual_rms_deg.value_or(-1.0), set.crb_rms_deg, set.noise_sigma,
              tol.offset, tol.amplitude, tol.phase_deg);
  EXPECT_NEAR(p.offset_x, truth.offset_x, tol.offset);
  EXPECT_NEAR(p.offset_y, truth.offset_y, tol.offset);
  EXPECT_NEAR(p.amplitude_x, truth.amplitude_x, tol.amplitude);
  EXPECT_NEAR(p.amplitude_y, truth.amplitude_y, tol.amplitude);
  EXPECT_NEAR(p.phase_shift_deg(), truth.phase_shift_deg(), tol.phase_deg);
  if (absolute_phases) {
    EXPECT_NEAR(p.phase_x_deg, truth.phase_x_deg, tol.phase_deg);
    EXPECT_NEAR(p.phase_y_deg, truth.phase_y_deg, tol.phase_deg);
  }
}

Result<CalibrateResult, Error> run(const EolLog& log, CalibMethod method) {
  CalibrateOptions o;
  o.method = method;
  return calibrate(log, o);
}

class CalibrateBench : public ::testing::TestWithParam<const char*> {};

TEST_P(CalibrateBench, EveryMethodRecoversTheParameters) {
  const sim::SimulatorConfig config = shipped_config(GetParam());
  const bool stepping = config.bench.mode == sim::BenchMode::kStepping;
  std::printf("config %s seed %llu\n", GetParam(), static_cast<unsigned long long>(config.seed));
  const EolLog log = simulate(config);
  const calib::SensorParams& truth = config.sensor_model.params;
  const double sigma = sigma_eff(config);
  const double amplitude = std::sqrt(truth.amplitude_x * truth.amplitude_y);

  for (CalibMethod method : {CalibMethod::kNllsq, CalibMethod::kDft, CalibMethod::kEllipse, CalibMethod::kMinMax}) {
    const std::string what = std::string(GetParam()) + " " + to_string(method);
    auto r = run(log, method);
    if (method == CalibMethod::kDft && !stepping) {
      ASSERT_FALSE(r);
      EXPECT_NE(r.error().message.find("stepping bench"), std::string::npos) << r.error();
      continue;
    }
    ASSERT_TRUE(r) << what << ": " << r.error();
    ASSERT_EQ(r->sets.size(), 1u);
    const CalibrationSetResult& set = r->sets[0];
    EXPECT_NEAR(set.temperature_c, 25.0, 0.01);
    EXPECT_GT(set.noise_sigma, 0.8 * sigma);
    EXPECT_LT(set.noise_sigma, 1.2 * sigma);
    if (needs_reference(method)) {
      EXPECT_GT(r->paired, log.samples.size() / 2);
      expect_params(set, truth, reference_tolerance(sigma, amplitude, set.samples), true, what);
      // The modelled harmonic is recovered too (same standard error as an amplitude).
      const Tolerance t = reference_tolerance(sigma, amplitude, set.samples);
      for (int h = 2; h <= 5; ++h) {
        const auto& want = truth.harmonics[static_cast<std::size_t>(h)];
        const auto& got = set.params.harmonics[static_cast<std::size_t>(h)];
        EXPECT_NEAR(got.x_cos, want.x_cos, t.amplitude) << what << " h" << h;
        EXPECT_NEAR(got.x_sin, want.x_sin, t.amplitude) << what << " h" << h;
        EXPECT_NEAR(got.y_cos, want.y_cos, t.amplitude) << what << " h" << h;
        EXPECT_NEAR(got.y_sin, want.y_sin, t.amplitude) << what << " h" << h;
      }
      // Residual = per-sample angle noise σ/A (the calibration error itself is far smaller), above the bound.
      ASSERT_TRUE(set.residual_rms_deg.has_value());
      const double noise_deg = sigma / amplitude * calib::kDegPerRad;
      EXPECT_GT(*set.residual_rms_deg, 0.8 * noise_deg);
      EXPECT_LT(*set.residual_rms_deg, 1.25 * noise_deg);
      EXPECT_LT(set.crb_rms_deg, 0.05 * *set.residual_rms_deg);
      EXPECT_TRUE(set.has_zero);
    } else {
      EXPECT_FALSE(set.has_zero);
      expect_params(set, truth, reference_free_tolerance(truth, sigma), false, what);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shipped, CalibrateBench,
                         ::testing::Values("simulate-eol-stepping.toml", "simulate-eol-continuous.toml"));

TEST(Calibrate, DftSaysWhichPositionsAreMissing) {
  sim::SimulatorConfig config = shipped_config("simulate-eol-stepping.toml");
  config.duration_s = 8.0;  // 24 of 36 positions
  const EolLog log = simulate(config);
  auto r = run(log, CalibMethod::kDft);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("missing"), std::string::npos) << r.error();
  EXPECT_NE(r.error().message.find("36 expected"), std::string::npos) << r.error();
  std::printf("message: %s\n", r.error().message.c_str());
  // nllsq still works on the partial turn (more than 180° covered).
  EXPECT_TRUE(run(log, CalibMethod::kNllsq));
}

TEST(Calibrate, ReferenceMethodsNeedAReference) {
  sim::SimulatorConfig config;
  config.duration_s = 5.0;
  config.motion.kind = sim::MotionKind::kConstantSpeed;
  const EolLog log = simulate(config);
  auto r = run(log, CalibMethod::kNllsq);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("REF_ANGLE"), std::string::npos);
  auto e = run(log, CalibMethod::kEllipse);
  ASSERT_TRUE(e) << e.error();
  EXPECT_FALSE(e->sets[0].residual_rms_deg.has_value());  // nothing to compare with
}

TEST(Calibrate, TemperaturePlateausGiveATable) {
  sim::SimulatorConfig config = shipped_config("simulate-eol-stepping.toml");
  config.seed = 7;
  config.temperature.kind = sim::TemperatureKind::kPlateaus;
  config.temperature.plateaus_c = {-20.0, 25.0, 85.0};
  config.temperature.plateau_hold_s = 13.0;
  config.temperature.plateau_transition_s = 1.0;
  config.duration_s = 41.0;
  config.drift.offset_x_per_c = 0.8;
  config.drift.offset_y_per_c = -0.5;
  config.drift.amplitude_x_rel_per_c = -0.0012;
  config.drift.phase_y_deg_per_c = 0.004;
  auto db = sim::load_simulator_dbc("");
  auto sim = sim::Simulator::create(config, std::move(db.value()));
  ASSERT_TRUE(sim);
  const EolLog log = simulate(config);
  const double sigma = sigma_eff(config);
  for (CalibMethod method : {CalibMethod::kNllsq, CalibMethod::kEllipse}) {
    auto r = run(log, method);
    ASSERT_TRUE(r) << r.error();
    ASSERT_EQ(r->sets.size(), 3u) << to_string(method);
    EXPECT_GT(r->excluded_temperature, 0u);  // the ramps between plateaus
    for (std::size_t i = 0; i < 3; ++i) {
      const CalibrationSetResult& set = r->sets[i];
      EXPECT_NEAR(set.temperature_c, config.temperature.plateaus_c[i], 0.05);
      const calib::SensorParams truth = sim->params_at(set.temperature_c);
      const double a = std::sqrt(truth.amplitude_x * truth.amplitude_y);
      const bool ref = needs_reference(method);
      expect_params(set, truth, ref ? reference_tolerance(sigma, a, set.samples) : reference_free_tolerance(truth, sigma),
                    ref, std::string("plateau ") + to_string(method) + " " + std::to_string(set.temperature_c));
    }
    // Explicit bins give the same three sets.
    CalibrateOptions o;
    o.method = method;
    o.temperature_edges = {0.0, 50.0};
    auto b = calibrate(log, o);
    ASSERT_TRUE(b) << b.error();
    EXPECT_EQ(b->sets.size(), 3u);
    // And the table lands in the store.
    auto store = merge_calibration(std::nullopt, r.value(), 1, "2026-01-01T00:00:00Z");
    ASSERT_TRUE(store);
    ASSERT_EQ(store->eol.size(), 3u);
    EXPECT_EQ(store->eol[0].method, to_string(method));
    const calib::CalibrationSet set = store->to_set();
    EXPECT_NEAR(set.eol_params_at(85.0).offset_x, r->sets[2].params.offset_x, 1e-9);
  }
}

TEST(Calibrate, MergeKeepsTheGatewayStateAndReplacesNearbySets) {
  calib::SensorCalibration existing;
  existing.sensor_id = "bench-7";
  existing.turn_count = 3;
  existing.angle_deg = 1100.5;
  existing.has_turn_state = true;
  existing.zero_offset_deg = 12.5;
  existing.online.valid = true;
  existing.online.d_offset_x = 4.0;
  calib::EolRecord old;
  old.temperature_c = 27.0;
  old.params.offset_x = 999.0;
  calib::EolRecord cold;
  cold.temperature_c = -30.0;
  existing.eol = {old, cold};

  CalibrateResult result;
  result.method = CalibMethod::kDft;
  CalibrationSetResult set;
  set.temperature_c = 25.0;
  set.params.offset_x = 1.0;
  set.samples = 36;
  set.residual_rms_deg = 0.02;
  result.sets.push_back(set);
  auto merged = merge_calibration(existing, result, 1, "2026-12-13T21:00:00Z");
  ASSERT_TRUE(merged);
  EXPECT_EQ(merged->sensor_id, "bench-7");
  EXPECT_EQ(merged->turn_count, 3);
  EXPECT_DOUBLE_EQ(merged->angle_deg, 1100.5);
  EXPECT_TRUE(merged->has_turn_state);
  EXPECT_DOUBLE_EQ(merged->zero_offset_deg, 12.5);
  EXPECT_TRUE(merged->online.valid);
  EXPECT_DOUBLE_EQ(merged->online.d_offset_x, 4.0);
  ASSERT_EQ(merged->eol.size(), 2u);  // 27 °C replaced by 25 °C, −30 °C kept
  EXPECT_DOUBLE_EQ(merged->eol[0].temperature_c, -30.0);
  EXPECT_DOUBLE_EQ(merged->eol[1].params.offset_x, 1.0);
  EXPECT_EQ(merged->eol[1].method, "dft");
  EXPECT_EQ(merged->eol[1].date, "2026-12-13T21:00:00Z");
}

// ----------------------------------------------------------------------------------- the CLI

using test::run_cli;
using test::TempDir;

TEST(CalibrateCli, JsonHasEveryFieldAndTheStoreIsWritten) {
  TempDir dir;
  const fs::path log = dir.path() / "stepping.log", store = dir.path() / "calib.json";
  const std::string config = (test::source_dir() / "sim/configs/simulate-eol-stepping.toml").string();
  ASSERT_EQ(run_cli("simulate --config " + config + " --output " + log.string()), 0);
  // A store with the gateway's state already in it: calibrate must keep it.
  calib::SensorCalibration existing;
  existing.turn_count = -2;
  existing.angle_deg = -700.0;  // turn −2's window
  existing.has_turn_state = true;
  existing.zero_offset_deg = 3.25;
  calib::EolRecord r;
  existing.eol.push_back(r);
  ASSERT_TRUE(calib::save_calibration(store, existing));

  for (const char* method : {"nllsq", "dft", "ellipse", "minmax"}) {
    SCOPED_TRACE(method);
    std::string out;
    ASSERT_EQ(run_cli(std::string("calibrate --method ") + method + " --log " + log.string() + " --calib " +
                          store.string() + " --json",
                      &out),
              0);
    ASSERT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;  // one line
    const auto j = nlohmann::json::parse(out);
    for (const char* key : {"method", "samples", "offset_x", "offset_y", "amplitude_x", "amplitude_y", "phase_shift_deg",
                            "zero_deg", "harmonics", "residual_rms_deg", "residual_peak_deg", "crb_rms_deg",
                            "temperature_c", "paired", "unpaired", "rejected", "temperature_table"}) {
      EXPECT_TRUE(j.contains(key)) << key;
    }
    EXPECT_EQ(j["method"], method);
    EXPECT_GT(j["samples"].get<int>(), 1000);
    EXPECT_EQ(j["temperature_table"].size(), 1u);
    const bool ref = std::string(method) == "nllsq" || std::string(method) == "dft";
    EXPECT_EQ(j["zero_deg"].is_null(), !ref);
    if (ref) {
      EXPECT_NEAR(j["zero_deg"].get<double>(), 2.1, 0.01);
      ASSERT_FALSE(j["harmonics"].empty());
      EXPECT_EQ(j["harmonics"][0]["order"], 3);
      EXPECT_TRUE(j["harmonics"][0].contains("amplitude"));
      EXPECT_TRUE(j["harmonics"][0].contains("phase"));
    }
    EXPECT_NEAR(j["phase_shift_deg"].get<double>(), 1.7, 0.05);
    EXPECT_LT(j["crb_rms_deg"].get<double>(), j["residual_rms_deg"].get<double>());
    auto loaded = calib::load_calibration(store);
    ASSERT_TRUE(loaded);
    ASSERT_EQ(loaded->calibration.eol.size(), 1u);  // the 25 °C set replaced
    EXPECT_EQ(loaded->calibration.eol[0].method, method);
    EXPECT_EQ(loaded->calibration.turn_count, -2);
    EXPECT_TRUE(loaded->calibration.has_turn_state);
    EXPECT_DOUBLE_EQ(loaded->calibration.zero_offset_deg, 3.25);
  }
  // The table for people, and the usage errors.
  std::string table;
  ASSERT_EQ(run_cli("calibrate --method nllsq --log " + log.string(), &table), 0);
  EXPECT_NE(table.find("paired"), std::string::npos);
  EXPECT_NE(table.find("CRB"), std::string::npos);
  EXPECT_EQ(run_cli("calibrate --method nllsq 2>/dev/null"), 2);
  EXPECT_EQ(run_cli("calibrate --method nllsq --log " + log.string() + " --iface vcan0 --duration 1 2>/dev/null"), 2);
  EXPECT_EQ(run_cli("calibrate --method nllsq --log " + (dir.path() / "missing.log").string() + " 2>/dev/null"), 3);
}

// The unit identity end to end: calibrate --unit-id records it; a gateway configured for another
// unit refuses the store (exit 1, naming file and key) unless --accept-foreign-store; calibrating
// another unit into the store is refused unless --replace.
TEST(CalibrateCli, TheUnitIdIsRecordedAndAForeignStoreRefused) {
  TempDir dir;
  const fs::path log = dir.path() / "stepping.log", store = dir.path() / "calib.json";
  const std::string eol_config = (test::source_dir() / "sim/configs/simulate-eol-stepping.toml").string();
  ASSERT_EQ(run_cli("simulate --config " + eol_config + " --output " + log.string()), 0);
  ASSERT_EQ(run_cli("calibrate --log " + log.string() + " --calib " + store.string() + " --unit-id SN-A17 > /dev/null"), 0);
  auto loaded = calib::load_calibration(store);
  ASSERT_TRUE(loaded);
  EXPECT_EQ(loaded->calibration.unit_id, "SN-A17");
  EXPECT_EQ(loaded->calibration.sensor_number, 1);
  EXPECT_EQ(run_cli("calibrate --log " + log.string() + " --calib " + store.string() + " --unit-id 'bad id' 2>/dev/null"), 2);

  const fs::path gateway = dir.path() / "gateway.toml";
  test::write_text(gateway, "[gateway]\ncalib = \"" + store.string() + "\"\n[[sensor]]\nunit_id = \"SN-B02\"\n");
  const std::string replay = "run --config " + gateway.string() + " --replay " + log.string() + " --output /dev/null";
  std::string err;
  EXPECT_EQ(run_cli(replay + " 2>&1", &err), 1);
  EXPECT_NE(err.find(store.string()), std::string::npos) << err;
  EXPECT_NE(err.find("unit_id"), std::string::npos) << err;
  EXPECT_EQ(run_cli(replay + " --accept-foreign-store > /dev/null 2>&1"), 0);

  // Unit B02's sets into A17's store: refused, then --replace starts it anew for B02.
  EXPECT_EQ(run_cli("calibrate --log " + log.string() + " --calib " + store.string() + " --config " + gateway.string() +
                    " > /dev/null 2>&1"),
            1);
  ASSERT_EQ(calib::load_calibration(store)->calibration.unit_id, "SN-A17") << "the refused run wrote nothing";
  ASSERT_EQ(run_cli("calibrate --log " + log.string() + " --calib " + store.string() + " --config " + gateway.string() +
                    " --replace > /dev/null"),
            0);
  EXPECT_EQ(calib::load_calibration(store)->calibration.unit_id, "SN-B02") << "from the config's unit_id";
  EXPECT_EQ(run_cli(replay + " > /dev/null 2>&1"), 0);
}

}  // namespace
// A store a gateway holds (its lock, here taken by this process) is not calibrated over: the
// gateway would overwrite the new calibration at its next save. Exit 3, naming the holder's pid.
TEST(CalibrateCli, RefusesAStoreAGatewayHolds) {
  TempDir dir;
  const fs::path log = dir.path() / "stepping.log", store = dir.path() / "calib.json";
  const std::string config = (test::source_dir() / "sim/configs/simulate-eol-stepping.toml").string();
  ASSERT_EQ(run_cli("simulate --config " + config + " --output " + log.string()), 0);
  const std::string calibrate = "calibrate --method dft --log " + log.string() + " --calib " + store.string();
  {
    auto lock = calib::StoreLock::acquire(store);
    ASSERT_TRUE(lock) << lock.error().message;
    std::string out;
    EXPECT_EQ(run_cli(calibrate + " 2>&1", &out), 3);
    EXPECT_NE(out.find("in use by process " + std::to_string(::getpid())), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(store)) << "nothing written";
  }
  EXPECT_EQ(run_cli(calibrate + " >/dev/null"), 0) << "free once the gateway is gone";
  EXPECT_TRUE(calib::load_calibration(store));
}

}  // namespace anglegw::eol
