#include "anglegw/gateway/turn_tracker.hpp"

#include <cmath>

namespace anglegw::gateway {

namespace {
std::int64_t turn_of(double angle_deg) {
  // The turn whose (−180°, 180°] window holds the angle: ceil((angle − 180) / 360), taken by
  // integer conversion because std::ceil is a libm call on baseline x86-64 (no SSE4.1). Exact for
  // every quotient an int64 holds (beyond 2^52 a double is an integer already).
  const double quotient = (angle_deg - 180.0) / 360.0;
  const auto truncated = static_cast<std::int64_t>(quotient);  // toward zero
  return static_cast<double>(truncated) < quotient ? truncated + 1 : truncated;
}
}  // namespace

void TurnTracker::restore(const TurnState& state) {
  angle_deg_ = state.angle_deg;
  single_deg_ = wrap_angle_deg(state.angle_deg);
  turn_count_ = state.turn_count;
  has_angle_ = true;
  check_pending_ = true;
}

void TurnTracker::mark_gap(double reach_deg) {
  if (!has_angle_) return;
  // A step s after the gap may be s ± 360° once the shaft can have turned 270°: the ±90° rule
  // would take a whole-turn error for continuity.
  if (!(reach_deg < kMaxReachForRecheckDeg)) {
    mark_unknown();
    return;
  }
  check_pending_ = true;
}

void TurnTracker::mark_unknown() {
  has_angle_ = true;
  check_pending_ = false;
  unknown_ = true;
}

void TurnTracker::rebase(double single_deg) {
  angle_deg_ = wrap_angle_deg(single_deg);
  single_deg_ = angle_deg_;
  turn_count_ = 0;
  has_angle_ = true;
  check_pending_ = false;
  unknown_ = false;
}

TurnTracker::Update TurnTracker::update(double single_deg) {
  Update result;
  const double single = wrap_angle_deg(single_deg);
  const std::int64_t turn_before = turn_count_;
  if (!has_angle_) {
    // First start, or after the reset policy: turn 0.
    angle_deg_ = single;
    turn_count_ = 0;
    has_angle_ = true;
    unknown_ = false;
  } else {
    const double raw_step = single - single_deg_;  // both in (−180°, 180°]: |raw_step| < 360°
    const double step = wrap_angle_deg(raw_step);
    if (check_pending_ && std::fabs(step) > 90.0) {
      unknown_ = true;
    }
    if (unknown_) {
      if (policy_ == config::TurnUnknownPolicy::kReset) {
        angle_deg_ = single;
        single_deg_ = single;
        turn_count_ = 0;
        unknown_ = false;
        check_pending_ = false;
        result.settled_by_policy = true;
        result.turn_unknown = true;  // flag this frame so receivers see the re-base
        result.angle_deg = angle_deg_;
        result.turn_changed = turn_before != turn_count_;
        return result;
      }
      result.turn_unknown = true;
      result.angle_deg = angle_deg_;
      return result;
    }
    if (check_pending_) {
      // After a restore or a gap: the turn from the angle itself (a stored count may disagree).
      angle_deg_ += step;
      turn_count_ = turn_of(angle_deg_);
    } else {
      // Within a stream a step crosses ±180° at most once: the turn moves by one, and the angle
      // is that turn's window plus the single-turn angle (no division, no drift).
      if (raw_step <= -180.0) {
        ++turn_count_;
      } else if (raw_step > 180.0) {
        --turn_count_;
      }
      angle_deg_ = 360.0 * static_cast<double>(turn_count_) + single;
    }
  }
  check_pending_ = false;
  single_deg_ = single;
  result.angle_deg = angle_deg_;
  result.turn_changed = turn_count_ != turn_before;
  return result;
}

}  // namespace anglegw::gateway
