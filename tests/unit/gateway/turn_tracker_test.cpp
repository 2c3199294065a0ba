#include "anglegw/gateway/turn_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace anglegw::gateway {
namespace {

TEST(TurnTracker, FirstStartTakesFirstAngleInHalfOpenTurn) {
  TurnTracker tracker;
  EXPECT_DOUBLE_EQ(tracker.update(190.0).angle_deg, -170.0);
  EXPECT_EQ(tracker.state().turn_count, 0);
  EXPECT_DOUBLE_EQ(wrap_angle_deg(-180.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_angle_deg(540.0), 180.0);
}

TEST(TurnTracker, WrapSkipsFmodOnlyWhereFmodChangesNothing) {
  // The reference: the fmod-always form wrap_angle_deg had before its within-one-turn shortcut.
  const auto reference = [](double angle_deg) {
    double wrapped = std::fmod(angle_deg, 360.0);
    if (wrapped <= -180.0) wrapped += 360.0;
    if (wrapped > 180.0) wrapped -= 360.0;
    return wrapped;
  };
  const double edges[] = {0.0, -0.0, 180.0, -180.0, 360.0, -360.0, 540.0, -540.0, 720.0, 1e9, -1e9};
  for (double edge : edges) {
    for (double value : {edge, std::nextafter(edge, 1e300), std::nextafter(edge, -1e300)}) {
      EXPECT_EQ(wrap_angle_deg(value), reference(value)) << value;
    }
  }
  for (double value = -1000.0; value <= 1000.0; value += 0.37) {
    ASSERT_EQ(wrap_angle_deg(value), reference(value)) << value;
  }
  EXPECT_TRUE(std::isnan(wrap_angle_deg(std::nan(""))));
}

TEST(TurnTracker, TurnCountIsTheWindowOfTheAngleAtEveryEdge) {
  // turn = ceil((angle − 180°) / 360°): (−180°, 180°] is turn 0, (180°, 540°] turn 1, ...
  for (double edge = -3 * 360.0 - 180.0; edge <= 3 * 360.0 + 180.0; edge += 360.0) {
    for (double angle : {edge, std::nextafter(edge, 1e300), std::nextafter(edge, -1e300), edge + 0.5, edge - 0.5}) {
      TurnTracker tracker;
      tracker.restore({0, angle});
      tracker.update(wrap_angle_deg(angle));  // within ±90°: continues at `angle`
      const auto expected = static_cast<std::int64_t>(std::ceil((tracker.state().angle_deg - 180.0) / 360.0));
      EXPECT_EQ(tracker.state().turn_count, expected) << angle;
    }
  }
}

TEST(TurnTracker, UnwrapsAcrossTurnsBothWays) {
  TurnTracker tracker;
  double expected = 0.0;
  tracker.update(0.0);
  for (int step = 0; step < 1000; ++step) {  // three and a bit turns up
    expected += 1.3;
    const auto update = tracker.update(wrap_angle_deg(expected));
    ASSERT_NEAR(update.angle_deg, expected, 1e-9);
  }
  EXPECT_EQ(tracker.state().turn_count, 4);  // 1300° lies in turn 4's (1260°, 1620°] window
  for (int step = 0; step < 2000; ++step) {
    expected -= 1.3;
    ASSERT_NEAR(tracker.update(wrap_angle_deg(expected)).angle_deg, expected, 1e-9);
  }
  EXPECT_EQ(tracker.state().turn_count, -4);
}

TEST(TurnTracker, LongRandomWalkKeepsTheTurnWindowAndTheUnwrappedAngle) {
  // Within a stream the turn moves by the ±180° crossings and the angle is rebuilt from it: it
  // must stay the window of the angle (the restore path's definition) and follow the unwrapped
  // truth without drift. Steps up to ±179°, some landing exactly on ±180°.
  constexpr std::uint32_t kSeed = 20261218;
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> step_deg(-179.0, 179.0);
  TurnTracker tracker;
  double truth = 0.0;
  tracker.update(0.0);
  int on_edge = 0;
  for (int i = 0; i < 1'000'000; ++i) {
    double step = step_deg(rng);
    // Now and then a step onto the window's closed end, 180° + k·360° exactly.
    const double edge = 180.0 + 360.0 * std::floor((truth - 180.0) / 360.0 + 0.5);
    if (i % 97 == 0 && std::fabs(edge - truth) <= 179.0) {
      step = edge - truth;
      ++on_edge;
    }
    truth += step;
    const auto update = tracker.update(wrap_angle_deg(truth));
    ASSERT_FALSE(update.turn_unknown);
    const TurnState state = tracker.state();
    ASSERT_NEAR(state.angle_deg, truth, 1e-6) << "seed " << kSeed << ", step " << i;
    const auto window = static_cast<std::int64_t>(std::ceil((state.angle_deg - 180.0) / 360.0));
    ASSERT_EQ(state.turn_count, window) << "seed " << kSeed << ", step " << i << ", angle " << state.angle_deg;
  }
  EXPECT_GT(on_edge, 5000);
}

TEST(TurnTracker, RestoreContinuesWithinNinetyDegrees) {
  TurnTracker tracker;
  tracker.restore({2, 725.0});
  const auto update = tracker.update(wrap_angle_deg(725.0 + 80.0));
  EXPECT_FALSE(update.turn_unknown);
  EXPECT_NEAR(update.angle_deg, 805.0, 1e-9);
  EXPECT_EQ(tracker.state().turn_count, 2);
}

TEST(TurnTracker, RestoreBeyondNinetyDegreesIsUnknownUntilRebase) {
  TurnTracker tracker;
  tracker.restore({2, 725.0});
  EXPECT_TRUE(tracker.update(wrap_angle_deg(725.0 + 120.0)).turn_unknown);
  EXPECT_TRUE(tracker.update(wrap_angle_deg(725.0 + 121.0)).turn_unknown);  // stays unknown
  tracker.rebase(30.0);
  const auto update = tracker.update(31.0);
  EXPECT_FALSE(update.turn_unknown);
  EXPECT_NEAR(update.angle_deg, 31.0, 1e-9);
}

TEST(TurnTracker, GapRechecksContinuity) {
  TurnTracker tracker;
  tracker.update(10.0);
  tracker.mark_gap(200.0);
  EXPECT_FALSE(tracker.update(60.0).turn_unknown);
  tracker.mark_gap(200.0);
  EXPECT_TRUE(tracker.update(160.0).turn_unknown);
}

// 270° of possible motion or more: a −60° step may be +300°; no window can tell.
TEST(TurnTracker, AGapThatCanHideATurnIsUnknownWhateverTheStep) {
  TurnTracker tracker;
  tracker.update(10.0);
  tracker.mark_gap(269.0);
  EXPECT_FALSE(tracker.update(20.0).turn_unknown);
  tracker.mark_gap(270.0);
  EXPECT_TRUE(tracker.update(21.0).turn_unknown) << "even a 1° step";
  tracker.rebase(21.0);
  EXPECT_FALSE(tracker.update(22.0).turn_unknown);
}

TEST(TurnTracker, ResetPolicyRebasesAndFlagsOnce) {
  TurnTracker tracker(config::TurnUnknownPolicy::kReset);
  tracker.restore({3, 1090.0});
  const auto first = tracker.update(-100.0);
  EXPECT_TRUE(first.turn_unknown);
  EXPECT_TRUE(first.settled_by_policy);
  EXPECT_EQ(tracker.state().turn_count, 0);
  const auto next = tracker.update(-99.0);
  EXPECT_FALSE(next.turn_unknown);
  EXPECT_NEAR(next.angle_deg, -99.0, 1e-9);
}

TEST(TurnTracker, AHalfTurnStepIsForwardAsTheWindowIsHalfOpen) {
  // A step of exactly 180° is ambiguous; (−180°, 180°] reads it as +180°, across the edge too.
  TurnTracker tracker;
  tracker.update(0.0);
  EXPECT_DOUBLE_EQ(tracker.update(180.0).angle_deg, 180.0);  // turn 0's closed end
  const auto across = tracker.update(0.0);                    // 360°
  EXPECT_DOUBLE_EQ(across.angle_deg, 360.0);
  EXPECT_TRUE(across.turn_changed);
  EXPECT_EQ(tracker.state().turn_count, 1);
  EXPECT_DOUBLE_EQ(tracker.update(-180.0).angle_deg, 540.0);  // wraps to 180°: turn 1's closed end
  EXPECT_DOUBLE_EQ(tracker.update(0.0).angle_deg, 720.0);
  EXPECT_EQ(tracker.state().turn_count, 2);
}

TEST(TurnTracker, ReportsTurnChanges) {
  TurnTracker tracker;
  tracker.update(170.0);
  EXPECT_FALSE(tracker.update(175.0).turn_changed);
  EXPECT_TRUE(tracker.update(-175.0).turn_changed);  // 185°: turn 1
  EXPECT_EQ(tracker.state().turn_count, 1);
}

}  // namespace
}  // namespace anglegw::gateway
