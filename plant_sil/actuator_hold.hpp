#pragma once
// The actuators' side of the safety policy ([safety], docs/sil.md "Safety"), the same for the
// LCM plant and the arm's CAN actuator nodes: over [t_k, t_k+1) they apply command k if it
// came and is good; else the last good command, at most hold_ticks old; else the safe state
// (core/control/safe_state.hpp), until a good command comes back. Every change of mode is
// reported (the plant logs it as a mode event). No clock, no I/O, no allocation.

#include <cmath>
#include <cstdint>

#include "core/control/safe_state.hpp"
#include "core/interfaces.hpp"

namespace flexarm {

enum class ActuatorState : std::int8_t { kNormal = 0, kHold = 1, kSafe = 2 };  // mode_event_t's MODE_*

struct ActuatorHoldStats {
  std::int64_t held_ticks = 0;
  std::int64_t safe_ticks = 0;
  std::int64_t safe_entries = 0;
  std::int64_t recoveries = 0;    // back to normal after the safe state, directly or through hold
  std::int64_t lost_fc_ticks = 0; // safe because the flight computer was lost

  // Each counter with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("held_ticks", held_ticks);
    f("safe_ticks", safe_ticks);
    f("safe_entries", safe_entries);
    f("recoveries", recoveries);
    f("lost_fc_ticks", lost_fc_ticks);
  }
};

// Finite in every field: a command that is not must never reach an actuator.
inline bool command_finite(const ActuatorCommand& c) {
  bool ok = std::isfinite(c.uj_N);
  for (double v : c.tau_Nm) ok = ok && std::isfinite(v);
  for (double v : c.fm_N) ok = ok && std::isfinite(v);
  return ok;
}

class ActuatorHold {
 public:
  ActuatorHold(std::int64_t hold_ticks, double rate_hz) : hold_ticks_(hold_ticks), rate_hz_(rate_hz) {}

  // The command to apply over [t_k, t_k+1). newest: the newest good command, of tick
  // newest_tick <= k, or nullptr if none came since the last call (or it was refused); fc_lost:
  // the flight computer is lost (its heartbeat), whatever arrives.
  const ActuatorCommand& apply(std::int64_t k, const ActuatorCommand* newest, std::int64_t newest_tick, bool fc_lost) {
    const ActuatorState before = state_;
    if (newest != nullptr) {
      last_good_ = *newest;
      last_good_tick_ = newest_tick;
    }
    const bool fresh = last_good_tick_ == k;
    if (fresh && !fc_lost) {
      state_ = ActuatorState::kNormal;
      applied_ = last_good_;
    } else if (!fc_lost && last_good_tick_ >= 0 && k - last_good_tick_ <= hold_ticks_) {
      state_ = ActuatorState::kHold;
      ++stats_.held_ticks;
      applied_ = last_good_;
      applied_.tick = k;
      applied_.t_s = static_cast<double>(k) / rate_hz_;
    } else {
      if (state_ != ActuatorState::kSafe) ++stats_.safe_entries;
      state_ = ActuatorState::kSafe;
      ++stats_.safe_ticks;
      if (fc_lost) ++stats_.lost_fc_ticks;
      applied_ = safe_command(k, rate_hz_, last_good_tick_ >= 0 ? last_good_.uj_N : 0.0);
    }
    // A firmware back from a stall may first deliver a late command (safe -> hold -> normal):
    // that is a recovery too, counted when normal comes back.
    if (state_ == ActuatorState::kSafe) safe_since_normal_ = true;
    if (state_ == ActuatorState::kNormal && safe_since_normal_) {
      ++stats_.recoveries;
      safe_since_normal_ = false;
    }
    changed_ = state_ != before;
    from_ = before;
    fc_lost_ = fc_lost;
    if (applied_.mode == ActuatorMode::kSafe) applied_ = safe_command(k, rate_hz_, applied_.uj_N);  // the FC's own safe state
    return applied_;
  }

  ActuatorState state() const { return state_; }
  bool changed() const { return changed_; }
  ActuatorState changed_from() const { return from_; }
  bool fc_lost() const { return fc_lost_; }
  std::int64_t last_good_tick() const { return last_good_tick_; }
  const ActuatorHoldStats& stats() const { return stats_; }

 private:
  std::int64_t hold_ticks_;
  double rate_hz_;
  ActuatorCommand last_good_;
  std::int64_t last_good_tick_ = -1;
  ActuatorCommand applied_;
  ActuatorState state_ = ActuatorState::kNormal;
  ActuatorState from_ = ActuatorState::kNormal;
  bool changed_ = false;
  bool fc_lost_ = false;
  bool safe_since_normal_ = false;
  ActuatorHoldStats stats_;
};

}  // namespace flexarm
