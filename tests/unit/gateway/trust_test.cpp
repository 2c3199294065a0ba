// What the gateway may call valid, with frames from a generator independent of the simulator: the
// sensor model is evaluated here and SENSOR_RAW packed by hand (little-endian, CRC-8H2F over the
// payload and DataID 16), so a clipped channel, a far-off uncalibrated sensor or a hot sensor are
// exactly what a real sensor ECU sends.
//   - samples at the ADC rails are SIGNAL_FAULT, never used, counted (GW_STATUS page 7 SATURATED);
//   - with no EOL set no angle is valid before the first accepted online estimate;
//   - CALIB_PARAMS' SET_TEMPERATURE is the interpolation point in use, not the sensor's temperature.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "anglegw/calib/store.hpp"
#include "anglegw/dbc/loaded.hpp"
#include "gateway_harness.hpp"

namespace anglegw::gateway {
namespace {

using test::GatewayHarness;

constexpr double kPi = 3.14159265358979323846;

struct Sensor {  // x = Ax·cos(θ+φx)+Ox, y = Ay·sin(θ+φy)+Oy, then the ADC's int16 clip
  double ax = 10000, ay = 10000, ox = 0, oy = 0, phix_deg = 0, phiy_deg = 0, noise = 2;
};

struct Generator {
  Sensor sensor;
  double temperature_c = 25.0;
  std::mt19937_64 rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  unsigned counter = 0;
  std::int64_t period_ns = 1'000'000;
  std::int64_t t_ns = 1'000'000'000;
  std::size_t clipped = 0;

  explicit Generator(std::uint64_t seed) : rng(seed) { std::printf("trust_test generator seed %llu\n", static_cast<unsigned long long>(seed)); }

  static std::int16_t adc(double v, bool& clip) {
    const double r = std::round(v);
    if (r > 32767.0 || r < -32768.0) clip = true;
    return static_cast<std::int16_t>(std::clamp(r, -32768.0, 32767.0));
  }
  protocol::Frame next(double theta_deg) {
    const double t = theta_deg * kPi / 180.0;
    bool clip = false;
    const std::int16_t x = adc(sensor.ax * std::cos(t + sensor.phix_deg * kPi / 180.0) + sensor.ox + sensor.noise * gauss(rng), clip);
    const std::int16_t y = adc(sensor.ay * std::sin(t + sensor.phiy_deg * kPi / 180.0) + sensor.oy + sensor.noise * gauss(rng), clip);
    if (clip) ++clipped;
    const auto temperature = static_cast<std::int16_t>(std::lround(temperature_c * 100.0));
    protocol::Frame f;
    f.id = 160;
    f.length = 8;
    f.timestamp_ns = t_ns;
    f.data[1] = static_cast<std::uint8_t>(counter & 0x0F);  // SENSOR_STATUS 0 (OK) in the high nibble
    const auto put16 = [&](int at, std::int16_t v) {
      f.data[static_cast<std::size_t>(at)] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) & 0xFF);
      f.data[static_cast<std::size_t>(at + 1)] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) >> 8);
    };
    put16(2, x);
    put16(4, y);
    put16(6, temperature);
    f.data[0] = test::reference_crc8h2f(f.data.data() + 1, 7, 16);
    ++counter;
    t_ns += period_ns;
    return f;
  }
};

calib::SensorCalibration eol_store(const Sensor& s, std::initializer_list<double> temperatures_c) {
  calib::SensorParams p;
  p.offset_x = s.ox;
  p.offset_y = s.oy;
  p.amplitude_x = s.ax;
  p.amplitude_y = s.ay;
  p.phase_x_deg = s.phix_deg;
  p.phase_y_deg = s.phiy_deg;
  return test::eol_calibration(temperatures_c, [&](double) { return p; });
}

config::GatewayConfig config_in(const test::TempDir& dir) {
  config::GatewayConfig config;
  config.calib_path = (dir.path() / "calib.json").string();
  return config;
}

// The newest value of `signal` in the multiplexed page `page` of message `id` among `frames`.
std::optional<double> last_page_value(const std::vector<protocol::Frame>& frames, std::uint32_t id, int page,
                                      const std::string& signal) {
  auto db = dbc::load_dbc("", false);
  EXPECT_TRUE(db);
  const dbc::MessageCodec* mc = (*db)->codec.find(id, false);
  EXPECT_NE(mc, nullptr);
  std::optional<double> value;
  std::vector<dbc::DecodedSignal> out(mc->signal_count());
  for (const auto& f : frames) {
    if (f.id != id) continue;
    mc->decode(f.payload(), out);
    bool on_page = false;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const auto& s = mc->message().signals[i];
      if (s.is_multiplexer && out[i].present) on_page = out[i].physical.as_double() == page;
    }
    if (!on_page) continue;
    for (std::size_t i = 0; i < out.size(); ++i)
      if (mc->message().signals[i].name == signal && out[i].present) value = out[i].physical.as_double();
  }
  return value;
}

double wrap180(double d) { return d - 360.0 * std::floor((d + 180.0) / 360.0); }

// A sensor whose amplitude exceeds the ADC's range clips at the int16 rails near 0°, 90°, 180°,
// 270°; the store knows its true parameters, so every unclipped sample is right. Before: the clipped
// samples were published valid (their radius stays inside the band), up to degrees off.
TEST(Trust, SamplesAtTheAdcRailsAreSignalFaultsNeverValidAndCounted) {
  test::TempDir dir;
  Generator gen(20261218);
  gen.sensor.ax = gen.sensor.ay = 33200;  // 1.3 % beyond +32767
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol_store(gen.sensor, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  std::size_t frames = 0, rail_flagged = 0, valid_wrong = 0;
  double theta = 0;
  for (int i = 0; i < 4000; ++i) {  // 4 s at 90 °/s: four rails crossed four times
    theta = 0.09 * i;
    const std::size_t before = gen.clipped;
    harness.feed(gen.next(theta), theta);
    const bool clipped = gen.clipped > before;
    const auto& a = harness.angles[0].back();
    ++frames;
    if (clipped) {
      EXPECT_TRUE(a.signal_fault) << "frame " << i << " at " << theta << "° is clipped";
      EXPECT_FALSE(a.valid) << "frame " << i;
      if (a.signal_fault && !a.valid) ++rail_flagged;
    } else if (a.valid && std::fabs(wrap180(a.angle_deg - theta)) > 0.1) {
      ++valid_wrong;
    }
  }
  ASSERT_GT(gen.clipped, 100u) << "the generator clips";
  EXPECT_EQ(rail_flagged, gen.clipped);
  EXPECT_EQ(valid_wrong, 0u) << "no valid angle more than 0.1° off";
  const auto c = harness.gateway().pipelines()[0].counters();
  // The detector's margin (0.1 % of the range) also takes samples just below the rail: at least
  // every clipped one.
  EXPECT_GE(c.input_saturated, gen.clipped);
  EXPECT_LT(c.input_saturated, gen.clipped * 2);
  harness.tick_until(gen.t_ns + 2'000'000'000);  // every status page goes out at least once more
  const auto page7 = last_page_value(harness.other_frames, 768, 7, "SATURATED");
  ASSERT_TRUE(page7.has_value()) << "GW_STATUS page 7 carries SATURATED";
  EXPECT_EQ(*page7, static_cast<double>(c.input_saturated));
  std::printf("clipped %zu of %zu frames; counted saturated %llu\n", gen.clipped, frames,
              static_cast<unsigned long long>(c.input_saturated));
}

// A configured ADC range narrower than the DBC's int16 (a 12-bit ADC scaled to ±2048).
TEST(Trust, AConfiguredAdcRangeSetsTheRails) {
  test::TempDir dir;
  Generator gen(7);
  gen.sensor.ax = gen.sensor.ay = 2100;
  gen.sensor.noise = 0.5;
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol_store(gen.sensor, {25.0})));
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].adc_min = -2048;
  config.sensors[0].adc_max = 2047;
  config.sensors[0].radius_min = 0.5;
  config.sensors[0].radius_max = 1.5;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  for (int i = 0; i < 2000; ++i) {
    const double theta = 0.18 * i;
    const double x = gen.sensor.ax * std::cos(theta * kPi / 180.0), y = gen.sensor.ay * std::sin(theta * kPi / 180.0);
    protocol::Frame f = gen.next(theta);
    // The ECU's 12-bit ADC clips at its own rails, inside the int16 field.
    const auto clip12 = [](double v) { return static_cast<std::int16_t>(std::clamp(std::round(v), -2048.0, 2047.0)); };
    const std::int16_t cx = clip12(x), cy = clip12(y);
    f.data[2] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(cx) & 0xFF);
    f.data[3] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(cx) >> 8);
    f.data[4] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(cy) & 0xFF);
    f.data[5] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(cy) >> 8);
    f.data[0] = test::reference_crc8h2f(f.data.data() + 1, 7, 16);
    harness.feed(f, theta);
    const bool at_rail = cx <= -2048 || cx >= 2047 || cy <= -2048 || cy >= 2047;
    if (at_rail) {
      EXPECT_FALSE(harness.angles[0].back().valid) << "frame " << i << " at the 12-bit rail";
    }
  }
  EXPECT_GT(harness.gateway().pipelines()[0].counters().input_saturated, 0u);
}

TEST(Trust, ConfiguredAdcRangeIsCheckedAtCreation) {
  test::TempDir dir;
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].adc_min = 100;
  config.sensors[0].adc_max = -100;
  auto gw = Gateway::create(config, [](const std::string&, bool) {}, false);
  ASSERT_FALSE(gw);
  EXPECT_NE(gw.error().message.find("adc_min"), std::string::npos) << gw.error().message;
}

// No store, a sensor the model allows but far from ideal (20° phase error, offsets of 30 % of A):
// before the first accepted online estimate the angle may be degrees off, so it is not valid.
// Before: ANGLE_VALID = 1 from the first frame with 5–11° of error.
TEST(Trust, NoValidAngleBeforeTheFirstAcceptedOnlineEstimate) {
  test::TempDir dir;
  Generator gen(42);
  gen.sensor.ox = 3000;
  gen.sensor.oy = -2500;
  gen.sensor.ay = 8500;
  gen.sensor.phiy_deg = 20.0;
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  std::size_t first_calibrated = 0;
  bool seen_calibrated = false;
  std::size_t valid_before = 0, valid_after = 0, after = 0;
  std::vector<double> errors;
  for (int i = 0; i < 12000; ++i) {  // 12 s at 120 °/s: four turns
    const double theta = 0.12 * i;
    harness.feed(gen.next(theta), theta);
    const auto& a = harness.angles[0].back();
    if (!seen_calibrated && a.calibrated) {
      seen_calibrated = true;
      first_calibrated = static_cast<std::size_t>(i);
    }
    if (!seen_calibrated) {
      if (a.valid) ++valid_before;
      continue;
    }
    ++after;
    if (a.valid) {
      ++valid_after;
      // Without a reference the zero stays the sensor's own (φy here): the error is a constant.
      if (static_cast<std::size_t>(i) > first_calibrated + 200) errors.push_back(a.angle_deg - theta);
    }
  }
  ASSERT_TRUE(seen_calibrated) << "online adaptation engages from this start ("
                               << harness.gateway().pipelines()[0].counters().online_updates << " updates)";
  EXPECT_EQ(valid_before, 0u) << "frames before the first estimate (" << first_calibrated << ") flagged valid";
  EXPECT_GT(valid_after, after * 9 / 10) << "valid once calibrated";
  ASSERT_GT(errors.size(), 1000u);
  double mean = 0, peak = 0;
  for (double e : errors) mean += e;
  mean /= static_cast<double>(errors.size());
  for (double e : errors) peak = std::max(peak, std::fabs(e - mean));
  EXPECT_LT(peak, 0.1) << "about the constant zero " << mean << "°";
  std::printf("first estimate after %zu frames (%.2f turns); %zu of %zu frames valid after it; then %.4f° peak about "
              "the zero %.2f°\n", first_calibrated, 0.12 * static_cast<double>(first_calibrated) / 360.0, valid_after,
              after, peak, mean);
}

// With online adaptation off and no store, nothing can make the raw atan2 trustworthy.
TEST(Trust, NoStoreAndNoOnlineAdaptationIsNeverValid) {
  test::TempDir dir;
  Generator gen(43);
  config::GatewayConfig config = config_in(dir);
  config.sensors[0].online = config::OnlineMethod::kOff;
  GatewayHarness harness(config);
  ASSERT_TRUE(harness.ok());
  for (int i = 0; i < 3000; ++i) harness.feed(gen.next(0.12 * i), 0.12 * i);
  for (const auto& a : harness.angles[0]) {
    ASSERT_FALSE(a.valid);
    ASSERT_FALSE(a.calibrated);
  }
}

// A sensor at 100 °C with sets at -20 and 85 °C: the gateway evaluates the table at 85 °C (clamped),
// and SET_TEMPERATURE says so. Before: it showed 100 °C, a set that does not exist.
TEST(Trust, SetTemperatureIsTheInterpolationPointInUse) {
  test::TempDir dir;
  Generator gen(44);
  gen.temperature_c = 100.0;
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol_store(gen.sensor, {-20.0, 85.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  for (int i = 0; i < 3000; ++i) harness.feed(gen.next(0.1 * i), 0.1 * i);
  harness.tick_until(gen.t_ns + 3'000'000'000);
  const auto set_t = last_page_value(harness.other_frames, 784, 6, "SET_TEMPERATURE");
  ASSERT_TRUE(set_t.has_value());
  EXPECT_NEAR(*set_t, 85.0, 0.01);
  const auto status_t = last_page_value(harness.other_frames, 768, 0, "TEMPERATURE");
  ASSERT_TRUE(status_t.has_value());
  EXPECT_NEAR(*status_t, 100.0, 0.01) << "GW_STATUS keeps the sensor's own temperature";
}

// Within one run, an input gap in which the shaft may have turned 270° or more (gap × max_rate):
// a step of s after the gap may be s ± 360°, so one sensor cannot know the turn. The shaft turns at
// 1500 °/s (within max_rate 2000 °/s) and the sensor falls silent for 200 ms (300° of motion, seen
// as a −60° step). Before: the tracker's ±90° re-check took the step, and the angle went out valid
// one turn off. A short gap (reach < 270°) still recovers with the right turn.
TEST(Trust, AGapThatCanHideAWholeTurnMakesTheTurnUnknownNeverWrong) {
  test::TempDir dir;
  Generator gen(20261219);
  ASSERT_TRUE(calib::save_calibration(dir.path() / "calib.json", eol_store(gen.sensor, {25.0})));
  GatewayHarness harness(config_in(dir));
  ASSERT_TRUE(harness.ok());
  double theta = 0.0;
  std::size_t valid_wrong = 0, valid_after_long_gap = 0, unknown_after_long_gap = 0;
  const auto feed_at = [&](double rate_deg_s, int frames, bool after_long_gap) {
    for (int i = 0; i < frames; ++i) {
      theta += rate_deg_s * 1e-3;
      harness.feed(gen.next(theta), theta);
      const auto& a = harness.angles[0].back();
      if (a.valid && std::fabs(a.angle_deg - theta) > 0.5) ++valid_wrong;
      if (after_long_gap && a.valid) ++valid_after_long_gap;
      if (after_long_gap && a.turn_unknown) ++unknown_after_long_gap;
    }
  };
  feed_at(100.0, 500, false);  // 50°, valid
  ASSERT_TRUE(harness.angles[0].back().valid);
  // Short gap: 120 ms silent (reach 240° < 270°) while the shaft turns 60° at 500 °/s.
  theta += 60.0;
  gen.t_ns += 120'000'000;
  feed_at(100.0, 300, false);
  EXPECT_TRUE(harness.angles[0].back().valid) << "a gap that cannot hide a turn is recovered";
  EXPECT_FALSE(harness.angles[0].back().turn_unknown);
  feed_at(1500.0, 100, false);  // speeding up: 150°
  // Long gap: 200 ms silent at 1500 °/s, 300° of motion.
  theta += 300.0;
  gen.t_ns += 200'000'000;
  feed_at(1500.0, 50, true);
  feed_at(0.0, 500, true);
  EXPECT_EQ(valid_wrong, 0u) << "no valid angle off by a turn";
  EXPECT_EQ(valid_after_long_gap, 0u);
  EXPECT_GT(unknown_after_long_gap, 0u) << "TURN_UNKNOWN says why";
}

}  // namespace
}  // namespace anglegw::gateway
