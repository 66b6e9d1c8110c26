#include "fsw/mode_manager.hpp"

namespace flexarm {

Mode ModeManager::update(std::int64_t k, const DataAge& age, bool sample_valid) {
  const bool too_old = !fresh_enough(k, age);
  if (sample_valid && !too_old && !age.peer_lost) {
    mode_ = age.complete ? Mode::kNormal : Mode::kHold;
    if (mode_ == Mode::kHold) ++stats_.held_ticks;
    return mode_;
  }
  // One cause per safe tick, the first that applies.
  if (too_old)
    ++stats_.stale_data_ticks;
  else if (!sample_valid)
    ++stats_.invalid_samples;
  else
    ++stats_.lost_node_ticks;
  if (mode_ != Mode::kSafe) ++stats_.safe_entries;
  mode_ = Mode::kSafe;
  ++stats_.safe_ticks;
  return mode_;
}

}  // namespace flexarm
