#pragma once
// The flight software's mode: one policy for every transport (docs/sil.md, docs/can.md).
//  - normal: the sample is of this tick, valid, every node alive: run the controller;
//  - hold:   some part of the sample is held from an earlier tick, at most hold_ticks old:
//            run the controller on it;
//  - safe:   data older than that, a sample that fails validation, or a lost node: command
//            the safe state (core/control/safe_state.hpp); left at the first good tick.
// Pure bookkeeping on what the transport reports: no clock, no I/O, no allocation.

#include <cstdint>

#include "fsw/control_link.hpp"

namespace flexarm {

enum class Mode : std::uint8_t { kNormal, kHold, kSafe };

struct ModeStats {
  std::int64_t held_ticks = 0;        // computed with some part held from an earlier tick
  std::int64_t safe_ticks = 0;        // ticks that commanded the safe state
  std::int64_t safe_entries = 0;      // transitions into the safe state
  std::int64_t stale_data_ticks = 0;  // safe because a part was older than hold_ticks
  std::int64_t invalid_samples = 0;   // safe because the sample failed validation (e.g. NaN)
  std::int64_t lost_node_ticks = 0;   // safe because a node was lost
};

class ModeManager {
 public:
  explicit ModeManager(std::int64_t hold_ticks) : hold_ticks_(hold_ticks) {}
  void set_hold_ticks(std::int64_t hold_ticks) { hold_ticks_ = hold_ticks; }

  // The mode of tick k, from the age of its data and the sample's validation.
  Mode update(std::int64_t k, const DataAge& age, bool sample_valid);
  // Whether data of this age at tick k may still be used (hold), before validation.
  bool fresh_enough(std::int64_t k, const DataAge& age) const {
    return age.oldest_tick >= 0 && k - age.oldest_tick <= hold_ticks_;
  }
  Mode mode() const { return mode_; }
  const ModeStats& stats() const { return stats_; }

 private:
  std::int64_t hold_ticks_;
  Mode mode_ = Mode::kNormal;
  ModeStats stats_;
};

}  // namespace flexarm
