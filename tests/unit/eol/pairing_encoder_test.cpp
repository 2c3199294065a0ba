// Pairing with a real reference encoder (an independent generator): REF_ANGLE only cyclically and
// once on reaching each position, no frame when the table starts moving. No sample taken during a
// move may be paired with the position left behind; the calibration stays at the bound; and when
// the residuals say the pairing is wrong, calibrate says so.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "anglegw/eol/calibrate.hpp"
#include "anglegw/eol/pairing.hpp"
#include "bench_frames.hpp"

namespace anglegw::eol {
namespace {

namespace bench = anglegw::test::bench;
using test_bench::bound_deg;
using test_bench::error_of;
using test_bench::kEpochNs;
using test_bench::log_of;
using test_bench::sigma_eff;

std::string all_warnings(const CalibrateResult& r) {
  std::string s;
  for (const auto& w : r.warnings) s += w + "\n";
  for (const auto& set : r.sets)
    for (const auto& w : set.warnings) s += w + "\n";
  return s;
}

// Seen: with 25–33 ms dwells the samples of the first ~10 ms of each move were paired with the old
// position: 0.15–0.19° RMS calibration error (0.018° at 95 ms), residuals 0.74° for 0.028°, no warning.
TEST(EolPairing, ReferenceSentOnlyCyclicallyAndOnArrivalPairsNoSampleOfAMove) {
  const bench::Sensor truth;
  bench::Adc adc;
  const bench::Encoder real;  // 10 ms cycle + on arrival, no departure frame
  const auto eval = bench::arc(0.0, 360.0);
  for (double dwell_ms : {25.0, 33.0, 95.0}) {
    double e2 = 0.0, b2 = 0.0;
    std::size_t wrong = 0, paired = 0;
    const std::uint64_t seed0 = 18000 + static_cast<std::uint64_t>(dwell_ms);
    constexpr int kTrials = 16;
    std::printf("[real encoder] dwell %.0f ms, seeds %llu + k, k < %d\n", dwell_ms,
                static_cast<unsigned long long>(seed0), kTrials);
    for (int k = 0; k < kTrials; ++k) {
      bench::Encoder enc = real;
      enc.phase_ms = 0.37 * k;  // the encoder's cycle against the table's schedule
      const bench::Log bl = bench::stepping(truth, bench::positions(36, 0.0, 10.0), dwell_ms * 1e-3, 0.02, 2, adc, enc,
                                            seed0 + static_cast<std::uint64_t>(k));
      const EolLog log = log_of(bl);
      PairingOptions po;
      po.cycle_ms = log.reference_cycle_ms;  // departure frames would be recognised: there are none
      const PairingResult p = pair_samples(log.samples, log.references, po);
      ASSERT_EQ(p.bench, BenchKind::kStepping);
      std::vector<double> used;
      for (const PairedSample& s : p.paired) {
        const double truth_deg = bl.samples[s.sample_index].truth_deg;
        ASSERT_EQ(bl.samples[s.sample_index].t_ns + kEpochNs, s.timestamp_ns);
        if (std::fabs(std::remainder(truth_deg - s.reference_deg, 360.0)) > 1e-6) ++wrong;
        used.push_back(truth_deg);
      }
      paired += p.paired.size();
      CalibrateOptions o;
      o.method = CalibMethod::kNllsq;
      auto r = calibrate(log, o);
      ASSERT_TRUE(r) << r.error();
      EXPECT_EQ(all_warnings(*r).find("pairing"), std::string::npos) << all_warnings(*r);
      const double e = error_of(r->primary().params, truth, eval).rms_deg;
      const double b = bound_deg(truth, used, sigma_eff(adc), eval);
      e2 += e * e;
      b2 += b * b;
      o.method = CalibMethod::kDft;
      auto d = calibrate(log, o);
      ASSERT_TRUE(d) << d.error();
    }
    const double ratio = std::sqrt(e2 / b2);
    std::printf("[real encoder] dwell %.0f ms: %zu of %zu paired samples taken during a move; nllsq error %.2f× the "
                "bound\n",
                dwell_ms, wrong, paired, ratio);
    EXPECT_EQ(wrong, 0u);
    EXPECT_GT(paired, 0u);
    EXPECT_LT(ratio, 1.2);
  }
}

// A reference 20 ms late on a continuous table that turns a turn forward and a turn back (the latency
// not given): the residuals are far above the noise of the samples, and calibrate warns that the
// pairing is wrong. (At one constant speed a latency is only a constant: it moves the zero.)
TEST(Calibrate, WarnsWhenTheResidualsSayThePairingIsWrong) {
  const bench::Sensor truth;
  bench::Adc adc;
  const std::uint64_t seed = 18500;
  std::printf("[pairing warning] seed %llu\n", static_cast<unsigned long long>(seed));
  const auto there_and_back = [](double t) { return t < 10.0 ? 36.0 * t : 720.0 - 36.0 * t; };
  const auto log_with_latency = [&](double latency_s) {
    bench::Log log;
    log.samples = bench::sample_profile(truth, there_and_back, 20.0, 1000.0, adc, seed);
    for (int k = 0; k * 0.01 <= 20.0; ++k) {
      const double t = k * 0.01;
      log.references.push_back({static_cast<std::int64_t>(k) * 10'000'000, bench::wrap360(there_and_back(t - latency_s)), false});
    }
    return log;
  };
  CalibrateOptions o;
  o.method = CalibMethod::kNllsq;
  auto clean = calibrate(log_of(log_with_latency(0.0)), o);
  ASSERT_TRUE(clean) << clean.error();
  EXPECT_EQ(all_warnings(*clean).find("pairing"), std::string::npos) << all_warnings(*clean);
  auto late = calibrate(log_of(log_with_latency(0.020)), o);
  ASSERT_TRUE(late) << late.error();
  std::printf("[pairing warning] continuous: %s", all_warnings(*late).c_str());
  EXPECT_NE(all_warnings(*late).find("pairing"), std::string::npos);
  // A stepping bench that says in position 30 ms before the table arrives (before it settles): the
  // samples of the end of each move are paired with the new position, outliers in the residuals.
  bench::Encoder early;
  early.on_departure = true;
  bench::Log steps = bench::stepping(truth, bench::positions(36, 0.0, 10.0), 0.1, 0.05, 1, adc, early, seed + 1);
  const auto arrivals = [&] {
    std::vector<std::pair<std::int64_t, double>> a;
    for (std::size_t i = 1; i < steps.references.size(); ++i)
      if (!steps.references[i - 1].in_position && steps.references[i].in_position)
        a.emplace_back(steps.references[i].t_ns, steps.references[i].angle_deg);
    return a;
  }();
  for (bench::Reference& r : steps.references) {
    for (const auto& [t, angle] : arrivals) {
      if (r.t_ns < t && r.t_ns >= t - 30'000'000) {
        r.in_position = true;
        r.angle_deg = angle;
      }
    }
  }
  auto wrong = calibrate(log_of(steps), o);
  ASSERT_TRUE(wrong) << wrong.error();
  std::printf("[pairing warning] stepping: %s", all_warnings(*wrong).c_str());
  EXPECT_NE(all_warnings(*wrong).find("pairing"), std::string::npos);
}

}  // namespace
}  // namespace anglegw::eol
