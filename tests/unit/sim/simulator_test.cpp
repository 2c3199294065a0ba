// Tests of the sensor-ECU simulator (gateway/simulator.hpp) and `anglegw simulate`.

#include "anglegw/sim/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "anglegw/dbc/codec.hpp"
#include "anglegw/dbc/parser.hpp"
#include "anglegw/protocol/candump.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "test_files.hpp"

namespace anglegw::sim {
namespace {

namespace fs = std::filesystem;

constexpr std::uint64_t kSeed = 20261213;

dbc::Database shipped_db() {
  auto db = dbc::load_file(test::source_dir() / "dbc" / "anglegw.dbc");
  EXPECT_TRUE(db.has_value()) << (db ? "" : db.error().to_string());
  return std::move(db).value();
}

Simulator make(const SimulatorConfig& config) {
  auto sim = Simulator::create(config, shipped_db());
  EXPECT_TRUE(sim.has_value()) << (sim ? "" : sim.error().message);
  return std::move(sim).value();
}

std::vector<SimFrame> run_all(const SimulatorConfig& config) {
  Simulator sim = make(config);
  std::vector<SimFrame> frames;
  SimFrame f;
  while (sim.next(f)) frames.push_back(f);
  return frames;
}

std::vector<SimFrame> of_kind(const std::vector<SimFrame>& frames, SimFrameKind kind) {
  std::vector<SimFrame> out;
  for (const SimFrame& f : frames)
    if (f.kind == kind) out.push_back(f);
  return out;
}

SimulatorConfig quiet_config() {
  SimulatorConfig c;
  c.seed = kSeed;
  c.duration_s = 1.0;
  c.sensor_model.noise_sigma = 0.0;
  return c;
}

// Independent CRC-8H2F (poly 0x2F, init 0xFF, xorout 0xFF, MSB first), bit by bit.
std::uint8_t reference_crc8h2f(const std::vector<std::uint8_t>& bytes) {
  unsigned crc = 0xFF;
  for (std::uint8_t b : bytes) {
    for (int i = 7; i >= 0; --i) {
      const unsigned in = (b >> i) & 1u;
      const unsigned top = (crc >> 7) & 1u;
      crc = (crc << 1) & 0xFFu;
      if ((in ^ top) != 0) crc ^= 0x2Fu;
    }
  }
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

std::uint8_t data_id_of(const dbc::Database& db, const std::string& message) {
  const dbc::Message* m = db.find_message(message);
  EXPECT_NE(m, nullptr) << message;
  const dbc::AttributeValue* v = db.attribute(*m, "DataID");
  EXPECT_NE(v, nullptr) << message;
  return static_cast<std::uint8_t>(dbc::attribute_as_int(*v).value_or(-1));
}

bool e2e_ok(const protocol::Frame& frame, std::uint8_t data_id) {
  std::vector<std::uint8_t> bytes(frame.data.begin() + 1, frame.data.begin() + frame.length);  // CRC in byte 0
  bytes.push_back(data_id);
  return frame.data[0] == reference_crc8h2f(bytes);
}

using test::TempDir;

int run_simulate(const std::string& args) { return test::run_cli("simulate " + args); }

std::vector<std::vector<std::string>> read_csv(const fs::path& path, std::vector<std::string>& header) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream s(l);
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (!l.empty() && l.back() == ',') cells.emplace_back();
    return cells;
  };
  if (std::getline(in, line)) header = split(line);
  while (std::getline(in, line)) rows.push_back(split(line));
  return rows;
}

// ---------------------------------------------------------------------------------------------

TEST(SimulatorTest, DefaultsAreOneKilohertzSensorOne) {
  SimulatorConfig c;
  c.duration_s = 0.1;
  Simulator sim = make(c);
  EXPECT_EQ(sim.period_ns(), 1'000'000);
  EXPECT_EQ(sim.sensor_message(), "SENSOR_RAW");
  std::vector<SimFrame> frames = run_all(c);
  ASSERT_EQ(frames.size(), 100u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].frame.id, 0xA0u);
    EXPECT_EQ(frames[i].frame.length, 8u);
    EXPECT_EQ(frames[i].time_ns, static_cast<std::int64_t>(i) * 1'000'000);
    EXPECT_EQ(frames[i].frame.timestamp_ns, c.epoch_ns + frames[i].time_ns);
  }
}

TEST(SimulatorTest, NonIntegerPeriodsDoNotDrift) {
  SimulatorConfig c = quiet_config();
  c.rate_hz = 300.0;  // 3333.33 us
  c.duration_s = 100.0;
  std::vector<SimFrame> frames = run_all(c);
  ASSERT_EQ(frames.size(), 30000u);
  for (const SimFrame& f : frames) EXPECT_EQ(f.time_ns % 1000, 0);  // whole microseconds
  EXPECT_EQ(frames.back().time_ns, 99'996'667'000);                 // round(29999 / 300 s) in us
}

TEST(SimulatorTest, SameSeedSameFramesOtherSeedOtherNoise) {
  SimulatorConfig c;
  c.seed = kSeed;
  c.duration_s = 0.5;
  c.motion.kind = MotionKind::kRandom;
  const auto a = run_all(c);
  const auto b = run_all(c);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].frame.data, b[i].frame.data) << "frame " << i << " seed " << kSeed;
    ASSERT_EQ(a[i].angle_deg, b[i].angle_deg);
  }
  c.seed = kSeed + 1;
  const auto d = run_all(c);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differ += a[i].frame.data != d[i].frame.data ? 1 : 0;
  EXPECT_GT(differ, a.size() / 2);
}

TEST(SimulatorTest, NoiseFreeSignalsFollowTheForwardModel) {
  SimulatorConfig c = quiet_config();
  c.motion.speed_deg_s = 123.0;
  c.sensor_model.params.harmonics[3] = {40.0, -25.0, 10.0, 30.0};
  c.sensor_model.params.harmonics[5] = {-5.0, 7.0, 3.0, -2.0};
  Simulator sim = make(c);
  SimFrame f;
  int n = 0;
  while (sim.next(f)) {
    const calib::XY xy = calib::simulate_xy(sim.params_at(25.0), f.angle_deg * calib::kRadPerDeg);
    ASSERT_EQ(f.x_raw, static_cast<std::int16_t>(std::lround(xy.x))) << f.time_ns;
    ASSERT_EQ(f.y_raw, static_cast<std::int16_t>(std::lround(xy.y))) << f.time_ns;
    ++n;
  }
  EXPECT_EQ(n, 1000);
}

TEST(SimulatorTest, NoiseHasTheConfiguredSigma) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kStandstill;
  c.sensor_model.noise_sigma = 5.0;
  c.duration_s = 10.0;
  Simulator sim = make(c);
  const calib::XY ideal = calib::simulate_xy(sim.params_at(25.0), 0.0);
  SimFrame f;
  double sx = 0, sxx = 0;
  int n = 0;
  while (sim.next(f)) {
    const double e = f.x_raw - ideal.x;
    sx += e;
    sxx += e * e;
    ++n;
  }
  const double mean = sx / n;
  const double sigma = std::sqrt(sxx / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.2) << "seed " << kSeed;
  EXPECT_NEAR(sigma, std::sqrt(25.0 + 1.0 / 12.0), 0.2) << "seed " << kSeed;  // noise + quantisation
}

TEST(SimulatorTest, AdcBitsAndSaturationClip) {
  SimulatorConfig c = quiet_config();
  c.sensor_model.adc_bits = 12;
  c.sensor_model.params.amplitude_x = 3000.0;  // beyond the 12-bit range of +-2048
  c.sensor_model.params.amplitude_y = 1500.0;
  c.sensor_model.saturation = 1400.0;
  c.motion.speed_deg_s = 720.0;  // two turns
  std::int16_t xmin = 0, xmax = 0, ymin = 0, ymax = 0;
  for (const SimFrame& f : run_all(c)) {
    xmin = std::min(xmin, f.x_raw);
    xmax = std::max(xmax, f.x_raw);
    ymin = std::min(ymin, f.y_raw);
    ymax = std::max(ymax, f.y_raw);
  }
  EXPECT_EQ(xmax, 1400);  // saturation below the ADC limit wins
  EXPECT_EQ(xmin, -1400);
  EXPECT_EQ(ymax, 1400);
  c.sensor_model.saturation = 0.0;
  xmin = xmax = 0;
  for (const SimFrame& f : run_all(c)) {
    xmin = std::min(xmin, f.x_raw);
    xmax = std::max(xmax, f.x_raw);
  }
  EXPECT_EQ(xmax, 2047);
  EXPECT_EQ(xmin, -2048);
}

TEST(SimulatorTest, MotionStandstillAndConstantSpeed) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kStandstill;
  c.motion.start_deg = 42.0;
  for (const SimFrame& f : run_all(c)) ASSERT_EQ(f.angle_deg, 42.0);
  c.motion.kind = MotionKind::kConstantSpeed;
  c.motion.speed_deg_s = -250.0;
  for (const SimFrame& f : run_all(c)) ASSERT_NEAR(f.angle_deg, 42.0 - 250.0 * static_cast<double>(f.time_ns) / 1e9, 1e-9);
}

TEST(SimulatorTest, MotionSineSweepGoesLockToLock) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kSineSweep;
  c.motion.sweep_turns = 1.5;
  c.motion.sweep_period_s = 2.0;
  c.duration_s = 2.0;
  double lo = 1e9, hi = -1e9;
  for (const SimFrame& f : run_all(c)) {
    lo = std::min(lo, f.angle_deg);
    hi = std::max(hi, f.angle_deg);
  }
  EXPECT_NEAR(hi, 540.0, 1e-6);
  EXPECT_NEAR(lo, -540.0, 1e-6);
}

TEST(SimulatorTest, MotionStepsClimbAndReturn) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kSteps;
  c.motion.step_deg = 10.0;
  c.motion.step_dwell_s = 0.1;
  c.motion.step_transition_s = 0.0;
  c.motion.step_count = 3;
  c.duration_s = 0.6;
  std::map<int, double> level;  // 100 ms windows
  for (const SimFrame& f : run_all(c)) {
    const int w = static_cast<int>(f.time_ns / 100'000'000);
    if (level.count(w) == 0) level[w] = f.angle_deg;
    ASSERT_EQ(f.angle_deg, level[w]) << "constant within a step";
  }
  const std::vector<double> expected{0, 10, 20, 30, 20, 10};
  for (int w = 0; w < 6; ++w) EXPECT_EQ(level[w], expected[static_cast<std::size_t>(w)]) << "window " << w;
}

TEST(SimulatorTest, MotionRandomStaysInRangeAndIsSmooth) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kRandom;
  c.motion.random_range_deg = 400.0;
  c.motion.random_rate_max_deg_s = 300.0;
  c.duration_s = 30.0;
  const auto frames = run_all(c);
  double lo = 0, hi = 0, max_rate = 0;
  int holds = 0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    lo = std::min(lo, frames[i].angle_deg);
    hi = std::max(hi, frames[i].angle_deg);
    const double rate = std::fabs(frames[i].angle_deg - frames[i - 1].angle_deg) / 1e-3;
    max_rate = std::max(max_rate, rate);
    holds += rate == 0.0 ? 1 : 0;
  }
  EXPECT_GE(lo, -400.0);
  EXPECT_LE(hi, 400.0);
  EXPECT_GT(hi - lo, 200.0) << "seed " << kSeed << ": manoeuvres should cover the range";
  EXPECT_LE(max_rate, 300.0 * calib::kPi / 2.0 + 1.0);  // half-cosine peak of the mean rate
  EXPECT_GT(holds, 100) << "there are holds between manoeuvres";
}

TEST(SimulatorTest, TemperatureRampAndPlateausWithDrift) {
  SimulatorConfig c = quiet_config();
  c.motion.kind = MotionKind::kStandstill;
  c.temperature.kind = TemperatureKind::kRamp;
  c.temperature.ramp_from_c = -40.0;
  c.temperature.ramp_to_c = 120.0;
  c.temperature.ramp_start_s = 0.5;
  c.temperature.ramp_duration_s = 1.0;
  c.drift.offset_x_per_c = 2.0;
  c.drift.amplitude_x_rel_per_c = -0.001;
  c.duration_s = 2.0;
  Simulator sim = make(c);
  EXPECT_EQ(sim.temperature_at(0), -40.0);
  EXPECT_EQ(sim.temperature_at(1'000'000'000), 40.0);
  EXPECT_EQ(sim.temperature_at(1'900'000'000), 120.0);
  const calib::SensorParams hot = sim.params_at(125.0);
  EXPECT_DOUBLE_EQ(hot.offset_x, 150.0 + 200.0);
  EXPECT_DOUBLE_EQ(hot.amplitude_x, 10000.0 * 0.9);
  SimFrame f;
  while (sim.next(f)) {
    const double t = sim.temperature_at(f.time_ns);
    ASSERT_NEAR(f.temperature_c, t, 0.005 + 1e-9);
    const calib::XY xy = calib::simulate_xy(sim.params_at(t), 0.0);
    ASSERT_EQ(f.x_raw, static_cast<std::int16_t>(std::lround(xy.x)));
  }
  c.temperature.kind = TemperatureKind::kPlateaus;
  c.temperature.plateaus_c = {-20.0, 25.0, 85.0};
  c.temperature.plateau_hold_s = 1.0;
  c.temperature.plateau_transition_s = 0.5;
  Simulator p = make(c);
  EXPECT_EQ(p.temperature_at(500'000'000), -20.0);
  EXPECT_EQ(p.temperature_at(1'250'000'000), 2.5);
  EXPECT_EQ(p.temperature_at(2'000'000'000), 25.0);
  EXPECT_EQ(p.temperature_at(3'200'000'000), 85.0);
  EXPECT_EQ(p.temperature_at(100'000'000'000), 85.0);
}

TEST(SimulatorTest, SteppingBenchRestsAtEquallySpacedPositions) {
  SimulatorConfig c = quiet_config();
  c.rate_hz = 500.0;
  c.bench.mode = BenchMode::kStepping;
  c.bench.positions = 8;
  c.bench.dwell_s = 0.105;
  c.bench.move_s = 0.05;
  c.bench.start_deg = 10.0;
  c.duration_s = 8 * 0.155 + 0.1;  // one full turn and back at the first position
  const auto frames = run_all(c);
  const auto refs = of_kind(frames, SimFrameKind::kReference);
  const auto sensors = of_kind(frames, SimFrameKind::kSensor);
  EXPECT_EQ(sensors.size(), static_cast<std::size_t>(c.duration_s * 500.0 + 0.5));
  // Timestamps never go back.
  for (std::size_t i = 1; i < frames.size(); ++i) ASSERT_LE(frames[i - 1].time_ns, frames[i].time_ns);
  // Cyclic every 10 ms, plus one frame at each change of REF_IN_POSITION off the 10 ms grid.
  std::size_t cyclic = 0, events = 0;
  std::set<long> rest_angles;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const SimFrame& r = refs[i];
    if (r.time_ns % 10'000'000 == 0)
      ++cyclic;
    else
      ++events;
    double wrapped = std::fmod(r.angle_deg, 360.0);
    EXPECT_NEAR(r.ref_angle_deg, wrapped, 0.6e-5);
    if (r.in_position) {
      rest_angles.insert(std::lround(r.ref_angle_deg * 1000.0));
      const double k = (r.angle_deg - 10.0) / 45.0;
      EXPECT_NEAR(k, std::round(k), 1e-12) << "at rest on a position";
    }
    if (i > 0 && r.time_ns % 10'000'000 != 0) {
      EXPECT_NE(r.in_position, refs[i - 1].in_position) << r.time_ns;
    }
  }
  EXPECT_EQ(cyclic, static_cast<std::size_t>(std::ceil(c.duration_s / 0.01)));
  EXPECT_EQ(events, 8u);  // arrivals and departures off the 10 ms grid: 0.105, 0.155, 0.415, 0.465, ...
  EXPECT_EQ(rest_angles.size(), 8u);
  // The first REF_ANGLE after each arrival says in position at once.
  for (int k = 1; k < 8; ++k) {
    const std::int64_t arrival = k * 155'000'000;
    auto it = std::find_if(refs.begin(), refs.end(), [&](const SimFrame& r) { return r.time_ns >= arrival; });
    ASSERT_NE(it, refs.end());
    EXPECT_EQ(it->time_ns, arrival);
    EXPECT_TRUE(it->in_position);
  }
  // While in position, the sensor's true angle does not move.
  for (const SimFrame& s : sensors) {
    const std::int64_t u = s.time_ns % 155'000'000;
    if (u < 105'000'000) {
      const double k = (s.angle_deg - 10.0) / 45.0;
      ASSERT_NEAR(k, std::round(k), 1e-12) << s.time_ns;
    }
  }
}

// A real reference encoder sends REF_ANGLE cyclically and once on reaching each position, but no
// frame when the table starts moving (the case the EOL pairing must handle): [bench]
// ref_departure_frame = false, or `simulate --ref-departure-frame off`.
TEST(SimulatorTest, SteppingBenchWithoutDepartureFrame) {
  auto parsed = parse_simulator_config("[bench]\nmode = \"stepping\"\nref_departure_frame = false\n", quiet_config());
  ASSERT_TRUE(parsed) << parsed.error();
  SimulatorConfig c = parsed.value();
  c.rate_hz = 500.0;
  c.bench.positions = 8;
  c.bench.dwell_s = 0.105;
  c.bench.move_s = 0.05;
  c.duration_s = 8 * 0.155 + 0.1;
  const auto refs = of_kind(run_all(c), SimFrameKind::kReference);
  std::size_t arrivals = 0;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const SimFrame& r = refs[i];
    if (r.time_ns % 10'000'000 == 0) continue;  // cyclic
    EXPECT_TRUE(r.in_position) << "an extra frame off the 10 ms grid at " << r.time_ns << " ns is not an arrival";
    ++arrivals;
  }
  EXPECT_EQ(arrivals, 4u);  // the arrivals off the grid (0.155, 0.465, 0.775, 1.085 s)
  // The table leaves while the last frame still says in position: the next cyclic frame says it moves.
  for (int k = 0; k < 7; ++k) {
    const std::int64_t departure = 105'000'000 + k * 155'000'000;
    auto it = std::find_if(refs.begin(), refs.end(), [&](const SimFrame& r) { return r.time_ns >= departure; });
    ASSERT_NE(it, refs.end());
    EXPECT_EQ(it->time_ns % 10'000'000, 0) << departure;
  }
  // The CLI flag: fewer REF_ANGLE frames than with the departure frame.
  TempDir dir;
  std::string on, off;
  const std::string args = "simulate --bench stepping --positions 36 --dwell 0.105 --move 0.05 --duration 3 --json --output " +
                           (dir.path() / "x.log").string();
  ASSERT_EQ(test::run_cli(args, &on), 0);
  ASSERT_EQ(test::run_cli(args + " --ref-departure-frame off", &off), 0);
  const auto frames_of = [](const std::string& json) { return nlohmann::json::parse(json)["reference_frames"].get<int>(); };
  EXPECT_LT(frames_of(off), frames_of(on));
  EXPECT_EQ(test::run_cli(args + " --ref-departure-frame maybe 2> /dev/null"), 2);
}

TEST(SimulatorTest, ContinuousBenchNeverInPosition) {
  SimulatorConfig c = quiet_config();
  c.bench.mode = BenchMode::kContinuous;
  c.bench.speed_deg_s = 90.0;
  c.duration_s = 5.0;
  const auto refs = of_kind(run_all(c), SimFrameKind::kReference);
  ASSERT_EQ(refs.size(), 500u);
  for (const SimFrame& r : refs) {
    EXPECT_FALSE(r.in_position);
    EXPECT_EQ(r.time_ns % 10'000'000, 0);
    EXPECT_NEAR(r.angle_deg, 90.0 * static_cast<double>(r.time_ns) / 1e9, 1e-9);
    double wrapped = std::fmod(r.angle_deg, 360.0);
    if (wrapped >= 359.999995) wrapped = 0.0;
    EXPECT_NEAR(r.ref_angle_deg, wrapped, 0.6e-5);
  }
  EXPECT_GT(refs.back().angle_deg, 440.0);  // unwrapped truth beyond one turn
}

TEST(SimulatorTest, EveryFrameIsSealedWithCrc8H2fAndDataIdAndCountsUp) {
  const dbc::Database db = shipped_db();
  for (int sensor : {1, 2}) {
    SimulatorConfig c;
    c.seed = kSeed;
    c.duration_s = 0.5;
    c.sensor = sensor;
    c.bench.mode = BenchMode::kStepping;
    c.bench.dwell_s = 0.033;
    const std::string suffix = sensor == 2 ? "_2" : "";
    const std::uint8_t sensor_id = data_id_of(db, "SENSOR_RAW" + suffix);
    const std::uint8_t ref_id = data_id_of(db, "REF_ANGLE" + suffix);
    EXPECT_EQ(sensor_id, sensor == 2 ? 17 : 16);
    std::map<std::uint32_t, int> last;
    std::size_t n = 0;
    for (const SimFrame& f : run_all(c)) {
      const bool is_ref = f.kind == SimFrameKind::kReference;
      EXPECT_EQ(f.frame.id, (is_ref ? 0xC0u : 0xA0u) + static_cast<std::uint32_t>(sensor - 1));
      EXPECT_EQ(f.frame.length, is_ref ? 6u : 8u);
      ASSERT_TRUE(e2e_ok(f.frame, is_ref ? ref_id : sensor_id)) << "sensor " << sensor << " frame " << n;
      const int counter = f.frame.data[1] & 0x0F;
      EXPECT_EQ(counter, f.counter);
      if (last.count(f.frame.id) != 0) {
        EXPECT_EQ(counter, (last[f.frame.id] + 1) % 16);
      }
      last[f.frame.id] = counter;
      ++n;
    }
    EXPECT_GT(n, 500u);
  }
}

TEST(SimulatorTest, CrcReferenceCheckValue) {
  const std::string check = "123456789";
  EXPECT_EQ(reference_crc8h2f(std::vector<std::uint8_t>(check.begin(), check.end())), 0xDF);
}

// Each fault shows up in the stream as the simulator counted it; a receiver's E2E check agrees.
TEST(SimulatorTest, FaultsAppearAsCounted) {
  SimulatorConfig c;
  c.seed = kSeed;
  c.duration_s = 3.0;
  c.faults = {
      {FaultKind::kBadCrc, 0.1, 2, 0.0, 1},       {FaultKind::kCounterGap, 0.3, 2, 0.0, 1},
      {FaultKind::kRepeated, 0.5, 1, 0.2, 3},     {FaultKind::kDropped, 1.5, 1, 0.1, 4},
      {FaultKind::kStuck, 2.0, 20, 0.0, 1},       {FaultKind::kSaturated, 2.2, 5, 0.0, 1},
      {FaultKind::kMagnetLoss, 2.4, 7, 0.0, 1},   {FaultKind::kCounterGap, 2.8, 9, 0.0, 1},
  };
  Simulator sim = make(c);
  protocol::E2eChecker checker(sim.sensor_e2e().config);
  std::map<std::string, std::uint64_t> seen;
  std::vector<SimFrame> frames;
  SimFrame f;
  while (sim.next(f)) {
    frames.push_back(f);
    checker.check(f.frame);
    if (f.faulty) ++seen[std::string(to_string(f.fault))];
  }
  const FaultCounts& n = sim.fault_counts();
  EXPECT_EQ(n[FaultKind::kBadCrc], 2u);
  EXPECT_EQ(n[FaultKind::kCounterGap], 2u);
  EXPECT_EQ(n.counter_values_skipped, 11u);
  EXPECT_EQ(n[FaultKind::kRepeated], 3u);
  EXPECT_EQ(n[FaultKind::kDropped], 4u);
  EXPECT_EQ(n[FaultKind::kStuck], 20u);
  EXPECT_EQ(n[FaultKind::kSaturated], 5u);
  EXPECT_EQ(n[FaultKind::kMagnetLoss], 7u);
  EXPECT_EQ(sim.summary().sensor_frames, 3000u - 4u + 3u);
  EXPECT_EQ(frames.size(), 3000u - 4u + 3u);

  // Faulty frames, as marked, one kind each here.
  EXPECT_EQ(seen["bad_crc"], 2u);
  EXPECT_EQ(seen["counter_gap"], 2u);
  EXPECT_EQ(seen["repeated"], 3u);
  EXPECT_EQ(seen["stuck"], 20u);
  EXPECT_EQ(seen["saturated"], 5u);
  EXPECT_EQ(seen["magnet_loss"], 7u);

  // A receiver's view (protocol::E2eChecker, max_delta 3).
  const protocol::E2eCounters& e = checker.counters();
  EXPECT_EQ(e.crc_error, 2u);
  EXPECT_EQ(e.repeated, 3u);
  EXPECT_EQ(e.lost_frames, 2u + 4u + 2u);  // after the 2 bad-CRC frames, 4 dropped, the gap of 2
  EXPECT_EQ(e.resync, 1u);            // the gap of 9 exceeds max_delta

  for (std::size_t i = 0; i < frames.size(); ++i) {
    const SimFrame& s = frames[i];
    if (!s.faulty) {
      EXPECT_EQ(s.status, kStatusOk);
      continue;
    }
    switch (s.fault) {
      case FaultKind::kRepeated:
        ASSERT_GT(i, 0u);
        EXPECT_EQ(s.frame.data, frames[i - 1].frame.data);
        EXPECT_GT(s.time_ns, frames[i - 1].time_ns);
        EXPECT_LT(s.time_ns, frames[i + 1].time_ns);
        break;
      case FaultKind::kStuck:
        EXPECT_EQ(s.x_raw, frames[i - 1].x_raw);
        EXPECT_EQ(s.y_raw, frames[i - 1].y_raw);
        EXPECT_EQ(s.status, kStatusOk);
        break;
      case FaultKind::kSaturated:
        EXPECT_EQ(s.x_raw, 32767);
        EXPECT_EQ(s.y_raw, 32767);
        EXPECT_EQ(s.status, kStatusAdcSaturated);
        break;
      case FaultKind::kMagnetLoss: {
        const double r = std::hypot((s.x_raw - 150.0) / 10000.0, (s.y_raw + 90.0) / 9800.0);
        EXPECT_LT(r, 0.1);
        EXPECT_EQ(s.status, kStatusMagnetLoss);
        break;
      }
      default: break;
    }
  }
  // Dropped frames leave holes of one period in the timestamps.
  std::size_t holes = 0;
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].time_ns - frames[i - 1].time_ns == 2'000'000) ++holes;
  EXPECT_EQ(holes, 4u);
}

TEST(SimulatorTest, FaultSpecSyntax) {
  auto a = parse_fault_spec("dropped@2.5:3");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->kind, FaultKind::kDropped);
  EXPECT_EQ(a->at_s, 2.5);
  EXPECT_EQ(a->count, 3u);
  EXPECT_EQ(a->every_s, 0.0);
  auto b = parse_fault_spec("repeated@1/0.5*4");
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->every_s, 0.5);
  EXPECT_EQ(b->occurrences, 4u);
  EXPECT_EQ(b->count, 1u);
  auto u = parse_fault_spec("magnet_loss@0/2");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->occurrences, 0u);  // until the end
  EXPECT_FALSE(parse_fault_spec("nonsense@1").has_value());
  EXPECT_FALSE(parse_fault_spec("bad_crc").has_value());
  EXPECT_FALSE(parse_fault_spec("bad_crc@x").has_value());
  EXPECT_FALSE(parse_fault_spec("bad_crc@1:0").has_value());
  for (std::size_t i = 0; i < kFaultKindCount; ++i) {
    const auto kind = static_cast<FaultKind>(i);
    EXPECT_EQ(parse_fault_kind(to_string(kind)), kind);
  }
}

TEST(SimulatorTest, RejectsInvalidConfigs) {
  SimulatorConfig c;
  c.rate_hz = 0.0;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c = {};
  c.sensor = 3;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c = {};
  c.sensor_model.params.harmonics[7].x_cos = 1.0;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c = {};
  c.sensor_model.params.amplitude_x = 0.0;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c = {};
  c.faults.push_back({FaultKind::kCounterGap, 1.0, 16, 0.0, 1});
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c = {};
  c.epoch_ns = -1;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c.epoch_ns = kMaxEpochNs + 1000;
  EXPECT_FALSE(Simulator::create(c, shipped_db()).has_value());
  c.epoch_ns = kMaxEpochNs;
  EXPECT_TRUE(Simulator::create(c, shipped_db()).has_value());
  // Found by gateway_config_fuzz: an epoch_s beyond int64 nanoseconds overflowed on conversion.
  for (const char* epoch : {"17170000000000000", "-1", "nan", "inf", "4000000001"}) {
    const auto parsed = parse_simulator_config(std::string("[simulator]\nepoch_s = ") + epoch + "\n");
    ASSERT_FALSE(parsed.has_value()) << epoch;
    EXPECT_NE(parsed.error().message.find("epoch_s"), std::string::npos) << parsed.error();
  }
  EXPECT_TRUE(parse_simulator_config("[simulator]\nepoch_s = 4000000000\n").has_value());
  // Found by gateway_config_fuzz: a dwell of 1e104 s overflowed the nanosecond conversion. Times
  // beyond any run now act as "never" within it.
  auto long_dwell = parse_simulator_config("[simulator]\nduration_s = 1\n[bench]\nmode = \"stepping\"\ndwell_s = 1e104\n");
  ASSERT_TRUE(long_dwell.has_value()) << long_dwell.error();
  auto bench = Simulator::create(long_dwell.value(), shipped_db());
  ASSERT_TRUE(bench.has_value()) << bench.error();
  SimFrame frame;
  int frames = 0;
  while (bench->next(frame)) ++frames;
  EXPECT_GT(frames, 1000);  // one second of sensor frames at 1 kHz, plus the bench's references
  c = {};
  auto db = dbc::parse_string("VERSION \"\"\nBU_: A\nBO_ 1 OTHER: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n");
  ASSERT_TRUE(db.has_value());
  auto sim = Simulator::create(c, std::move(db).value());
  ASSERT_FALSE(sim.has_value());
  EXPECT_NE(sim.error().message.find("SENSOR_RAW"), std::string::npos);
}

TEST(SimulatorTest, TomlConfigOverridesDefaults) {
  const char* text = R"(
[simulator]
seed = 7
rate_hz = 200
duration_s = 2
sensor = 2
epoch_s = 1600000000.5

[sensor]
offset_x = 10
amplitude_y = 5000.5
phase_y_deg = -2
noise_sigma = 0
adc_bits = 14

[[harmonic]]
order = 3
x_cos = 12.5

[temperature]
profile = "plateaus"
plateaus_c = [0, 50]

[drift]
offset_y_per_c = 0.25

[motion]
profile = "sine"
sweep_turns = 2

[bench]
mode = "continuous"
speed_deg_s = 45

[[fault]]
kind = "bad_crc"
at_s = 0.5
count = 3

[[fault]]
kind = "repeated"
at_s = 1
every_s = 0.25
)";
  auto c = parse_simulator_config(text);
  ASSERT_TRUE(c.has_value()) << c.error();
  EXPECT_EQ(c->seed, 7u);
  EXPECT_EQ(c->rate_hz, 200.0);
  EXPECT_EQ(c->sensor, 2);
  EXPECT_EQ(c->epoch_ns, 1'600'000'000'500'000'000);
  EXPECT_EQ(c->sensor_model.params.offset_x, 10.0);
  EXPECT_EQ(c->sensor_model.params.offset_y, -90.0);  // default kept
  EXPECT_EQ(c->sensor_model.params.amplitude_y, 5000.5);
  EXPECT_EQ(c->sensor_model.params.phase_y_deg, -2.0);
  EXPECT_EQ(c->sensor_model.adc_bits, 14);
  EXPECT_EQ(c->sensor_model.params.harmonics[3].x_cos, 12.5);
  EXPECT_EQ(c->temperature.kind, TemperatureKind::kPlateaus);
  EXPECT_EQ(c->temperature.plateaus_c, (std::vector<double>{0.0, 50.0}));
  EXPECT_EQ(c->drift.offset_y_per_c, 0.25);
  EXPECT_EQ(c->motion.kind, MotionKind::kSineSweep);
  EXPECT_EQ(c->motion.sweep_turns, 2.0);
  EXPECT_EQ(c->bench.mode, BenchMode::kContinuous);
  ASSERT_EQ(c->faults.size(), 2u);
  EXPECT_EQ(c->faults[0].count, 3u);
  EXPECT_EQ(c->faults[1].kind, FaultKind::kRepeated);
  EXPECT_EQ(c->faults[1].occurrences, 0u);

  EXPECT_FALSE(parse_simulator_config("[sensor]\nofset_x = 1\n").has_value());
  EXPECT_FALSE(parse_simulator_config("[motion]\nprofile = \"wobble\"\n").has_value());
  EXPECT_FALSE(parse_simulator_config("[simulator]\nrate_hz = \"fast\"\n").has_value());
  EXPECT_FALSE(parse_simulator_config("[[harmonic]]\norder = 6\n").has_value());
  EXPECT_FALSE(parse_simulator_config("[simulator\n").has_value());
}

// The simulator's model file is read by the gateway's TOML reader: integer keys take integers
// that fit (toml++ would cast a float, UB beyond int64), and errors name file:line:col.
TEST(SimulatorTest, ConfigIntegersMustBeIntegersThatFit) {
  const auto simulated = parse_simulator_config("[bench]\npositions = 3.1e66\n", {}, "sim.toml");
  ASSERT_FALSE(simulated);
  EXPECT_EQ(simulated.error().message, "sim.toml:2:13: 'positions' must be an integer");
}

TEST(SimulatorTest, ShippedExampleConfigsLoadAndRun) {
  std::size_t n = 0;
  for (const auto& entry : fs::directory_iterator(test::source_dir() / "sim" / "configs")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("simulate-", 0) != 0 || entry.path().extension() != ".toml") continue;
    auto c = load_simulator_config(entry.path());
    ASSERT_TRUE(c.has_value()) << c.error();
    c->duration_s = std::min(c->duration_s, 0.2);
    auto sim = Simulator::create(*c, shipped_db());
    ASSERT_TRUE(sim.has_value()) << name << ": " << sim.error();
    SimFrame f;
    std::size_t frames = 0;
    while (sim->next(f)) ++frames;
    EXPECT_GT(frames, 0u) << name;
    ++n;
  }
  EXPECT_GE(n, 3u);
}

TEST(SimulatorTest, TruthRowFormat) {
  SimFrame f;
  f.frame.timestamp_ns = 1'700'000'000'123'456'000;
  f.angle_deg = -725.1234567;
  f.x_raw = -123;
  f.y_raw = 32767;
  f.temperature_c = 85.25;
  f.counter = 15;
  f.status = 3;
  f.faulty = true;
  f.fault = FaultKind::kMagnetLoss;
  std::array<char, 160> row{};
  const std::size_t n = format_truth_row(f, row);
  EXPECT_EQ(std::string(row.data(), n), "1700000000.123456,-725.123457,-123,32767,85.25,15,3,magnet_loss\n");
  EXPECT_EQ(format_truth_row(f, std::span<char>(row.data(), 10)), 0u);
  EXPECT_EQ(truth_csv_header(), "timestamp_s,angle_deg,x_raw,y_raw,temperature_c,counter,status,fault\n");
}

// --- the CLI ---------------------------------------------------------------------------------

TEST(SimulateCliTest, LogIsDeterministicForASeed) {
  TempDir dir;
  const std::string common = " --duration 0.5 --motion random --fault dropped@0.1:2 --fault bad_crc@0.2";
  ASSERT_EQ(run_simulate("--seed 5 --output " + (dir.path() / "a.log").string() + common + " > /dev/null"), 0);
  ASSERT_EQ(run_simulate("--seed 5 --output " + (dir.path() / "b.log").string() + common + " > /dev/null"), 0);
  ASSERT_EQ(run_simulate("--seed 6 --output " + (dir.path() / "c.log").string() + common + " > /dev/null"), 0);
  const std::string a = test::read_text(dir.path() / "a.log");
  EXPECT_GT(a.size(), 10000u);
  EXPECT_EQ(a, test::read_text(dir.path() / "b.log"));
  EXPECT_NE(a, test::read_text(dir.path() / "c.log"));
  EXPECT_EQ(a.rfind("(1700000000.000000) vcan0 0A0#", 0), 0u) << a.substr(0, 60);
}

// The truth CSV equals what the frames of the log decode to under dbc/anglegw.dbc.
TEST(SimulateCliTest, TruthMatchesDecodedLog) {
  TempDir dir;
  const fs::path log = dir.path() / "sim.log";
  const fs::path truth = dir.path() / "truth.csv";
  const fs::path summary = dir.path() / "summary.json";
  ASSERT_EQ(run_simulate("--seed 11 --duration 2 --rate 500 --motion sine --sweep-turns 1 --sweep-period 1.5"
                    " --epoch 1234.5 --log-iface can7 --bench continuous --fault stuck@0.5:10"
                    " --fault repeated@1 --json --output " + log.string() + " --truth " + truth.string() + " > " +
                    summary.string()),
            0);
  const dbc::Database db = shipped_db();
  const dbc::Codec codec(db);
  const dbc::MessageCodec* raw = codec.find(0xA0, false);
  ASSERT_NE(raw, nullptr);
  const dbc::Message& m = raw->message();
  const auto ix = static_cast<std::size_t>(m.find_signal("X_RAW"));
  const auto iy = static_cast<std::size_t>(m.find_signal("Y_RAW"));
  const auto it = static_cast<std::size_t>(m.find_signal("TEMPERATURE"));
  const auto ic = static_cast<std::size_t>(m.find_signal("COUNTER"));
  const auto is = static_cast<std::size_t>(m.find_signal("SENSOR_STATUS"));

  std::vector<std::string> header;
  const auto rows = read_csv(truth, header);
  ASSERT_EQ(header, (std::vector<std::string>{"timestamp_s", "angle_deg", "x_raw", "y_raw", "temperature_c", "counter",
                                              "status", "fault"}));
  auto reader = protocol::LogReader::open(log.string());
  ASSERT_TRUE(reader.has_value());
  protocol::LogRecord rec;
  std::size_t row = 0, refs = 0;
  std::array<dbc::DecodedSignal, 16> out{};
  const std::uint8_t data_id = data_id_of(db, "SENSOR_RAW");
  for (;;) {
    auto more = reader->next(rec);
    ASSERT_TRUE(more.has_value());
    if (!more.value()) break;
    EXPECT_EQ(rec.interface_name(), "can7");
    if (rec.frame.id == 0xC0) {
      ++refs;
      continue;
    }
    ASSERT_EQ(rec.frame.id, 0xA0u);
    ASSERT_LT(row, rows.size());
    const auto& r = rows[row++];
    ASSERT_EQ(r.size(), 8u);
    EXPECT_TRUE(e2e_ok(rec.frame, data_id));
    ASSERT_TRUE(raw->decode(rec.frame.payload(), out).complete());
    std::array<char, 64> ts{};
    const std::int64_t us = rec.frame.timestamp_ns / 1000;
    std::snprintf(ts.data(), ts.size(), "%lld.%06lld", static_cast<long long>(us / 1'000'000),
                  static_cast<long long>(us % 1'000'000));
    EXPECT_EQ(r[0], ts.data());
    EXPECT_EQ(std::stoll(r[2]), out[ix].physical.as_double());
    EXPECT_EQ(std::stoll(r[3]), out[iy].physical.as_double());
    EXPECT_NEAR(std::stod(r[4]), out[it].physical.as_double(), 1e-9);
    EXPECT_EQ(std::stoll(r[5]), out[ic].physical.as_double());
    EXPECT_EQ(std::stoll(r[6]), out[is].physical.as_double());
  }
  EXPECT_EQ(row, rows.size());
  EXPECT_EQ(row, 1001u);  // 500 Hz for 2 s plus one repeated copy
  EXPECT_EQ(refs, 200u);
  EXPECT_EQ(rows.front()[0], "1234.500000");
  // The true angle: the continuous bench (36 deg/s) replaces the sine motion.
  double hi = 0;
  for (const auto& r : rows) hi = std::max(hi, std::stod(r[1]));
  EXPECT_NEAR(hi, 36.0 * 1.998, 1e-6);

  const auto j = nlohmann::json::parse(test::read_text(summary));
  EXPECT_EQ(j["sensor_frames"], 1001);
  EXPECT_EQ(j["reference_frames"], 200);
  EXPECT_EQ(j["faults"]["stuck"], 10);
  EXPECT_EQ(j["faults"]["repeated"], 1);
  EXPECT_EQ(j["faults"]["bad_crc"], 0);
  EXPECT_EQ(j["seed"], 11);
}

TEST(SimulateCliTest, ConfigFileAndFlagsAndErrors) {
  TempDir dir;
  const fs::path cfg = dir.path() / "sim.toml";
  std::ofstream(cfg) << "[simulator]\nrate_hz = 100\nduration_s = 5\nsensor = 2\n[motion]\nprofile = \"standstill\"\n";
  const fs::path log = dir.path() / "sim.log";
  ASSERT_EQ(run_simulate("--config " + cfg.string() + " --duration 0.5 --output " + log.string() + " > /dev/null"), 0);
  const std::string text = test::read_text(log);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 50);  // rate from the file, duration from the flag
  EXPECT_NE(text.find(" 0A1#"), std::string::npos);           // sensor 2
  // Usage errors exit 2, bad data 1, I/O 3.
  EXPECT_EQ(run_simulate("--duration 1 2> /dev/null"), 2);                                     // no output
  EXPECT_EQ(run_simulate("--output " + log.string() + " --fault oops@1 2> /dev/null"), 2);
  EXPECT_EQ(run_simulate("--output " + log.string() + " --sensor 3 2> /dev/null"), 2);
  EXPECT_EQ(run_simulate("--output " + log.string() + " --epoch 1e13 2> /dev/null"), 2);
  std::ofstream(cfg) << "[sensor]\nnot_a_key = 1\n";
  EXPECT_EQ(run_simulate("--config " + cfg.string() + " --output " + log.string() + " 2> /dev/null"), 1);
  EXPECT_EQ(run_simulate("--output /nonexistent-dir/x.log 2> /dev/null"), 3);
}

}  // namespace
}  // namespace anglegw::sim
