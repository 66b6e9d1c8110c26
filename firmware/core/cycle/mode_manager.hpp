#pragma once
// The flight software's mode: one policy for every transport (docs/sil.md, "Safety").
//  - normal:     this tick's data is complete, fresh and plausible: run the controller on it;
//  - hold:       data missing, held from an earlier tick or implausible: run the controller on
//                the last good data while it is at most hold_ticks old;
//  - safe:       older than that, a lost node, or a controller output that failed its check:
//                command the safe state (core/control/safe_state.hpp);
//  - recovering: after the safe state, recover_ticks consecutive good ticks are needed; over
//                them the controller runs and its command is blended in, weight n/recover_ticks
//                at the n-th (bumpless transfer), then normal. A bad tick returns to safe.
// Pure bookkeeping on what the transport and the sample monitor report: no clock, no I/O, no
// allocation.

#include <cstdint>

#include "core/cycle/data_age.hpp"

namespace flexarm {

enum class Mode : std::uint8_t { kNormal, kHold, kSafe, kRecovering };
const char* to_string(Mode m);

// Why the mode changed (the mode event's cause).
enum class ModeCause : std::uint8_t {
  kNone, kGoodData, kMissingData, kStaleData, kImplausible, kLostNode, kBadOutput, kPeerRestart, kRestarted
};
const char* to_string(ModeCause c);

struct ModeStats {
  std::int64_t held_ticks = 0;        // computed on data held from an earlier tick
  std::int64_t safe_ticks = 0;        // ticks that commanded the safe state
  std::int64_t safe_entries = 0;      // transitions into the safe state
  std::int64_t recoveries = 0;        // transitions from recovering to normal
  std::int64_t recovering_ticks = 0;  // ticks in recovering (blended command)
  std::int64_t stale_data_ticks = 0;  // safe because the usable data was older than hold_ticks
  std::int64_t invalid_samples = 0;   // ticks whose new sample was implausible (held or safe)
  std::int64_t lost_node_ticks = 0;   // safe because a node was lost
  std::int64_t bad_outputs = 0;       // controller commands refused by the output check
  std::int64_t mode_changes = 0;

  // Each counter with its key in the stats files, the one place the two are paired
  // (platform/json_file.hpp add_fields).
  template <class F> void visit_fields(F&& f) const {
    f("held_ticks", held_ticks);
    f("safe_ticks", safe_ticks);
    f("safe_entries", safe_entries);
    f("recoveries", recoveries);
    f("recovering_ticks", recovering_ticks);
    f("stale_data_ticks", stale_data_ticks);
    f("invalid_samples", invalid_samples);
    f("lost_node_ticks", lost_node_ticks);
    f("bad_outputs", bad_outputs);
    f("mode_changes", mode_changes);
  }
};

struct ModeChange {
  std::int64_t tick = -1;
  Mode from = Mode::kNormal;
  Mode to = Mode::kNormal;
  ModeCause cause = ModeCause::kNone;
};

class ModeManager {
 public:
  ModeManager(std::int64_t hold_ticks, std::int64_t recover_ticks)
      : hold_ticks_(hold_ticks), recover_ticks_(recover_ticks < 1 ? 1 : recover_ticks) {}
  void set_policy(std::int64_t hold_ticks, std::int64_t recover_ticks) {
    hold_ticks_ = hold_ticks;
    recover_ticks_ = recover_ticks < 1 ? 1 : recover_ticks;
  }

  // The mode of tick k. age: of the data the controller would use (the new sample's if it is
  // good, else the last good one's); good: a new sample of tick k, complete and plausible;
  // implausible: a new sample came and failed the monitor.
  Mode update(std::int64_t k, const DataAge& age, bool good, bool implausible);
  // The controller's command of this tick failed its check: safe from this tick on.
  void reject_output(std::int64_t k);
  // The peer restarted: safe from tick k, a recovery needed. Already safe: a change safe -> safe
  // with this cause all the same (the mode event that names the restart).
  void force_safe(std::int64_t k, ModeCause why);
  // Weight of the controller's command in this tick's (1 but in recovering).
  double blend() const {
    return mode_ == Mode::kRecovering ? static_cast<double>(good_run_) / static_cast<double>(recover_ticks_) : 1.0;
  }
  Mode mode() const { return mode_; }
  const ModeStats& stats() const { return stats_; }
  // The transition of the last update / reject_output, if it changed the mode.
  bool changed() const { return changed_; }
  const ModeChange& last_change() const { return change_; }

 private:
  void enter(std::int64_t k, Mode m, ModeCause why);
  std::int64_t hold_ticks_;
  std::int64_t recover_ticks_;
  std::int64_t good_run_ = 0;  // consecutive good ticks since the safe state
  Mode mode_ = Mode::kNormal;
  bool changed_ = false;
  ModeChange change_;
  ModeStats stats_;
};

}  // namespace flexarm
