#include "core/cycle/mode_manager.hpp"

namespace flexarm {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::kNormal: return "normal";
    case Mode::kHold: return "hold";
    case Mode::kSafe: return "safe";
    case Mode::kRecovering: return "recovering";
  }
  return "?";
}

const char* to_string(ModeCause c) {
  switch (c) {
    case ModeCause::kNone: return "none";
    case ModeCause::kGoodData: return "good_data";
    case ModeCause::kMissingData: return "missing_data";
    case ModeCause::kStaleData: return "stale_data";
    case ModeCause::kImplausible: return "implausible";
    case ModeCause::kLostNode: return "lost_node";
    case ModeCause::kBadOutput: return "bad_output";
    case ModeCause::kPeerRestart: return "peer_restart";
    case ModeCause::kRestarted: return "restarted";
  }
  return "?";
}

void ModeManager::enter(std::int64_t k, Mode m, ModeCause why) {
  if (m == mode_) return;
  changed_ = true;
  change_ = ModeChange{k, mode_, m, why};
  ++stats_.mode_changes;
  if (m == Mode::kSafe) ++stats_.safe_entries;
  if (mode_ == Mode::kRecovering && m == Mode::kNormal) ++stats_.recoveries;
  mode_ = m;
}

Mode ModeManager::update(std::int64_t k, const DataAge& age, bool good, bool implausible) {
  changed_ = false;
  if (implausible) ++stats_.invalid_samples;
  const bool usable = age.oldest_tick >= 0 && k - age.oldest_tick <= hold_ticks_ && !age.peer_lost;
  if (mode_ == Mode::kSafe || mode_ == Mode::kRecovering) {
    // Out of the safe state only on good ticks in a row.
    if (good && usable) {
      ++good_run_;
      enter(k, good_run_ >= recover_ticks_ ? Mode::kNormal : Mode::kRecovering, ModeCause::kGoodData);
      if (mode_ == Mode::kRecovering) ++stats_.recovering_ticks;
      if (mode_ != Mode::kNormal) return mode_;
      good_run_ = 0;
      return mode_;
    }
    good_run_ = 0;
  } else if (usable) {
    const bool held = !good || !age.complete;
    enter(k, held ? Mode::kHold : Mode::kNormal,
          held ? (implausible ? ModeCause::kImplausible : ModeCause::kMissingData) : ModeCause::kGoodData);
    if (held) ++stats_.held_ticks;
    return mode_;
  }
  // One cause per safe tick, the first that applies.
  ModeCause why = ModeCause::kStaleData;
  if (age.peer_lost) {
    why = ModeCause::kLostNode;
    ++stats_.lost_node_ticks;
  } else if (!usable) {
    ++stats_.stale_data_ticks;
  } else {
    why = implausible ? ModeCause::kImplausible : ModeCause::kMissingData;  // a bad tick while recovering
  }
  enter(k, Mode::kSafe, why);
  ++stats_.safe_ticks;
  return mode_;
}

void ModeManager::force_safe(std::int64_t k, ModeCause why) {
  changed_ = false;
  good_run_ = 0;
  if (mode_ == Mode::kSafe) {  // already safe (a peer away longer than the hold): the cause is news
    changed_ = true;
    change_ = ModeChange{k, Mode::kSafe, Mode::kSafe, why};
    ++stats_.mode_changes;
    return;
  }
  enter(k, Mode::kSafe, why);
}

void ModeManager::reject_output(std::int64_t k) {
  ++stats_.bad_outputs;
  if (mode_ == Mode::kRecovering) --stats_.recovering_ticks;  // this tick becomes a safe one
  good_run_ = 0;
  const bool was_changed = changed_;
  const ModeChange before = change_;
  enter(k, Mode::kSafe, ModeCause::kBadOutput);
  if (was_changed && changed_) change_.from = before.from;  // one transition per tick
  ++stats_.safe_ticks;
}

}  // namespace flexarm
