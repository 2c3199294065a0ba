#pragma once
// Multi-turn unwrapping of a single-turn angle, with the restart rules of the gateway:
// - first start (a store no gateway has run on): turn 0, the first angle taken in (−180°, 180°];
// - restart after an unclean stop, or after a clean one without restore_turn_after_clean_stop:
//   mark_unknown(), the turn is unknown until set_zero() (or the reset policy) settles it;
// - restart after a clean stop with restore_turn_after_clean_stop, or an input gap in which the
//   shaft may have turned 180° to 270° (gap × max rate): the stored (or last) turn is used only when
//   the new angle lies within ±90° of the stored angle; otherwise the turn is unknown as above;
// - an input gap in which the shaft may have turned 270° or more: unknown (a step s could be
//   s ± 360°: no window tells them apart). A wrong turn is never valid.

#include <cmath>
#include <cstdint>

#include "anglegw/config/gateway_config.hpp"

namespace anglegw::gateway {

struct TurnState {
  std::int64_t turn_count = 0;
  double angle_deg = 0.0;  // multi-turn angle before the zero offset
  friend bool operator==(const TurnState&, const TurnState&) = default;
};

class TurnTracker {
 public:
  explicit TurnTracker(config::TurnUnknownPolicy policy = config::TurnUnknownPolicy::kHold) : policy_(policy) {}

  // A reload's policy (the rest of the state carries on).
  void set_policy(config::TurnUnknownPolicy policy) { policy_ = policy; }
  // A restored state from the store: the next update() checks the ±90° rule against it.
  void restore(const TurnState& state);
  // After an input gap too long to trust continuity, in which the shaft may have turned up to
  // `reach_deg`: the next update() re-checks the ±90° rule, or, from 270° on, the turn is unknown.
  void mark_gap(double reach_deg);
  static constexpr double kMaxReachForRecheckDeg = 270.0;
  // Nothing says what turn the shaft is on (a restart after an unclean stop): unknown from the
  // next update() on, until rebase() or the reset policy.
  void mark_unknown();

  struct Update {
    double angle_deg = 0.0;   // multi-turn angle (before zero offset); meaningful when !turn_unknown
    bool turn_unknown = false;
    bool turn_changed = false;  // turn count differs from before this update (persist it)
    bool settled_by_policy = false;  // kReset just re-based the turn count
  };
  // `single_deg`: the calibrated single-turn angle, any range (wrapped internally).
  Update update(double single_deg);

  // SET_ZERO support: from now on the angle continues from `single_deg` at turn 0; clears unknown.
  void rebase(double single_deg);

  [[nodiscard]] bool has_angle() const { return has_angle_; }
  [[nodiscard]] bool turn_unknown() const { return unknown_; }
  [[nodiscard]] TurnState state() const { return {turn_count_, angle_deg_}; }

 private:
  config::TurnUnknownPolicy policy_;
  bool has_angle_ = false;       // angle_deg_ is a trusted continuous angle
  bool check_pending_ = false;   // next update must pass the ±90° rule against angle_deg_
  bool unknown_ = false;
  double angle_deg_ = 0.0;
  double single_deg_ = 0.0;      // the last single-turn angle, (−180°, 180°]: what a step is from
  std::int64_t turn_count_ = 0;
};

// (−180, 180]. Inline: the frame path calls it several times per frame.
[[nodiscard]] inline double wrap_angle_deg(double angle_deg) {
  // fmod is exact, so within one turn it returns its argument: skip the libm call there (single-
  // turn angles and their steps always are).
  double wrapped = std::fabs(angle_deg) < 360.0 ? angle_deg : std::fmod(angle_deg, 360.0);
  if (wrapped <= -180.0) wrapped += 360.0;
  if (wrapped > 180.0) wrapped -= 360.0;
  return wrapped;
}

}  // namespace anglegw::gateway
