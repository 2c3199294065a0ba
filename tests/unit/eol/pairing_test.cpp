// EOL pairing: stepping window, continuous interpolation with latency and wrap, E2E rejection.
#include "anglegw/eol/pairing.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "anglegw/config/binding.hpp"
#include "anglegw/sim/simulator.hpp"

namespace anglegw::eol {
namespace {

constexpr std::int64_t kMs = 1'000'000;

// A sample is at rest for sure only between two in-position frames of the same position, each at
// most the window away: the table may leave right after an in-position frame (a real encoder sends
// no frame then), and the next frame says so.
TEST(EolPairing, SteppingPairsOnlySamplesBracketedByInPositionFramesOfOnePosition) {
  std::vector<ReferenceSample> refs = {{0 * kMs, 10.0, false},  {100 * kMs, 20.0, true}, {110 * kMs, 20.0, true},
                                       {120 * kMs, 20.0, true}, {130 * kMs, 24.0, false}, {140 * kMs, 30.0, true},
                                       {150 * kMs, 30.0, true}, {200 * kMs, 30.0, true}, {210 * kMs, 40.0, true}};
  std::vector<RawSample> samples;
  for (std::int64_t t : {50, 100, 105, 119, 125, 135, 145, 160, 205, 215})
    samples.push_back({t * kMs, 1.0f, 2.0f, 25.0f});
  const PairingResult r = pair_samples(samples, refs);
  EXPECT_EQ(r.bench, BenchKind::kStepping);
  // 50 moving; 100, 105, 119 between two 20° frames; 125: the next frame says moving (the table left
  // somewhere after 120); 135 moving; 145 between two 30° frames; 160: the frames around it are 50 ms
  // apart (beyond the 20 ms window); 205: the next frame is another position; 215: no frame after.
  ASSERT_EQ(r.paired.size(), 4u);
  EXPECT_EQ(r.unpaired, 6u);
  EXPECT_EQ(r.paired[0].timestamp_ns, 100 * kMs);
  EXPECT_EQ(r.paired[2].timestamp_ns, 119 * kMs);
  EXPECT_DOUBLE_EQ(r.paired[0].reference_deg, 20.0);
  EXPECT_DOUBLE_EQ(r.paired[3].reference_deg, 30.0);
  EXPECT_EQ(r.paired[0].position, r.paired[2].position);  // the three 20° frames are one run
  EXPECT_NE(r.paired[0].position, r.paired[3].position);
  EXPECT_EQ(r.positions, 3u);

  PairingOptions wide;
  wide.window_ms = 60.0;
  EXPECT_EQ(pair_samples(samples, refs, wide).paired.size(), 5u);  // 160 too
  PairingOptions narrow;
  narrow.window_ms = 5.0;
  EXPECT_EQ(pair_samples(samples, refs, narrow).paired.size(), 2u);  // 105 and 145, 5 ms from both frames
}

TEST(EolPairing, ContinuousInterpolatesTheUnwrappedAngleWithLatency) {
  // Table at 100°/s, REF_ANGLE every 10 ms, wrapping through 360°.
  std::vector<ReferenceSample> refs;
  for (int i = 0; i <= 100; ++i) refs.push_back({i * 10 * kMs, std::fmod(350.0 + i * 1.0, 360.0), false});
  std::vector<RawSample> samples;
  for (int i = 0; i < 990; i += 7) samples.push_back({i * kMs + 3 * kMs, 0.0f, 0.0f, 25.0f});
  PairingResult r = pair_samples(samples, refs);
  EXPECT_EQ(r.bench, BenchKind::kContinuous);
  ASSERT_EQ(r.paired.size(), samples.size());
  for (const PairedSample& p : r.paired) {
    const double t_s = static_cast<double>(p.timestamp_ns) * 1e-9;
    EXPECT_NEAR(p.reference_deg, 350.0 + 100.0 * t_s, 1e-9);  // unwrapped beyond 360
  }
  // REF_ANGLE 5 ms late: the angle at t is what REF_ANGLE says at t + 5 ms.
  PairingOptions late;
  late.latency_ms = 5.0;
  r = pair_samples(samples, refs, late);
  for (const PairedSample& p : r.paired) {
    const double t_s = static_cast<double>(p.timestamp_ns) * 1e-9 + 0.005;
    EXPECT_NEAR(p.reference_deg, 350.0 + 100.0 * t_s, 1e-9);
  }
  // A gap in the reference larger than max_gap leaves the samples in it unpaired.
  refs.erase(refs.begin() + 40, refs.begin() + 50);
  r = pair_samples(samples, refs);
  EXPECT_GT(r.unpaired, 10u);
  for (const PairedSample& p : r.paired) {
    const double t_s = static_cast<double>(p.timestamp_ns) * 1e-9;
    EXPECT_FALSE(t_s > 0.39 && t_s < 0.5) << t_s;
  }
}

TEST(EolPairing, CollectorRejectsBadFramesAndReadsTheRoles) {
  auto binding = config::bind(config::GatewayConfig{});
  ASSERT_TRUE(binding) << binding.error();
  const protocol::ResolvedRoles& roles = *binding->roles(1);

  sim::SimulatorConfig config;
  config.duration_s = 2.0;
  config.bench.mode = sim::BenchMode::kStepping;
  config.faults.push_back({sim::FaultKind::kBadCrc, 0.5, 3, 0.0, 1});
  config.faults.push_back({sim::FaultKind::kMagnetLoss, 1.0, 4, 0.0, 1});
  auto db = sim::load_simulator_dbc("");
  ASSERT_TRUE(db);
  auto sim = sim::Simulator::create(config, std::move(db.value()));
  ASSERT_TRUE(sim) << sim.error();
  EolCollector collector(roles);
  sim::SimFrame f;
  std::size_t sensor = 0, reference = 0;
  while (sim->next(f)) {
    collector.add(f.frame);
    (f.kind == sim::SimFrameKind::kSensor ? sensor : reference)++;
  }
  const EolLog& log = collector.log();
  EXPECT_EQ(log.sensor_frames, sensor);
  EXPECT_EQ(log.reference_frames, reference);
  EXPECT_EQ(log.rejected_e2e, 3u);
  EXPECT_EQ(log.rejected_status, 4u);  // MAGNET_LOSS status
  EXPECT_EQ(log.samples.size(), sensor - 7);
  EXPECT_EQ(log.references.size(), reference);
  EXPECT_TRUE(std::any_of(log.references.begin(), log.references.end(), [](const auto& r) { return r.in_position; }));
}

}  // namespace
}  // namespace anglegw::eol
