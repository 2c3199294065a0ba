// OEM frame emulation a vehicle can trust (issue 16): each shipped OEM example, loaded from
// configs/ as a user would (its DBC from dbc/opendbc/, no ../shared), drives a ±1.5-turn sweep
// with a 50 ms magnet loss from a generator independent of the simulator; the output is decoded
// with the OEM DBC and checked by the OEM's rules:
//   - VW LWI_01: CHECKSUM = AUTOSAR E2E Profile 2, CRC-8H2F over bytes 1..7 then the DataID 0x86
//     for every counter (opendbc/car/volkswagen/mqbcan.py: VOLKSWAGEN_MQB_MEB_CONSTANTS, 0x86:
//     [0x86] * 16; opendbc/can/tests/test_checksums.py), COUNTER +1 per frame;
//   - Hyundai SAS11: MsgCount +1 per frame; CheckSum = XOR of every nibble of bytes 0..4 but its own
//     (opendbc's CANParser checks no checksum for hyundai_2015_ccan; the rule is the one
//     protocol/src/e2e.cpp's hyundai_sas11 implements, checked against recorded frames there);
//   - Toyota STEER_ANGLE_SENSOR: no counter, no checksum.
// Every frame sent as valid (VW: quality bit clear; SAS11 and Toyota: sent at all, they have no
// validity bit) carries the truth within the frame's resolution; frames go out at the OEM cycle;
// no GW_STATUS, CALIB_PARAMS or CALIB_ACK on the vehicle bus.
// Seen: Toyota pinned at ±500.2° with STEER_RATE 0 beyond ±500° (2,455 of 10,000 frames); SAS11
// carried the held angle during a magnet loss; the frames went out at 1 kHz; GW_STATUS and
// CALIB_PARAMS (99 + 213 frames in 10 s) on the vehicle bus.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "anglegw/calib/store.hpp"
#include "anglegw/config/gateway_config.hpp"
#include "anglegw/dbc/loaded.hpp"
#include "anglegw/gateway/gateway.hpp"
#include "gateway_harness.hpp"
#include "ideal_sensor.hpp"

namespace anglegw::gateway {
namespace {

namespace fs = std::filesystem;

constexpr double kSweepDeg = 540.0;     // ±1.5 turns
constexpr double kSweepPeriodS = 12.0;  // peak rate 540·2π/12 ≈ 283 °/s
constexpr double kFaultStartS = 6.5, kFaultEndS = 6.55;  // magnet loss: the radius drops to 20 %

double truth_at(double t_s) { return kSweepDeg * std::sin(2.0 * std::numbers::pi * t_s / kSweepPeriodS); }
double rate_at(double t_s) {
  return kSweepDeg * 2.0 * std::numbers::pi / kSweepPeriodS * std::cos(2.0 * std::numbers::pi * t_s / kSweepPeriodS);
}

// SENSOR_RAW as the sensor ECU sends it: the shipped layout, sealed by the real E2E.
class Shaft {
 public:
  explicit Shaft(const protocol::ResolvedRoles& roles) : roles_(roles), sealer_(roles.message(protocol::MessageSlot::kSensorRaw)->e2e) {}
  protocol::Frame frame(double angle_deg, double radius, std::int64_t t_ns) {
    const double rad = angle_deg * std::numbers::pi / 180.0, a = test::IdealSensor::kAmplitudeCounts * radius;
    protocol::Frame f;
    roles_.prepare(protocol::MessageSlot::kSensorRaw, f);
    roles_.write(protocol::Role::kRawX, std::round(a * std::cos(rad)), f.payload());
    roles_.write(protocol::Role::kRawY, std::round(a * std::sin(rad)), f.payload());
    sealer_.seal(f.payload());
    f.timestamp_ns = t_ns;
    return f;
  }

 private:
  const protocol::ResolvedRoles& roles_;
  protocol::E2eSealer sealer_;
};

struct Decoded {
  double angle = 0, rate = 0;
  bool flagged = false;  // the frame's own invalid/quality flag
  bool e2e_ok = true;
};

struct Oem {
  std::string config;        // configs/<file>
  std::string dbc;           // dbc/opendbc/<file>
  std::uint32_t id;
  double angle_resolution, rate_resolution;
  bool rate_is_magnitude;
  double cycle_ms;
  // Decodes one frame with the OEM DBC's signals (values by name).
  Decoded (*decode)(const std::map<std::string, double>& v, const protocol::Frame& f);
  int last_counter = -1;
};

std::uint8_t sas11_checksum(const protocol::Frame& f) {
  unsigned x = 0;
  for (std::size_t i = 0; i < 5; ++i) {
    x ^= f.data[i] & 0x0Fu;
    if (i != 4) x ^= f.data[i] >> 4;
  }
  return static_cast<std::uint8_t>(x);
}

Decoded decode_vw(const std::map<std::string, double>& v, const protocol::Frame& f) {
  Decoded d;
  d.angle = v.at("LWI_Lenkradwinkel") * (v.at("LWI_VZ_Lenkradwinkel") != 0 ? -1.0 : 1.0);
  d.rate = v.at("LWI_Lenkradw_Geschw") * (v.at("LWI_VZ_Lenkradw_Geschw") != 0 ? -1.0 : 1.0);
  d.flagged = v.at("LWI_QBit_Lenkradwinkel") != 0;
  d.e2e_ok = test::reference_crc8h2f(f.data.data() + 1, 7, 0x86) == f.data[0];
  return d;
}
Decoded decode_hyundai(const std::map<std::string, double>& v, const protocol::Frame& f) {
  Decoded d;
  d.angle = v.at("SAS_Angle");
  d.rate = v.at("SAS_Speed");
  d.e2e_ok = sas11_checksum(f) == static_cast<std::uint8_t>(v.at("CheckSum"));
  return d;
}
Decoded decode_toyota(const std::map<std::string, double>& v, const protocol::Frame&) {
  Decoded d;
  d.angle = v.at("STEER_ANGLE") + v.at("STEER_FRACTION");
  d.rate = v.at("STEER_RATE");
  return d;
}

struct Tally {
  std::size_t inputs = 0, sent = 0, flagged = 0, wrong_valid = 0, e2e_bad = 0, counter_bad = 0, own_frames = 0;
  std::uint64_t withheld = 0;
  double peak_error = 0, span_s = 0;
};

Tally run_example(Oem& oem) {
  test::TempDir dir;
  const fs::path store = dir.path() / "calib.json";
  EXPECT_TRUE(calib::save_calibration(store, test::IdealSensor::store()));
  auto loaded = config::load_config(test::source_dir() / "configs" / oem.config);
  EXPECT_TRUE(loaded) << loaded.error().message;
  config::GatewayConfig config = loaded.value();
  config.calib_path = store.string();
  auto created = Gateway::create(config, [](const std::string&, bool) {}, false);
  EXPECT_TRUE(created) << created.error().message;
  Gateway& gateway = **created;
  auto oem_dbc = dbc::load_dbc((test::source_dir() / "dbc" / "opendbc" / oem.dbc).string(), false);
  EXPECT_TRUE(oem_dbc);
  const dbc::MessageCodec* codec = (*oem_dbc)->codec.find(oem.id, false);
  EXPECT_NE(codec, nullptr);
  test::IdealSensor sensor;
  EXPECT_TRUE(sensor.open());
  Shaft shaft(sensor.roles());

  Tally tally;
  std::vector<dbc::DecodedSignal> values(codec->signal_count());
  double last_truth = 0, last_rate = 0, last_t = 0;
  std::int64_t first_ns = -1, last_ns = 0;
  OutputBuffer out;
  const auto collect = [&] {
    for (std::size_t i = 0; i < out.count; ++i) {
      const protocol::Frame& f = out.frames[i];
      if (f.id != oem.id) {
        ++tally.own_frames;
        continue;
      }
      if (first_ns < 0) first_ns = f.timestamp_ns;
      last_ns = f.timestamp_ns;
      ++tally.sent;
      codec->decode(f.payload(), values);
      std::map<std::string, double> v;
      for (std::size_t s = 0; s < values.size(); ++s) v[codec->message().signals[s].name] = values[s].physical.as_double();
      const Decoded d = oem.decode(v, f);
      if (!d.e2e_ok) ++tally.e2e_bad;
      if (v.contains("COUNTER") || v.contains("MsgCount")) {
        const int counter = static_cast<int>(v.contains("COUNTER") ? v.at("COUNTER") : v.at("MsgCount"));
        if (oem.last_counter >= 0 && counter != (oem.last_counter + 1) % 16) ++tally.counter_bad;
        oem.last_counter = counter;
      }
      if (d.flagged) {
        ++tally.flagged;
        continue;
      }
      // Sent as valid: the truth of the last input within resolution (angle), the rate within its
      // resolution plus the 20 ms window's lag (away from the sweep's turning points).
      const double error = std::fabs(d.angle - last_truth);
      tally.peak_error = std::max(tally.peak_error, error);
      const double expected_rate = oem.rate_is_magnitude ? std::fabs(last_rate) : last_rate;
      const bool rate_ok = std::fabs(d.rate - expected_rate) <= oem.rate_resolution / 2 + 4.0;
      const bool in_fault = last_t >= kFaultStartS && last_t < kFaultEndS;
      if (error > oem.angle_resolution / 2 + 0.02 || !rate_ok || in_fault) {
        if (tally.wrong_valid < 5)
          ADD_FAILURE() << oem.config << ": frame at t=" << last_t << " s sent as valid with angle " << d.angle
                        << " (truth " << last_truth << "), rate " << d.rate << " (truth " << expected_rate << ")";
        ++tally.wrong_valid;
      }
    }
    out.clear();
  };
  const std::int64_t t0_ns = 1'000'000'000;
  for (int i = 0; i < 12'000; ++i) {  // 12 s at 1 kHz
    const double t_s = i * 1e-3;
    const std::int64_t t_ns = t0_ns + static_cast<std::int64_t>(i) * 1'000'000;
    while (gateway.next_deadline_ns() <= t_ns) {
      gateway.tick(gateway.next_deadline_ns(), out);
      collect();
    }
    const bool fault = t_s >= kFaultStartS && t_s < kFaultEndS;
    gateway.process(shaft.frame(truth_at(t_s), fault ? 0.2 : 1.0, t_ns), out);
    last_truth = truth_at(t_s);
    last_rate = rate_at(t_s);
    last_t = t_s;
    ++tally.inputs;
    collect();
  }
  tally.withheld = gateway.pipelines()[0].counters().withheld;
  tally.span_s = static_cast<double>(last_ns - first_ns) * 1e-9;
  std::printf("%s: %zu inputs, %zu frames sent (%zu flagged invalid), %llu withheld, peak error when valid %.3f°, "
              "%.1f frames/s\n",
              oem.config.c_str(), tally.inputs, tally.sent, tally.flagged, static_cast<unsigned long long>(tally.withheld),
              tally.peak_error, static_cast<double>(tally.sent + tally.withheld) / tally.span_s);
  return tally;
}

void expect_common(const Oem& oem, const Tally& t) {
  EXPECT_EQ(t.wrong_valid, 0u) << "no frame valid with a value other than the truth";
  EXPECT_EQ(t.e2e_bad, 0u);
  EXPECT_EQ(t.counter_bad, 0u);
  EXPECT_EQ(t.own_frames, 0u) << "no GW_STATUS, CALIB_PARAMS or CALIB_ACK on the vehicle bus";
  const double expected_rate = 1000.0 / oem.cycle_ms;
  const double rate = static_cast<double>(t.sent + t.withheld) / t.span_s;
  EXPECT_NEAR(rate, expected_rate, expected_rate * 0.02) << "frames (sent + withheld) per second: the OEM cycle";
}

TEST(OemEmulation, VwLwi01FlagsEveryInvalidAngleWithItsQualityBit) {
  Oem oem{"roles-vw-lwi01.toml", "vw_mqb.dbc", 0x86, 0.1, 5.0, false, 10.0, decode_vw};
  const Tally t = run_example(oem);
  expect_common(oem, t);
  EXPECT_GT(t.flagged, 0u) << "the magnet loss shows as the quality bit";
  EXPECT_EQ(t.withheld, 0u) << "LWI_01 has a quality bit: nothing withheld";
}

TEST(OemEmulation, HyundaiSas11IsWithheldWhileTheAngleIsInvalid) {
  Oem oem{"roles-hyundai-sas11.toml", "hyundai_2015_ccan.dbc", 0x2B0, 0.1, 4.0, true, 10.0, decode_hyundai};
  const Tally t = run_example(oem);
  expect_common(oem, t);
  EXPECT_GT(t.withheld, 0u) << "the magnet loss withholds SAS11";
}

TEST(OemEmulation, ToyotaSteerAngleSensorIsWithheldBeyondItsRange) {
  Oem oem{"roles-toyota-steer-angle.toml", "toyota_prius_2010_pt.dbc", 0x25, 0.1, 1.0, false, 12.5, decode_toyota};
  const Tally t = run_example(oem);
  expect_common(oem, t);
  // Beyond ±500° (about a quarter of the sweep's time) nothing goes out.
  EXPECT_GT(static_cast<double>(t.withheld), 0.2 * static_cast<double>(t.sent + t.withheld));
}

}  // namespace
}  // namespace anglegw::gateway
