#pragma once
// The independent bench (tests/support/independent_bench.hpp) as the EOL tools see it: an EolLog,
// the frames of the shipped layout (encoded and E2E-sealed through the signal binding, as the
// sensor ECU would send them) and a candump log file for the CLI.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "anglegw/calib/apply.hpp"
#include "anglegw/config/binding.hpp"
#include "anglegw/eol/pairing.hpp"
#include "anglegw/protocol/log_io.hpp"
#include "anglegw/protocol/e2e.hpp"
#include "bench_calib.hpp"
#include "independent_bench.hpp"

namespace anglegw::eol::test_bench {

namespace bench = anglegw::test::bench;

inline constexpr std::int64_t kEpochNs = 1'700'000'000'000'000'000;

inline const protocol::ResolvedRoles& shipped_roles() {
  static const config::Binding binding = config::bind(config::GatewayConfig{}).value();
  return *binding.roles(1);
}

// The frames in time order (SENSOR_RAW and REF_ANGLE), sealed with their counters.
inline std::vector<protocol::Frame> frames_of(const bench::Log& log, double temperature_c = 25.0) {
  const protocol::ResolvedRoles& roles = shipped_roles();
  using protocol::MessageSlot;
  using protocol::Role;
  struct Stamped {
    std::int64_t t = 0;
    protocol::Frame f;
  };
  std::vector<Stamped> out;
  std::uint8_t sensor_counter = 0, ref_counter = 0;
  const auto next = [&](MessageSlot slot, std::uint8_t c) {
    const unsigned modulus = roles.message(slot)->e2e.counter_modulus();
    return modulus == 0 ? std::uint8_t{0} : static_cast<std::uint8_t>((c + 1u) % modulus);
  };
  for (const bench::Sample& s : log.samples) {
    Stamped st;
    st.t = s.t_ns;
    (void)roles.prepare(MessageSlot::kSensorRaw, st.f);
    (void)roles.write(Role::kRawX, s.x, st.f.payload());
    (void)roles.write(Role::kRawY, s.y, st.f.payload());
    (void)roles.write(Role::kTemperature, temperature_c, st.f.payload());
    (void)roles.write(Role::kSensorStatus, 0.0, st.f.payload());
    protocol::seal(roles.message(MessageSlot::kSensorRaw)->e2e, st.f.payload(), sensor_counter);
    sensor_counter = next(MessageSlot::kSensorRaw, sensor_counter);
    out.push_back(st);
  }
  for (const bench::Reference& r : log.references) {
    Stamped st;
    st.t = r.t_ns;
    (void)roles.prepare(MessageSlot::kReference, st.f);
    (void)roles.write(Role::kReferenceAngle, r.angle_deg, st.f.payload());
    (void)roles.write(Role::kReferenceInPosition, r.in_position ? 1.0 : 0.0, st.f.payload());
    protocol::seal(roles.message(MessageSlot::kReference)->e2e, st.f.payload(), ref_counter);
    ref_counter = next(MessageSlot::kReference, ref_counter);
    out.push_back(st);
  }
  std::stable_sort(out.begin(), out.end(), [](const Stamped& a, const Stamped& b) { return a.t < b.t; });
  std::vector<protocol::Frame> frames;
  frames.reserve(out.size());
  for (Stamped& s : out) {
    s.f.timestamp_ns = kEpochNs + s.t;
    frames.push_back(s.f);
  }
  return frames;
}

// The bench as the collector would store it, without going through frames (faster for Monte-Carlo
// loops; the frame path is tested on its own).
inline EolLog log_of(const bench::Log& log, double temperature_c = 25.0) {
  EolLog out;
  for (const bench::Sample& s : log.samples)
    out.samples.push_back({kEpochNs + s.t_ns, static_cast<float>(s.x), static_cast<float>(s.y),
                           static_cast<float>(temperature_c), s.x <= -32702.0 || s.x >= 32702.0 || s.y <= -32702.0 ||
                                                                  s.y >= 32702.0});
  for (const bench::Reference& r : log.references) out.references.push_back({kEpochNs + r.t_ns, r.angle_deg, r.in_position});
  out.sensor_frames = out.samples.size();
  out.reference_frames = out.references.size();
  out.reference_cycle_ms = 10.0;  // REF_ANGLE's GenMsgCycleTime, as the collector reads it from the DBC
  return out;
}

// The true angles of the samples (what the bound of the design is computed from).
inline std::vector<double> truth_angles(const bench::Log& log) {
  std::vector<double> a;
  for (const bench::Sample& s : log.samples) a.push_back(s.truth_deg);
  return a;
}

// What the collector makes of the frames (E2E, status, and whatever it rejects).
inline EolLog collect(const bench::Log& log) {
  EolCollector collector(shipped_roles());
  for (const protocol::Frame& f : frames_of(log)) collector.add(f);
  return collector.take();
}

inline void write_candump(const bench::Log& log, const std::filesystem::path& path) {
  auto writer = protocol::LogWriter::open(path.string());
  ASSERT_TRUE(writer);
  for (const protocol::Frame& f : frames_of(log)) ASSERT_TRUE(writer->write(f, "can0"));
  ASSERT_TRUE(writer->close());
}

// Calibration error of `p` against the truth over `eval`.
inline bench::ArcError error_of(const calib::SensorParams& p, const bench::Sensor& truth,
                                const std::vector<double>& eval, bool remove_mean = false) {
  auto c = bench::corrector_of(p);
  if (!c) return {1e9, 1e9};
  return bench::arc_error(truth, eval, [&](double x, double y) { return c->apply(x, y, 25.0).angle_deg; },
                          remove_mean);
}

// The Cramér–Rao bound (6-parameter model, reference angles) of exactly these sample angles.
inline double bound_deg(const bench::Sensor& truth, const std::vector<double>& sample_deg, double sigma,
                        const std::vector<double>& eval, bool remove_constant = false) {
  return bench::design_bound_deg(truth, sample_deg, sigma, eval, bench::calibrated_deg, remove_constant);
}

// Effective noise of rounded samples: σ² + 1/12.
inline double sigma_eff(const bench::Adc& adc) { return std::sqrt(adc.sigma * adc.sigma + (adc.round ? 1.0 / 12.0 : 0.0)); }

}  // namespace anglegw::eol::test_bench
